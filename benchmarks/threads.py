"""When a second thread pays: whole runs on one thread against two, from a
few hundred particles up, in 1D and 2D, one and two phases. This sets the
engine's automatic choice (run_loop.SERIAL_BELOW, ``numerics.threads: 0``).

    python benchmarks/threads.py [--repeats 3]

Cases: the 1D two-phase Riemann problem V5 (tests/test_verification_two_phase.py,
to t = 0.5 s) at 250 to 1,000 particles per phase; the 2D flat-bed dam
break of benchmarks/throughput.py (one phase; two phases with drag and
Coulomb friction) at about 250 to 4,000 particles per phase, to t = 0.3 s.
Each run is a whole ``verification.runner.run_dict`` (lowering, engine loop,
output callbacks in memory), median of ``repeats`` after a warm-up, in one
process with numba's pool of two threads, waiting passively as debrisflow sets
it (OMP_WAIT_POLICY, debrisflow/process.py). Writes
benchmarks/results/threads.{json,md}. The machine is shared (2 cores): read
the ratios, measured side by side.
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


def cases():
    from test_verification_two_phase import riemann_41_case
    from throughput import case as dam_break

    for dx in (0.08, 0.04, 0.02):
        yield "1D two phases (V5)", riemann_41_case(dx=dx, end=0.5)
    for phases in (1, 2):
        for n in (250, 1000, 4000):
            c = dam_break(n, phases)
            c["time"] = {"end": 0.3}
            yield f"2D {'one phase' if phases == 1 else 'two phases'} (dam break)", c


def main():
    import numba

    from debrisflow.verification.runner import run_dict

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if numba.config.NUMBA_NUM_THREADS < 2:
        sys.exit("threads.py needs numba's pool of at least 2 threads (NUMBA_NUM_THREADS)")
    rows = []
    for label, case in cases():
        row = {"case": label}
        for threads in (1, 2):
            c = copy.deepcopy(case)
            c["numerics"]["threads"] = threads
            run_dict(c)  # warm-up
            walls = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                run = run_dict(c)
                walls.append(time.perf_counter() - t0)
            row[f"wall_{threads}"] = statistics.median(walls)
            row["particles"] = sum(run.stats.particles.values())
            row["steps"] = run.stats.steps
        row["speedup"] = row["wall_1"] / row["wall_2"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    date = time.strftime("%Y-%m-%d")
    (res / "threads.json").write_text(json.dumps({"date": date, "repeats": args.repeats, "rows": rows}, indent=1))
    lines = [f"# One thread against two ({date})", "",
             f"`python benchmarks/threads.py` (see its docstring): whole runs, median of {args.repeats}, "
             "on a shared 2-core machine.", "",
             "| case | particles (all phases) | steps | 1 thread (s) | 2 threads (s) | speed-up |",
             "|---|---|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['particles']:,} | {r['steps']} | {r['wall_1']:.3f} | {r['wall_2']:.3f} | "
              f"{r['speedup']:.2f} |" for r in rows]
    (res / "threads.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
