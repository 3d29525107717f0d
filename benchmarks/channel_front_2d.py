"""The 2D stretched-front problem, measured: a Ritter dam break in a 0.5 m
channel (dx = 0.05 m, t = 1 s) for several kernels, smoothing ratios and
splitting settings, against the exact 1D answer.

    python benchmarks/channel_front_2d.py

Writes benchmarks/results/channel_front_2d.md: relative L1 error of depth,
the h = 0.1 m and h = 1 cm fronts against the exact 3.29 and 5.32 m, particles
at the end, steps and wall time (one run each: compare within the table).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from debrisflow.diagnostics import fronts  # noqa: E402
from debrisflow.verification.exact import relative_l1, ritter  # noqa: E402
from debrisflow.verification.runner import run_dict  # noqa: E402

W = 0.5
SETTINGS = [
    ("cubic_spline", 1.2, None),
    ("cubic_spline", 2.0, None),
    ("wendland_c2", 1.5, None),
    ("wendland_c2", 2.0, None),
    ("cubic_spline", 1.2, 4.0),
    ("wendland_c2", 2.0, 2.0),
    ("wendland_c2", 2.0, 3.0),
    ("wendland_c2", 2.0, 4.0),
    ("wendland_c2", 2.0, 5.0),
    ("wendland_c2", 2.0, 6.0),
]


def case(kernel, eta, split_ratio=None):
    """The channel case; ``split_ratio`` None: splitting off, else its area_ratio."""
    numerics = dict(particle_spacing=0.05, kernel=kernel, smoothing_ratio=eta,
                    splitting=dict(enabled=False) if not split_ratio else dict(enabled=True, area_ratio=split_ratio))
    return dict(
        dimension=2, phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="rectangle", x_min=-10, x_max=0, y_min=0, y_max=W), h_s=0, h_w=1.0)],
        walls=[dict(type="polyline", points=[[-10, 0], [20, 0]]), dict(type="polyline", points=[[-10, W], [20, W]]),
               dict(type="polyline", points=[[-10, 0], [-10, W]])],
        numerics=numerics, time=dict(end=1.0))


def channel(kernel, eta, split_ratio):
    t0 = time.perf_counter()
    run = run_dict(case(kernel, eta, split_ratio))
    wall = time.perf_counter() - t0
    f = run.last.phases["fluid"]
    x, h, V = f["position"][:, 0], f["height"], f["volume"]
    d = np.array([1.0])
    return dict(L1=relative_l1(h, ritter(x, 1.0)[0], V),
                f01=fronts(f["position"][:, :1], h, V, d, 0.1)[1], f001=fronts(f["position"][:, :1], h, V, d, 0.01)[1],
                n=V.size, steps=run.stats.steps, wall=wall)


def main():
    g = 9.81
    e01, e001 = 2 * math.sqrt(g) - 3 * math.sqrt(0.1 * g), 2 * math.sqrt(g) - 3 * math.sqrt(0.01 * g)
    lines = [f"# 2D channel dam break: the stretched front ({time.strftime('%Y-%m-%d')})", "",
             f"Exact fronts: h = 0.1 m at {e01:.2f} m, h = 1 cm at {e001:.2f} m. "
             "Command: `python benchmarks/channel_front_2d.py`. Splitting: a particle stretched along its velocity "
             "(numerics/splitting.py), leading and whose plan area exceeds the given multiple of dx^2, becomes two (default 4). One run each "
             "(wall times single numbers on a shared machine: compare within the table).", "",
             "| kernel | eta | split above (dx^2) | L1 | front 0.1 m (m) | front 1 cm (m) | particles | steps | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for kernel, eta, split in SETTINGS:
        r = channel(kernel, eta, split)
        lines.append(f"| {kernel} | {eta} | {split or 'off'} | {r['L1']:.2e} | {r['f01']:.2f} | {r['f001']:.2f} | "
                     f"{r['n']} | {r['steps']} | {r['wall']:.1f} |")
        print(lines[-1], flush=True)
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "channel_front_2d.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
