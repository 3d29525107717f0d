"""What particle splitting (numerics.splitting, on by default in 2D) costs and
gives: the same runs with it off and on, one after the other in one process.

    python benchmarks/splitting_cost.py [--dtms kot wog gar hit ryggfonn] [--repeats 3]

Real DTMs (../shared/data, as benchmarks/real_terrain.py sets them up: a dry
granular mass, Coulomb phi, curvature on, 5 m spacing, phi 25 and 35): final
particles, steps, wall time (median of ``--repeats`` runs, off and on
interleaved so that both see the same machine), the centre of mass's travel
angle and the energy excess. Analytic fronts: the 2D channel dam break
(1 cm front against 5.32 m exact, relative L1 of depth) and V3 on a 22 deg
DTM plane (40 m x 40 m release, dx 1 m: the last particle deeper than 1 cm
along the centre line against the exact 27.9 m). Writes
benchmarks/results/splitting_cost.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import channel_front_2d  # noqa: E402
import real_terrain  # noqa: E402
from debrisflow.diagnostics import fronts  # noqa: E402
from debrisflow.terrain import generated, inclined_plane, write_geotiff  # noqa: E402
from debrisflow.verification.exact import mangeney, relative_l1, ritter  # noqa: E402
from debrisflow.verification.runner import run_dict  # noqa: E402


def with_splitting(case: dict, on: bool) -> dict:
    return dict(case, numerics=dict(case["numerics"], splitting=dict(enabled=on)))


def timed(case: dict, **kw):
    t0 = time.perf_counter()
    run = run_dict(case, **kw)
    return run, time.perf_counter() - t0


def channel(on: bool) -> dict:
    c = channel_front_2d.case("wendland_c2", 2.0)
    run, wall = timed(with_splitting(c, on))
    f = run.last.phases["fluid"]
    x, h, V = f["position"][:, 0], f["height"], f["volume"]
    return dict(front_m=fronts(f["position"][:, :1], h, V, np.array([1.0]), 0.01)[1],
                L1=relative_l1(h, ritter(x, run.last.time)[0], V), particles=int(V.size),
                steps=run.stats.steps, wall_s=wall)


def v3(on: bool, folder: Path) -> dict:
    th, delta, h0, end, L = 22.0, 21.0, 1.0, 5.0, 40.0
    c = math.cos(math.radians(th))
    case = dict(dimension=2, bed={"type": "dtm", "file": "plane22.tif"},
                phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=delta),
                                       basal_normal_stress="total")),
                initial=[dict(region=dict(shape="rectangle", x_min=-L * c, x_max=0.0, y_min=-L / 2, y_max=L / 2),
                              h_s=h0, h_w=0.0)],
                numerics=dict(particle_spacing=1.0), time=dict(end=end, snapshot_times=[end]))
    run, wall = timed(with_splitting(case, on), base_dir=folder)
    f = run.last.phases["solid"]
    s = f["position"][:, 0] / c
    band = np.abs(f["position"][:, 1]) < 3.0
    return dict(front_m=float(s[band & (f["height"] > 0.01)].max()), particles=int(f["volume"].size),
                steps=run.stats.steps, wall_s=wall)


def v3_exact_front() -> float:
    s = np.linspace(-40.0, 60.0, 200001)
    he, _ = mangeney(s, 5.0, 22.0, 21.0, 1.0)
    return float(s[he > 0.01].max())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dtms", nargs="*", default=list(real_terrain.DTMS))
    ap.add_argument("--phis", type=float, nargs="*", default=[25.0, 35.0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    meta = {"command": "python benchmarks/" + " ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
            "date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.node()}",
            "python": platform.python_version(), "numba": numba.__version__}
    out = {"meta": meta, "analytic": {}, "terrain": []}
    tmp = Path(tempfile.mkdtemp())
    write_geotiff(tmp / "plane22.tif", generated(inclined_plane(22.0), (-55.0, 60.0), (-35.0, 35.0), 1.0))
    channel(False)  # warm-up (JIT cache)
    out["analytic"]["channel"] = {str(on): channel(on) for on in (False, True)}
    out["analytic"]["v3"] = {str(on): v3(on, tmp) for on in (False, True)}
    out["analytic"]["v3_exact_front_m"] = v3_exact_front()
    for name in args.dtms:
        if not real_terrain.dtm_file(name).exists():
            print(f"{real_terrain.dtm_file(name)} is absent: skipped", file=sys.stderr)
            continue
        for phi in args.phis:
            base = real_terrain.case(name, phi, True, 5.0)
            walls = {False: [], True: []}
            runs = {}
            for _ in range(args.repeats):
                for on in (False, True):
                    runs[on], w = timed(with_splitting(base, on))
                    walls[on].append(w)
            row = dict(dtm=name, phi=phi)
            for on in (False, True):
                st = runs[on].stats
                row[str(on)] = dict(particles=int(runs[on].last.phases["solid"]["volume"].size), steps=st.steps,
                                    wall_s=statistics.median(walls[on]), walls=walls[on],
                                    alpha=st.energy["centre_of_mass_deg"], excess=st.energy["excess"]["head_m"],
                                    removed_m3=float(sum(st.removed_volume.values())), status=st.status)
            out["terrain"].append(row)
            print(json.dumps(row), flush=True)
            write(out)
    write(out)


def _a(x):
    return "-" if x is None else f"{x:.2f}"


def write(out):
    res = ROOT / "benchmarks" / "results"
    (res / "splitting_cost.json").write_text(json.dumps(out, indent=1))
    m = out["meta"]
    ch, v3r = out["analytic"]["channel"], out["analytic"]["v3"]
    lines = ["# Particle splitting: what it costs and gives (issue 12, item 5)", "",
             f"`{m['command']}` ({m['date']}, {m['machine']}, Python {m['python']}, numba {m['numba']}). Off and on "
             "interleaved in one process; wall times are medians of the repeats (real DTMs) or single runs "
             "(analytic cases).", "",
             "## Analytic fronts", "",
             "| case | splitting | front (m) | exact (m) | L1 | particles | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for on in ("False", "True"):
        r = ch[on]
        lines.append(f"| channel dam break, dx 0.05 m | {'on' if on == 'True' else 'off'} | {r['front_m']:.2f} | 5.32 "
                     f"| {r['L1']:.2e} | {r['particles']:,} | {r['steps']} | {r['wall_s']:.2f} |")
    for on in ("False", "True"):
        r = v3r[on]
        lines.append(f"| V3 on a DTM, 40 m x 40 m, dx 1 m | {'on' if on == 'True' else 'off'} | {r['front_m']:.2f} | "
                     f"{out['analytic']['v3_exact_front_m']:.2f} | | {r['particles']:,} | {r['steps']} "
                     f"| {r['wall_s']:.2f} |")
    lines += ["", "## Real DTMs (5 m spacing, curvature on)", "",
              "| DTM | phi | particles off / on | steps off / on | wall off / on (s) | wall ratio | alpha off / on "
              "| excess on (m) |", "|---|---|---|---|---|---|---|---|"]
    for r in out["terrain"]:
        a, b = r["False"], r["True"]
        lines.append(f"| {r['dtm']} | {r['phi']:g} | {a['particles']:,} / {b['particles']:,} | {a['steps']:,} / "
                     f"{b['steps']:,} | {a['wall_s']:.1f} / {b['wall_s']:.1f} | {b['wall_s'] / a['wall_s']:.2f} | "
                     f"{_a(a['alpha'])} / {_a(b['alpha'])} | {b['excess']:.2g} |")
    (res / "splitting_cost.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
