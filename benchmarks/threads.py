"""When a second thread pays: runs on one thread, on two, and on the
automatic choice (``numerics.threads: 0``: debrisflow/threads.py, a start
from SERIAL_BELOW and then the ThreadTuner timing the run's own steps on
one and on two threads), from a few hundred particles up, in 1D and 2D, one
and two phases, flat and on a DTM.

    python benchmarks/threads.py [--repeats 3] [--quick]

Cases: the 1D two-phase Riemann problem V5 (tests/test_verification_two_phase.py,
to t = 0.5 s) at 250 to 1,000 particles per phase; the 2D flat-bed dam
break of benchmarks/throughput.py (one phase; two phases with drag and
Coulomb friction) at about 250 to 4,000 particles per phase, to t = 0.3 s
(10 steps: too short for the tuner, whose first trial ends after 29
steps); the shipped Sham-Tseng-like DTM case at particle spacings 0.7 m
(the shipped hazard ensemble's members, 832 particles, to t = 80 s) and
0.35 m (3,182 particles, to t = 20 s). Flat cases: the whole
``verification.runner.run_dict`` (lowering, engine loop, output callbacks
in memory) is timed; the DTM case: ``api.run_case``'s engine loop
(``RunStats.wall_time``; its output files are written but not timed).
Median of ``repeats`` after a warm-up, the three modes interleaved, in one
process with numba's pool of two threads, waiting passively as debrisflow
sets it (OMP_WAIT_POLICY, debrisflow/process.py). ``--quick``: the DTM case
only. Writes benchmarks/results/threads.{json,md}. The machine is shared
(2 cores): read the ratios, measured side by side.
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))


MODES = (1, 2, 0)  # numerics.threads: one, two, automatic


def flat_cases():
    from test_verification_two_phase import riemann_41_case
    from throughput import case as dam_break

    for dx in (0.08, 0.04, 0.02):
        yield "1D two phases (V5)", riemann_41_case(dx=dx, end=0.5)
    for phases in (1, 2):
        for n in (250, 1000, 4000):
            c = dam_break(n, phases)
            c["time"] = {"end": 0.3}
            yield f"2D {'one phase' if phases == 1 else 'two phases'} (dam break)", c


def flat_runner(case):
    from debrisflow.verification.runner import run_dict

    def run(threads):
        c = copy.deepcopy(case)
        c["numerics"]["threads"] = threads
        t0 = time.perf_counter()
        r = run_dict(c)
        return time.perf_counter() - t0, r.stats
    return run


def dtm_runner(spacing, end, folder):
    from debrisflow import api

    case = ROOT / "cases" / "terrain" / "sham_tseng_like.yaml"

    def run(threads):
        loaded = api.load_case(case, [f"numerics.particle_spacing={spacing}", f"time.end={end}",
                                      f"numerics.threads={threads}", "output.plots=false"])
        r = api.run_case(loaded, output=Path(folder) / f"t{threads}", progress=False)
        return r.stats.wall_time, r.stats
    return run


def cases(folder, quick):
    if not quick:
        for label, c in flat_cases():
            yield label, "whole run_dict", flat_runner(c)
    for spacing, end in ((0.7, 80), (0.35, 20)):
        yield f"Sham-Tseng-like DTM, spacing {spacing} m, to {end} s", "engine loop", dtm_runner(spacing, end, folder)


def main():
    import tempfile

    import numba

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="the DTM case only")
    args = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        sys.exit("threads.py needs numba's pool of at least 2 threads (NUMBA_NUM_THREADS)")
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for label, timed, run in cases(folder, args.quick):
            row = {"case": label, "timed": timed}
            run(1)  # warm-up
            walls = {m: [] for m in MODES}
            for _ in range(args.repeats):
                for m in MODES:
                    wall, stats = run(m)
                    walls[m].append(wall)
                    if m == 0:
                        row["auto_steps_on"] = stats.threads.get("steps_on", {})
            for m in MODES:
                row[f"wall_{m}"] = statistics.median(walls[m])
            row["particles"] = sum(stats.particles.values())
            row["steps"] = stats.steps
            row["speedup"] = row["wall_1"] / row["wall_2"]
            row["auto_vs_best"] = row["wall_0"] / min(row["wall_1"], row["wall_2"])
            rows.append(row)
            print(json.dumps(row), flush=True)
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    date = time.strftime("%Y-%m-%d")
    (res / "threads.json").write_text(json.dumps({"date": date, "repeats": args.repeats, "quick": args.quick,
                                                  "rows": rows}, indent=1))
    lines = [f"# One thread, two, and the automatic choice ({date})", "",
             f"`python benchmarks/threads.py{' --quick' if args.quick else ''} --repeats {args.repeats}` (see its "
             f"docstring): median of {args.repeats}, the modes interleaved, on a shared 2-core machine. "
             "Automatic: `numerics.threads: 0` (debrisflow/threads.py); its steps on each count from the last "
             "repeat.", "",
             "| case | timed | particles (all phases) | steps | 1 thread (s) | 2 threads (s) | speed-up of 2 | "
             "automatic (s) | automatic / the faster | automatic: steps on 1 / 2 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['timed']} | {r['particles']:,} | {r['steps']} | {r['wall_1']:.3f} | "
              f"{r['wall_2']:.3f} | {r['speedup']:.2f} | {r['wall_0']:.3f} | {r['auto_vs_best']:.2f} | "
              f"{r['auto_steps_on'].get('1', 0)} / {r['auto_steps_on'].get('2', 0)} |" for r in rows]
    (res / "threads.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
