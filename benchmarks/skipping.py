"""What skipping unneeded work saves: each feature on (present but idle) and off.

    NUMBA_NUM_THREADS=1 python benchmarks/skipping.py [--repeats 3] [--threads 1]

Pairs of 2D runs that give the same answer (the tests that assert it:
tests/test_skipping.py, tests/test_dtm_runs.py), each timed ``repeats``
times after a warm-up (JIT cache loaded); the table has the median engine
wall time of each and their ratio, measured in the same invocation:

* walls: four wall segments 50 m away that the flow never reaches, or none;
* drag: a saturated column with Anderson drag V_T = 1e12 m/s (a negligible
  coefficient: the local drag step and the smoothed slip still run), or none;
* absent phase: a dry column with a 1 cm water layer far away (its own
  particles plus the cross-phase searches), or the column alone;
* flat bed: V6 on a flat DTM raster (geometry sampled per evaluation), or on
  the horizontal bed (built once);
* erosion: growth rate 0 (the grid splat and entrainment step run), or off;
* stop at rest: a Coulomb column run to time.end, or stopped when at rest.

Writes benchmarks/results/skipping.{json,md}. The machine is shared (2 cores):
read the ratios, measured side by side, rather than single times.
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
from debrisflow.terrain import generated, write_geotiff  # noqa: E402
from debrisflow.verification.runner import run_dict  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"


def column(*, two=False, dry_with_far_water=False, dx=0.02, end=1.0, **top):
    """A 2D column 1 x 1 m, h = 1 m, Coulomb 30 deg, total stress (2,500
    particles per phase at dx = 0.02); ``two``: a 50 % mixture (both phases)."""
    ph = dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0),
                         basal_normal_stress="total"))
    if two or dry_with_far_water:
        ph["fluid"] = dict(density=1000.0)
    rect = dict(shape="rectangle", x_min=-0.5, x_max=0.5, y_min=-0.5, y_max=0.5)
    regions = [dict(region=rect, h_s=0.5 if two else 1.0, h_w=0.5 if two else 0.0)]
    if dry_with_far_water:
        regions.append(dict(region=dict(shape="rectangle", x_min=30.0, x_max=30.4, y_min=-0.2, y_max=0.2),
                            h_s=0.0, h_w=0.01))
    case = dict(dimension=2, phases=ph, initial=regions, numerics=dict(particle_spacing=dx),
                time=dict(end=end, snapshot_times=[end]))
    case.update(top)
    return case


def pairs(tmp: Path):
    """[(feature, what 'on' is, case on, case off, base_dir)]."""
    box = [dict(type="polyline", points=[[-50, -50], [50, -50], [50, 50], [-50, 50], [-50, -50]])]
    drag = dict(law="anderson", terminal_velocity=1e12, exponent=1.0)
    num2 = dict(particle_spacing=0.02, cross_gradient="conservative")
    v6 = dict(dimension=2, phases=dict(fluid=dict(density=1000.0)),
              initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=1.0), h_s=0.0, h_w=1.0,
                            profile="paraboloid")],
              numerics=dict(particle_spacing=0.025), time=dict(end=0.5, snapshot_times=[0.5]))
    write_geotiff(tmp / "flat.tif", generated(lambda X, Y: np.zeros_like(X), (-4.0, 4.0), (-4.0, 4.0), 0.5))
    t = math.tan(math.radians(30.0))
    write_geotiff(tmp / "ramp.tif", generated(lambda X, Y: t * 5.0 * np.logaddexp(0.0, -X / 5.0),
                                              (-80.0, 70.0), (-30.0, 30.0), 0.5))
    ero = dict(dimension=2, bed=dict(type="dtm", file="ramp.tif"),
               phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=20.0)),
                           fluid=dict(density=1000.0)),
               drag=dict(law="anderson", terminal_velocity=0.03, exponent=1),
               initial=[dict(region=dict(shape="rectangle", x_min=-60.0, x_max=-50.0, y_min=-5.0, y_max=5.0),
                             height=1.0, porosity=0.4)],
               numerics=dict(particle_spacing=0.5), time=dict(end=3.0, snapshot_times=[3.0]),
               output=dict(rasters=False))
    stop = dict(kinetic_energy_fraction=1e-4, max_speed=1e-9)
    return [
        ("walls", "a wall box 50 m away", column(walls=box), column(), None),
        ("drag", "Anderson V_T = 1e12 m/s", column(two=True, numerics=num2, drag=drag),
         column(two=True, numerics=num2), None),
        ("absent phase", "a 1 cm water layer 30 m away", column(dry_with_far_water=True), column(), None),
        ("flat bed", "a flat DTM (V6)", {**v6, "bed": dict(type="dtm", file="flat.tif")}, v6, tmp),
        ("erosion", "growth rate 0", {**ero, "erosion": dict(law="growth_rate", growth_rate=0.0,
                                                            erodible_depth=0.2, bed_porosity=0.3)}, ero, tmp),
        ("stop at rest", "run to time.end = 5 s", column(end=5.0),
         column(end=5.0, time=dict(end=5.0, snapshot_times=[5.0], stop=stop)), None),
    ]


def timed(case, base, repeats, threads):
    case = json.loads(json.dumps(case))
    case["numerics"]["threads"] = threads
    run_dict(case, base)  # warm-up: this path's compiled code loaded
    walls, last = [], None
    for _ in range(repeats):
        last = run_dict(case, base)
        walls.append(last.stats.wall_time)
    return last, statistics.median(walls), walls


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as td:
        for feature, on_what, on, off, base in pairs(Path(td)):
            r_on, w_on, all_on = timed(on, base, args.repeats, args.threads)
            r_off, w_off, all_off = timed(off, base, args.repeats, args.threads)
            n_on = sum(r_on.stats.particles.values())
            n_off = sum(r_off.stats.particles.values())
            rows.append(dict(feature=feature, on=on_what, particles_on=n_on, particles_off=n_off,
                             steps_on=r_on.stats.steps, steps_off=r_off.stats.steps, status_on=r_on.stats.status,
                             status_off=r_off.stats.status, wall_on_s=w_on, wall_off_s=w_off,
                             walls_on=all_on, walls_off=all_off, ratio=w_on / w_off))
            print(f"{feature:14s} on {w_on:7.2f} s ({n_on} particles, {r_on.stats.steps} steps)  "
                  f"off {w_off:7.2f} s ({n_off}, {r_off.stats.steps})  on/off {w_on / w_off:.2f}", flush=True)
    meta = dict(date=time.strftime("%Y-%m-%d"), python=platform.python_version(), numba=numba.__version__,
                threads=args.threads, repeats=args.repeats)
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "skipping.json").write_text(json.dumps(dict(meta=meta, rows=rows), indent=1))
    lines = [f"# Skipping what a scene does not need ({meta['date']}; `python benchmarks/skipping.py "
             f"--repeats {args.repeats} --threads {args.threads}`)", "",
             f"Engine wall time, median of {args.repeats} warm runs, {args.threads} thread(s), numba "
             f"{meta['numba']}; 'on' has the feature present but idle, 'off' lets the engine skip it; the "
             "answers agree (tests/test_skipping.py, tests/test_dtm_runs.py). Shared 2-core machine: "
             "read the ratios.", "",
             "| feature | on = | particles on / off | steps on / off | wall on (s) | wall off (s) | on / off |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['feature']} | {r['on']} | {r['particles_on']:,} / {r['particles_off']:,} | "
                     f"{r['steps_on']:,} / {r['steps_off']:,} | {r['wall_on_s']:.2f} | {r['wall_off_s']:.2f} | "
                     f"{r['ratio']:.2f} |")
    (RESULTS / "skipping.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS}/skipping.{{json,md}}")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
