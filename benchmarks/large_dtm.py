"""A large DTM costs the window the flow reaches, not the whole raster.

    python benchmarks/large_dtm.py [--cells 20000] [--repeats 3] [--workdir /tmp/debrisflow_large_dtm]

Generates (once, kept in --workdir) a GeoTIFF of cells x cells float32 cells of
2 m (20,000 x 20,000: 400 million cells, 1.6 GB uncompressed; tiled 512 x 512,
deflate with the floating-point predictor) of a 15 deg slope easing into a
flat (Z = tan(15 deg) L log(1 + exp(-x / L)), L = 100 m), and a small DTM of
the same surface, 1,000 x 1,000 cells around the release. Then runs the same
case on each (a 40 m x 40 m block of grains, 1 m deep, 400 particles at
dx = 2 m, Coulomb 12 deg, 60 s; rasters written, plots off) through
``api.run_case``, each in a fresh Python process, ``repeats`` times, and
records the start-up (loading the case, reading the DTM window, seeding the
particles: what a run does before its first step, timed apart), the engine's
wall time, the whole run's wall time (start-up, engine, snapshots, rasters and
report; not the import) and the process's peak resident memory, the window's size at the
end, and the largest difference of the final particle positions between the
two DTMs (the answer does not depend on the raster's size: the windows hold
the same cells).

Writes benchmarks/results/large_dtm.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
CELL = 2.0
SLOPE_DEG, L = 15.0, 100.0

CASE = """title: large DTM benchmark
dimension: 2
bed: {{type: dtm, file: {dtm}}}
phases:
  solid: {{density: 2000, basal: {{law: coulomb, friction_angle_deg: 12}}}}
initial:
  - region: {{shape: rectangle, x_min: -520, x_max: -480, y_min: -20, y_max: 20}}
    h_s: 1.0
    h_w: 0.0
numerics: {{particle_spacing: 2.0}}
time: {{end: 60.0, snapshot_interval: 10.0}}
output: {{plots: false}}
"""

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
from debrisflow import api
import numpy as np
case_path, out = sys.argv[1], sys.argv[2]
t_import = time.perf_counter() - t0
t1 = time.perf_counter()
loaded = api.load_case(case_path, [])
from debrisflow.setup import lower
setup = lower(loaded.case, loaded.directory)  # timed apart: what run_case does before its first step
startup = time.perf_counter() - t1
del setup
t2 = time.perf_counter()
res = api.run_case(loaded, output=out, progress=False)
total = time.perf_counter() - t2 + startup
from debrisflow.io import open_results
import rasterio
with rasterio.open(out + "/rasters/elevation.tif") as src:
    window = [src.height, src.width]
last = open_results(out).snapshot(-1).phases["solid"]["position"]
np.save(out + "/final_positions.npy", last)
st = res.stats
print(json.dumps(dict(status=st.status, steps=st.steps, engine_s=st.wall_time, total_s=total,
                      import_s=t_import, startup_s=startup,
                      peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
                      window_cells=window)))
"""


def surface(X, Y):
    t = math.tan(math.radians(SLOPE_DEG))
    return (t * L * np.logaddexp(0.0, -X / L)).astype(np.float32)


def write_dtm(path: Path, n: int, x0: float, y_top: float, block=512):
    """An n x n float32 GeoTIFF whose cell (0, 0) has its corner at (x0, y_top), written in row blocks."""
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    profile = dict(driver="GTiff", width=n, height=n, count=1, dtype="float32", crs="EPSG:32633",
                   transform=from_origin(x0, y_top, CELL, CELL), tiled=True, blockxsize=512, blockysize=512,
                   compress="deflate", predictor=3, BIGTIFF="IF_SAFER", nodata=-9999.0)
    tmp = path.with_suffix(".partial.tif")
    with rasterio.open(tmp, "w", **profile) as dst:
        x = x0 + CELL * (np.arange(n) + 0.5)
        for r in range(0, n, block):
            rows = min(block, n - r)
            y = y_top - CELL * (np.arange(r, r + rows) + 0.5)
            X, Y = np.meshgrid(x, y)
            dst.write(surface(X, Y), 1, window=Window(0, r, n, rows))
    tmp.replace(path)  # never leave a half-written DTM under the final name


def run_child(case: Path, out: Path) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, str(case), str(out)], capture_output=True, text=True,
                          check=False)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workdir", type=Path, default=Path("/tmp/debrisflow_large_dtm"))
    args = ap.parse_args()
    wd = args.workdir
    wd.mkdir(parents=True, exist_ok=True)
    n = args.cells
    half = n * CELL / 2
    big = wd / f"big_{n}.tif"
    gen_s = None
    if not big.exists():
        t0 = time.perf_counter()
        write_dtm(big, n, -half, half)
        gen_s = time.perf_counter() - t0
        print(f"wrote {big} ({big.stat().st_size / 1e6:.0f} MB) in {gen_s:.0f} s", flush=True)
    small = wd / "small_1000.tif"
    if not small.exists():  # 1,000 x 1,000 cells on the same grid, around the release
        write_dtm(small, 1000, -1000.0, 1000.0)
    rows = []
    finals = {}
    for name, dtm, cells in (("small", small, 1000), ("large", big, n)):
        case = wd / f"case_{name}.yaml"
        case.write_text(CASE.format(dtm=dtm.name))
        reps = []
        for i in range(args.repeats):
            out = wd / f"out_{name}"
            reps.append(run_child(case, out))
            print(name, reps[-1], flush=True)
        finals[name] = np.load(wd / f"out_{name}" / "final_positions.npy")
        med = {k: statistics.median(r[k] for r in reps) for k in ("engine_s", "total_s", "startup_s", "peak_rss_mb")}
        rows.append(dict(dtm=name, cells=f"{cells:,} x {cells:,}", file_mb=dtm.stat().st_size / 1e6,
                         steps=reps[0]["steps"], status=reps[0]["status"], window_cells=reps[0]["window_cells"],
                         runs=reps, **med))
    diff = float(np.abs(finals["small"] - finals["large"]).max()) if finals["small"].shape == finals["large"].shape \
        else float("nan")
    meta = dict(date=time.strftime("%Y-%m-%d"), repeats=args.repeats, generation_s=gen_s,
                final_position_max_difference_m=diff)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "large_dtm.json").write_text(json.dumps(dict(meta=meta, rows=rows), indent=1))
    lines = [f"# A large DTM costs its window ({meta['date']}; `python benchmarks/large_dtm.py --cells {n} "
             f"--repeats {args.repeats}`)", "",
             "The same case (400 particles, 60 s, rasters written, plots off) on a 1,000 x 1,000-cell DTM and on "
             f"a {n:,} x {n:,}-cell one of the same surface (2 m cells), each run by `api.run_case` in a fresh "
             f"process; medians of {args.repeats}. start-up: loading the case, reading the DTM window and seeding "
             "(the JIT cache warm); whole run: start-up, engine, snapshots, rasters and report. Peak memory: the "
             "process's maximum resident set.", "",
             "| DTM | cells | file (MB) | window read (cells) | steps | start-up (s) | engine (s) | whole run (s) "
             "| peak memory (MB) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['dtm']} | {r['cells']} | {r['file_mb']:.0f} | {r['window_cells'][0]:,} x "
                     f"{r['window_cells'][1]:,} | {r['steps']:,} | {r['startup_s']:.2f} | {r['engine_s']:.2f} | "
                     f"{r['total_s']:.2f} | {r['peak_rss_mb']:.0f} |")
    lines += ["", f"Final particle positions, large against small DTM: largest difference {diff:.2g} m.", ""]
    (RESULTS / "large_dtm.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
