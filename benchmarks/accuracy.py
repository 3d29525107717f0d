"""Measure the accuracy figures the README quotes (MODEL.md checks with exact answers).

    python benchmarks/accuracy.py

Runs V1 (four resolutions and the rate), V2, V3, V5 and the V10 dam breaks at
the resolutions of the tests in tests/test_verification_*.py and writes
benchmarks/results/accuracy.{json,md}. Takes a few minutes on 2 cores.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from debrisflow.diagnostics import fronts  # noqa: E402
from debrisflow.verification.exact import (RIEMANN_41, mangeney, relative_l1, riemann_41, ritter,  # noqa: E402
                                           stoker)
from debrisflow.verification.runner import run_dict, run_file  # noqa: E402
from test_verification_swe import _ritter_case  # noqa: E402
from test_verification_two_phase import riemann_41_case  # noqa: E402


def v1():
    out = {}
    for n in (200, 400, 800, 1600):
        run = run_dict(_ritter_case(n))
        f = run.last.phases["fluid"]
        x, h = f["position"][:, 0], f["height"]
        out[n] = relative_l1(h, ritter(x, 1.0)[0], f["volume"])
        if n == 800:
            o = np.argsort(x)
            xs, hs = x[o], h[o]
            i = np.nonzero(hs >= 0.1)[0][-1]
            x01 = xs[i] + (0.1 - hs[i]) * (xs[i + 1] - xs[i]) / (hs[i + 1] - hs[i])
            out["x01_error_m"] = x01 - (2 * math.sqrt(9.81) - 3 * math.sqrt(0.981))
    ns = [200, 400, 800, 1600]
    out["rate"] = -np.polyfit(np.log(ns), np.log([out[n] for n in ns]), 1)[0]
    return out


def v2():
    case = dict(dimension=1, phases=dict(fluid=dict(density=1000.0)),
                initial=[dict(region=dict(shape="interval", x_min=-10.0, x_max=0.0), h_s=0.0, h_w=1.0),
                         dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=0.0, h_w=0.1)],
                walls=[dict(type="point", x=-10.0), dict(type="point", x=10.0)],
                numerics=dict(particle_spacing=0.01), time=dict(end=1.0))
    f = run_dict(case).last.phases["fluid"]
    return relative_l1(f["height"], stoker(f["position"][:, 0], 1.0, 1.0, 0.1)[0], f["volume"])


def v3():
    run = run_dict(dict(dimension=1, bed=dict(type="inclined_plane", angle_deg=22.0),
                        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=21.0))),
                        initial=[dict(region=dict(shape="interval", x_min=-50.0, x_max=0.0), h_s=1.0, h_w=0.0)],
                        numerics=dict(particle_spacing=0.05), time=dict(end=5.0)))
    f = run.last.phases["solid"]
    s = f["surface_position"][:, 0]
    g, th = 9.81, math.radians(22.0)
    m = g * math.sin(th) - g * math.cos(th) * math.tan(math.radians(21.0))
    window = s - 0.5 * m * 25.0 > -math.sqrt(g * math.cos(th)) * 5.0 - 5.0
    return relative_l1(f["height"], mangeney(s, 5.0)[0], f["volume"], window)


def v5():
    t0 = time.perf_counter()
    run = run_dict(riemann_41_case())
    wall = time.perf_counter() - t0
    out = {"wall_s": wall, "steps": run.stats.steps}
    p = RIEMANN_41
    for phase, frac in (("solid", lambda n: 1 - n), ("fluid", lambda n: n)):
        f = run.last.phases[phase]
        x = f["position"][:, 0]
        he, ne = riemann_41(x, 2.0)
        out[f"L1_h_at_{phase}"] = relative_l1(f["flow_depth"], he, f["volume"] * f["flow_depth"] / f["height"])
        out[f"L1_h_{phase[0]}"] = relative_l1(f["height"], he * frac(ne), f["volume"])
        w = (x > p["shock"] * 2 - 0.5) & (x < p["contact"] * 2 - 0.2)
        out[f"overshoot_{phase}"] = f["flow_depth"][w].max() / p["h_star_L"] - 1
    return out


def v10():
    cases = ROOT / "cases" / "paper"
    out = {}
    for name, over in [("dambreak_4_2_drag", ()), ("dambreak_4_2_drag_total_stress", ()),
                       ("dambreak_4_2_dry", ("numerics.particle_spacing=0.025",)), ("dambreak_4_2_no_drag", ()),
                       ("dambreak_4_2_no_drag_total_stress", ()), ("dambreak_4_2_high_friction", ())]:
        run = run_file(cases / f"{name}.yaml", over)
        out[name] = {ph: fronts(f["position"], f["height"], f["volume"], np.array([1.0]), 0.01)[1]
                     for ph, f in run.last.phases.items()}
    return out


def main():
    res = dict(V1=v1(), V2=v2(), V3=v3(), V5=v5(), V10=v10())
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "accuracy.json").write_text(json.dumps(res, indent=2, default=float))
    r1, r5, r10 = res["V1"], res["V5"], res["V10"]
    lines = [f"# Accuracy against exact answers ({time.strftime('%Y-%m-%d')}; `python benchmarks/accuracy.py`)", "",
             "| Check | Resolution | Measured |", "|---|---|---|",
             f"| V1 Ritter, t = 1 s | 200 / 400 / 800 / 1,600 particles in 10 m | L1 {r1[200]:.2e} / {r1[400]:.2e} / "
             f"{r1[800]:.2e} / {r1[1600]:.2e}, rate {r1['rate']:.2f}; h = 0.1 m point off by {100 * r1['x01_error_m']:+.1f} cm at 800 |",
             f"| V2 Stoker, t = 1 s | 1,000 particles in the reservoir | L1 {res['V2']:.2e} |",
             f"| V3 granular incline, t = 5 s | dx = 0.05 m | L1 {res['V3']:.2e} |",
             f"| V5 two-phase Riemann, t = 2 s | 1,000 particles per phase | L1 h {r5['L1_h_at_fluid']:.2e} (at fluid), "
             f"{r5['L1_h_at_solid']:.2e} (at solid); h_s {r5['L1_h_s']:.2e}; h_w {r5['L1_h_f']:.2e}; overshoot "
             f"{100 * max(r5['overshoot_solid'], r5['overshoot_fluid']):+.2f} %; {r5['steps']} steps, {r5['wall_s']:.1f} s |"]
    ref = {"dambreak_4_2_drag": 60.9, "dambreak_4_2_drag_total_stress": 30.3, "dambreak_4_2_dry": 18.0,
           "dambreak_4_2_no_drag": 37.7, "dambreak_4_2_no_drag_total_stress": 18.6, "dambreak_4_2_high_friction": 1.8}
    for name, fr in r10.items():
        s = ", ".join(f"{ph} {v:.1f} m" for ph, v in fr.items())
        lines.append(f"| V10 {name} | shipped (dry: dx = 0.025 m) | runout {s} (reference, solid: {ref[name]} m) |")
    (out / "accuracy.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
