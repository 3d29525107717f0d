"""Sleeping particles: the work per simulated second falls as the deposit grows.

    NUMBA_NUM_THREADS=1 python benchmarks/sleeping.py [--repeats 3] [--threads 1] [--dx 0.25]

cases/skipping/pile_and_surge.yaml (a pile that collapses and stops within
about 2 s, a block that arrives from the slope at about 5 s and pushes it, all
at rest at about 13 s), with numerics.sleeping on (the default) and off:

* engine wall time, median of ``repeats`` warm runs of each, and the ratio,
  measured in the same invocation;
* the difference of the two answers at each snapshot (positions, flow
  depths), next to the difference that changing the CFL number from 1.0 to
  0.95 makes with sleeping off (the scheme's own sensitivity to its step);
* the profile of one run of each: wall time per simulated second and the
  share of the particles asleep, per second of simulated time.

Writes benchmarks/results/sleeping.{json,md}. The machine is shared (2
cores): read the ratios, measured side by side.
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
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from debrisflow.config.loader import load_case  # noqa: E402
from debrisflow.verification.runner import run_case  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
CASE = ROOT / "cases" / "skipping" / "pile_and_surge.yaml"


class Clock:
    """Wall time at each step and the sleepers at each monitor row."""

    def __init__(self):
        self.steps = []  # (t, wall)
        self.asleep = []  # (t, count)

    def on_progress(self, t, t_end, dt, step, n):
        self.steps.append((t, time.perf_counter()))

    def on_monitor(self, row):
        self.asleep.append((row.time, sum(p.get("asleep", 0.0) for p in row.phases.values())))


def run(sleeping: bool, dx: float, threads: int, cfl=None, observers=()):
    sets = [f"numerics.particle_spacing={dx}", f"numerics.sleeping.enabled={str(sleeping).lower()}",
            f"numerics.threads={threads}"]
    if cfl is not None:
        sets.append(f"numerics.cfl={cfl}")
    loaded = load_case(CASE, sets)
    return run_case(loaded.case, loaded.directory, observers)


def profile(sleeping, dx, threads):
    clk = Clock()
    r = run(sleeping, dx, threads, observers=[clk])
    n = sum(r.stats.particles.values())
    t = np.array([a for a, _ in clk.steps])
    w = np.array([b for _, b in clk.steps])
    ta = np.array([a for a, _ in clk.asleep])
    na = np.array([b for _, b in clk.asleep])
    rows = []
    for s0 in range(int(np.ceil(t[-1]))):
        m = (t > s0) & (t <= s0 + 1)
        if m.sum() < 2:
            continue
        i0 = max(int(np.argmax(m)) - 1, 0)
        i1 = int(np.nonzero(m)[0][-1])
        ma = (ta >= s0) & (ta < s0 + 1)
        rows.append(dict(t0=s0, t1=s0 + 1, steps=int(m.sum()), wall_per_s=float((w[i1] - w[i0]) / (t[i1] - t[i0])),
                         asleep=float(na[ma].mean() / n) if ma.any() else 0.0))
    return r, rows


def diffs(a, b):
    out = []
    for sa, sb in zip(a.snapshots, b.snapshots):
        fa, fb = sa.phases["solid"], sb.phases["solid"]
        out.append(dict(time=sa.time, position=float(np.abs(fa["position"] - fb["position"]).max()),
                        flow_depth=float(np.abs(fa["flow_depth"] - fb["flow_depth"]).max())))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--dx", type=float, default=0.25)
    args = ap.parse_args()
    dx, th = args.dx, args.threads
    run(True, dx, th)  # warm-up: both paths' compiled code loaded
    walls = {True: [], False: []}
    last = {}
    for _ in range(args.repeats):
        for sl in (True, False):
            last[sl] = run(sl, dx, th)
            walls[sl].append(last[sl].stats.wall_time)
    med = {k: statistics.median(v) for k, v in walls.items()}
    on, off = last[True], last[False]
    cfl = run(False, dx, th, cfl=0.95)
    d_sleep = diffs(off, on)
    d_cfl = diffs(off, cfl)
    _, prof_on = profile(True, dx, th)
    _, prof_off = profile(False, dx, th)
    n = sum(on.stats.particles.values())
    result = dict(
        meta=dict(date=time.strftime("%Y-%m-%d"), python=platform.python_version(), numba=numba.__version__,
                  threads=th, repeats=args.repeats, dx=dx, particles=n),
        wall_on_s=med[True], wall_off_s=med[False], walls_on=walls[True], walls_off=walls[False],
        ratio=med[True] / med[False], steps_on=on.stats.steps, steps_off=off.stats.steps,
        end_on=on.stats.end_time, end_off=off.stats.end_time,
        asleep_share=on.stats.asleep_particle_steps / on.stats.particle_steps, woken=on.stats.woken,
        diff_sleep=d_sleep, diff_cfl=d_cfl, profile_on=prof_on, profile_off=prof_off)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "sleeping.json").write_text(json.dumps(result, indent=1))
    m = result["meta"]
    lines = [f"# Sleeping particles ({m['date']}; `python benchmarks/sleeping.py --repeats {args.repeats} "
             f"--threads {th} --dx {dx}`)", "",
             f"cases/skipping/pile_and_surge.yaml at dx = {dx} m ({n:,} particles), {th} thread(s), numba "
             f"{m['numba']}; engine wall time, median of {args.repeats} warm runs each, run alternately. Shared "
             "2-core machine: read the ratio.", "",
             "| sleeping | steps | at rest at (s) | wall (s) | particle-steps asleep | sleepers woken |",
             "|---|---|---|---|---|---|",
             f"| on (default) | {on.stats.steps} | {on.stats.end_time:.3f} | {med[True]:.2f} | "
             f"{result['asleep_share']:.0%} | {on.stats.woken:,} |",
             f"| off | {off.stats.steps} | {off.stats.end_time:.3f} | {med[False]:.2f} | 0 % | 0 |", "",
             f"On / off: **{result['ratio']:.2f}** of the wall time.", "",
             "Same answer: largest difference over the particles at each snapshot, sleeping on against off, "
             "and, for scale, sleeping off at CFL 0.95 against 1.0:", "",
             "| t (s) | position, on vs off (m) | flow depth, on vs off (m) | position, CFL 0.95 vs 1.0 (m) | "
             "flow depth, CFL 0.95 vs 1.0 (m) |", "|---|---|---|---|---|"]
    for a, b in zip(d_sleep, d_cfl):
        lines.append(f"| {a['time']:.2f} | {a['position']:.2e} | {a['flow_depth']:.2e} | {b['position']:.2e} | "
                     f"{b['flow_depth']:.2e} |")
    lines += ["", "Work per simulated second (one run of each; wall time between the steps in each second of "
              "simulated time; asleep: mean share of the particles asleep at the monitor rows):", "",
              "| simulated (s) | steps | wall per simulated s, on | asleep, on | wall per simulated s, off | on / off |",
              "|---|---|---|---|---|---|"]
    off_by = {r["t0"]: r for r in prof_off}
    for r in prof_on:
        o = off_by.get(r["t0"])
        lines.append(f"| {r['t0']}-{r['t1']} | {r['steps']} | {r['wall_per_s']:.3f} | {r['asleep']:.0%} | "
                     + (f"{o['wall_per_s']:.3f} | {r['wall_per_s'] / o['wall_per_s']:.2f} |" if o else "- | - |"))
    (RESULTS / "sleeping.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {RESULTS}/sleeping.{{json,md}}")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
