"""The shipped terrain cases, timed: particles, steps, simulated time to rest, wall time.

    python benchmarks/terrain_runs.py [--repeats 1] [--threads 2] [--cases sham_tseng_like ryggfonn usgs_flume]

Runs each case of cases/terrain/ as `debrisflow run` does (api.run_case, into
a temporary directory: snapshots, rasters, report, maps), ``repeats`` times
after the JIT cache is warm (a first short run loads it), and records the
median wall time of the whole run_case (engine loop, rasters, report, plots)
and of the engine loop alone, the particles, steps, the simulated time at
which the flow came to rest (or the end time), the travel angle and runout.
The Ryggfonn case needs ../shared/data/ryggfonn and is skipped where it is
absent. Writes benchmarks/results/terrain_runs.{json,md}. The machine is
shared: read medians, not single numbers.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numba

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from debrisflow import api  # noqa: E402

CASES = ("sham_tseng_like", "ryggfonn", "usgs_flume")


def run_once(path: Path, threads: int, overrides=()):
    loaded = api.load_case(path, [f"numerics.threads={threads}", *overrides])
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        res = api.run_case(loaded, output=d, progress=False)
        wall = time.perf_counter() - t0
    terrain = (res.report or {}).get("terrain") or {}
    runout = terrain.get("runout") or {}
    return {
        "status": res.status,
        "particles": sum(res.stats.particles.values()),
        "steps": res.stats.steps,
        "simulated_s": res.stats.end_time,
        "engine_s": res.stats.wall_time,
        "total_s": wall,
        "travel_angle_deg": runout.get("travel_angle_deg"),
        "runout_horizontal_m": runout.get("horizontal_m"),
        "deposit_volume_m3": (terrain.get("deposit") or {}).get("volume_m3"),
        "removed": res.stats.removed,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    args = ap.parse_args()
    rows = []
    for name in args.cases:
        path = ROOT / "cases" / "terrain" / f"{name}.yaml"
        if "shared/data" in path.read_text() and not (ROOT.parent / "shared" / "data").is_dir():
            print(f"{name}: skipped, ../shared/data is absent")
            continue
        run_once(path, args.threads, ["time.end=0.2"])  # warm the JIT cache
        runs = [run_once(path, args.threads) for _ in range(args.repeats)]
        row = dict(runs[-1])
        row["engine_s"] = statistics.median(r["engine_s"] for r in runs)
        row["total_s"] = statistics.median(r["total_s"] for r in runs)
        row["particle_steps_per_s"] = row["particles"] * row["steps"] / row["engine_s"]
        row["case"] = name
        row["date"] = time.strftime("%Y-%m-%d")
        rows.append(row)
        print(json.dumps(row))
    meta = {"repeats": args.repeats, "threads": args.threads, "machine": platform.machine(),
            "python": platform.python_version(), "numba": numba.__version__,
            "date": time.strftime("%Y-%m-%d")}
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    old = out / "terrain_runs.json"
    if old.is_file():  # keep the rows of the cases not run this time (each row records its own date)
        done = {r["case"] for r in rows}
        rows = [r for r in json.loads(old.read_text())["rows"] if r["case"] not in done] + rows
    for r in rows:
        r.setdefault("date", meta["date"])
    rows.sort(key=lambda r: CASES.index(r["case"]) if r["case"] in CASES else len(CASES))
    old.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    lines = ["# Terrain cases, timed", "",
             f"`python benchmarks/terrain_runs.py --repeats {args.repeats} --threads {args.threads}` "
             f"(numba {meta['numba']}, {args.threads} thread(s); wall times are medians of "
             f"{args.repeats} run(s) on a shared 2-core machine; rows of cases run separately keep their "
             "own date).", "",
             "| case | date | particles | steps | simulated (s) | status | engine wall (s) | run_case wall (s) | "
             "particle steps/s | travel angle (deg) | runout (m) | deposit (m^3) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ta = f"{r['travel_angle_deg']:.1f}" if r["travel_angle_deg"] is not None else "-"
        ro = f"{r['runout_horizontal_m']:.0f}" if r["runout_horizontal_m"] is not None else "-"
        dep = f"{r['deposit_volume_m3']:.0f}" if r["deposit_volume_m3"] is not None else "-"
        lines.append(f"| {r['case']} | {r['date']} | {r['particles']:,} | {r['steps']:,} | {r['simulated_s']:.1f} | {r['status']} | "
                     f"{r['engine_s']:.1f} | {r['total_s']:.1f} | {r['particle_steps_per_s']:.3g} | {ta} | {ro} | {dep} |")
    lines += ["", "simulated: where the run ended, at rest (`stopped_at_rest`: kinetic energy below 1e-4 of its "
              "peak and every particle slower than 0.01 m/s) or at `time.end` (`complete`: the fronts had stopped "
              "but pore water draining from the deposit still moved faster than that). particle steps/s: "
              "particles x steps / engine wall time (both phases counted). Runout and travel angle from the "
              "highest release point to the farthest deposit cell (report.json `terrain`)."]
    (out / "terrain_runs.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
