"""Wall time of MODEL.md check V5 (the paper's case 4.1) against its accuracy.

    python benchmarks/v5_walltime.py [--repeats 3] [--threads 1]

For each particle spacing, runs V5 to t = 2 s ``repeats`` times after one
warm-up run (JIT cache loaded), and records the median wall time of the
engine loop, the steps, the particle updates per second and the relative L1
errors of h, h_s and h_w. Writes benchmarks/results/v5_walltime.{json,md}.
The machine is shared: read ratios and medians, not single numbers.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from debrisflow.verification.exact import relative_l1, riemann_41  # noqa: E402
from debrisflow.verification.runner import run_dict  # noqa: E402
from test_verification_two_phase import riemann_41_case  # noqa: E402


def errors(snap):
    out = {}
    for phase, frac in (("solid", lambda n: 1 - n), ("fluid", lambda n: n)):
        f = snap.phases[phase]
        he, ne = riemann_41(f["position"][:, 0], snap.time)
        out[f"L1_h_{phase}"] = relative_l1(f["flow_depth"], he, f["volume"] * f["flow_depth"] / f["height"])
        out[f"L1_h{phase[0]}"] = relative_l1(f["height"], he * frac(ne), f["volume"])
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--spacings", type=float, nargs="+", default=[0.04, 0.02, 0.01])
    args = ap.parse_args()
    rows = []
    for dx in args.spacings:
        case = riemann_41_case(dx=dx)
        case["numerics"]["threads"] = args.threads
        run_dict(case)  # warm-up
        walls, run = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            run = run_dict(case)
            walls.append(time.perf_counter() - t0)
        n = sum(run.stats.particles.values())
        w = statistics.median(walls)
        row = dict(dx=dx, particles_per_phase=run.stats.particles["solid"], steps=run.stats.steps,
                   wall_median_s=w, wall_all_s=walls, updates_per_s=n * run.stats.steps / w, **errors(run.last))
        rows.append(row)
        print(json.dumps(row))
    meta = dict(python=platform.python_version(), numba=numba.__version__, threads=args.threads,
                machine=platform.machine(), date=time.strftime("%Y-%m-%d"), repeats=args.repeats)
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "v5_walltime.json").write_text(json.dumps(dict(meta=meta, rows=rows), indent=2))
    lines = [f"# V5 wall time against accuracy ({meta['date']}, {args.threads} thread(s), median of {args.repeats})", "",
             "| dx (m) | particles/phase | steps | wall (s) | particle steps/s | L1 h | L1 h_s | L1 h_w |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dx']} | {r['particles_per_phase']} | {r['steps']} | {r['wall_median_s']:.2f} | "
                     f"{r['updates_per_s']:.3g} | {r['L1_h_fluid']:.2e} | {r['L1_hs']:.2e} | {r['L1_hf']:.2e} |")
    lines += ["", "L1 h is measured at the fluid particles (h_w + interpolated h_s); targets at 1,000 particles "
              "per phase: L1 h <= 2e-3, h_s and h_w <= 5e-3 (tests/test_verification_two_phase.py).",
              "Command: `python benchmarks/v5_walltime.py --repeats 3 --threads 1`."]
    (out / "v5_walltime.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
