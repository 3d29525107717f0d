"""Cold and warm start of `debrisflow run` on small cases.

    python benchmarks/startup.py [--repeats 3]

Cold: a fresh, empty Numba cache (NUMBA_CACHE_DIR in a temporary folder), so
every kernel the case needs is compiled. Warm: the same cache again, so the
kernels load from disk. Each is the wall time of the whole command
(`debrisflow run CASE --set time.end=... --output TMP`, interpreter start to
exit, including writing the snapshots, report and plots), median of
``repeats`` warm runs. Cases: a 1D one (V1, one phase), a 2D two-phase one
(the drag dam break's physics in 2D is not shipped, so the 2D V6 and the USGS
flume, a DTM case with rasters and maps). Writes
benchmarks/results/startup.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = [
    ("v1_ritter (1D, fluid)", "cases/verification/v1_ritter.yaml", "time.end=0.01"),
    ("v6_paraboloid_2d (2D, fluid)", "cases/verification/v6_paraboloid_2d.yaml", "time.end=0.01"),
    ("usgs_flume (DTM, two phases, rasters, maps)", "cases/terrain/usgs_flume.yaml", "time.end=0.05"),
]


def timed_run(case: str, setting: str, cache: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "debrisflow", "run", str(ROOT / case), "--set", setting,
                        "--output", out], check=True, env=env, capture_output=True)
        return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rows = []
    for name, case, setting in CASES:
        with tempfile.TemporaryDirectory() as cache:
            cold = timed_run(case, setting, cache)
            warm = [timed_run(case, setting, cache) for _ in range(args.repeats)]
        rows.append({"case": name, "cold_s": cold, "warm_s": statistics.median(warm), "warm_runs": warm})
        print(json.dumps(rows[-1]))
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import debrisflow.cli"], check=True)
    import_s = time.perf_counter() - t0
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    meta = {"repeats": args.repeats, "date": time.strftime("%Y-%m-%d"), "import_cli_s": import_s}
    (out / "startup.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = ["# Cold and warm start of `debrisflow run`", "",
             f"`python benchmarks/startup.py --repeats {args.repeats}` ({meta['date']}; shared 2-core machine). "
             "Whole command, interpreter start to exit, on a run cut to a few steps. Cold: empty Numba cache "
             f"(every kernel compiled); warm: median of {args.repeats} runs with the cache filled.", "",
             "| case | cold (s) | warm (s) |", "|---|---|---|"]
    lines += [f"| {r['case']} | {r['cold_s']:.1f} | {r['warm_s']:.2f} |" for r in rows]
    lines += ["", f"`python -c 'import debrisflow.cli'`: {import_s:.2f} s."]
    (out / "startup.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
