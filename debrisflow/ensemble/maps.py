"""The ensemble's pictures: maps of the main products, ROC curves, calibration.

* ``map_<product>.png`` for each of :data:`MAP_PRODUCTS` present: the raster
  over a hillshade of the DTM, the releases' outline (cyan: the union of the
  members' release_thickness > 0) and the observed footprint (red);
* ``roc.png``: the ROC curve of every exceedance map against the footprint;
* ``calibration.png``: the calibration score against each numeric varied
  parameter, the best member circled.
"""

from __future__ import annotations

import pathlib
import textwrap
from typing import List, Optional

import numpy as np

from debrisflow.io.layout import SUCCESS

from . import store

#: Products drawn as PNG maps when present (name stems).
MAP_PRODUCTS = ("exceedance_flow_depth_0.1m", "exceedance_flow_depth_1m", "percentile_flow_depth_p50",
                "envelope_flow_depth", "intensity_class")
OK = SUCCESS  # the statuses of a member that ended well


def read_product(path: pathlib.Path, grid) -> np.ndarray:
    """A raster on the ensemble grid (float64, NaN at NODATA and off its window)."""
    from debrisflow.hazard.grid import read

    return read(path, grid)


def description(tif: pathlib.Path) -> str:
    """The band description of a GeoTIFF (the product's definition)."""
    import rasterio

    with rasterio.open(tif) as src:
        return src.descriptions[0] or ""

def draw_maps(p, tifs, roc_rows, rows) -> List[pathlib.Path]:
    """Every picture (module text); ``p``: the Products, ``tifs``: its rasters."""
    from matplotlib.figure import Figure

    from debrisflow.postprocess.maps import hillshade
    from debrisflow.postprocess.plots import _save

    out: List[pathlib.Path] = []
    by_stem = {t.stem: t for t in tifs}
    shade = hillshade(p.elevation, p.grid.dx) if p.elevation is not None else None
    b = p.grid.bounds
    extent = (b[0], b[2], b[1], b[3])
    # the figure follows the grid's shape (an elongated DTM in an 8 x 6 in frame left two thirds white)
    size = (8.0, float(np.clip(6.0 * (b[3] - b[1]) / max(b[2] - b[0], 1e-9) + 1.4, 3.0, 9.0)))
    release = _release_union(p)
    for stem in MAP_PRODUCTS:
        t = by_stem.get(stem)
        if t is None:
            continue
        v = read_product(t, p.grid)
        v = np.where(np.nan_to_num(v, nan=0.0) > 0, v, np.nan)
        fig = Figure(figsize=size, layout="constrained")
        ax = fig.add_subplot()
        if shade is not None:
            ax.imshow(shade, cmap="gray", extent=extent, vmin=0, vmax=1)
        scheme = p.ens.spec.products.intensity if stem == "intensity_class" else None
        if scheme is not None:  # classes: the class raster's own colours, one legend entry each
            _draw_classes(ax, v, extent, scheme)
        else:
            im = ax.imshow(v, extent=extent, cmap="magma_r" if stem.startswith("exceedance") else "viridis",
                           vmin=0.0 if stem.startswith("exceedance") else None,
                           vmax=1.0 if stem.startswith("exceedance") else None, alpha=0.85,
                           interpolation="nearest")
        if release is not None and release.any():
            ax.contour(release.astype(float), levels=[0.5], colors="cyan", linewidths=1.0, extent=extent,
                       origin="upper")
        if p.observed is not None:
            ax.contour(p.observed.astype(float), levels=[0.5], colors="red", linewidths=1.0, extent=extent,
                       origin="upper")
        if scheme is None:
            label = "\n".join(textwrap.wrap(description(t).split(":")[0][:80], 36))  # fits a short map
            fig.colorbar(im, ax=ax, label=label)
        ax.set_title(f"{stem} ({sum(r['status'] in OK for r in rows)} members)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        out.append(_save(fig, p.out / f"map_{stem}.png"))
    if roc_rows:
        fig = Figure(figsize=(6, 6))
        ax = fig.add_subplot()
        for r in roc_rows:
            ax.plot(r["fpr"], r["tpr"], label=f"{r['product'][11:-4]} (AUROC {r['auroc']:.3f})")
        ax.plot([0, 1], [0, 1], "k:", lw=0.8)
        ax.set_xlabel("false positive rate")
        ax.set_ylabel("true positive rate")
        ax.legend(fontsize=7)
        out.append(_save(fig, p.out / "roc.png"))
    out += _calibration_plot(p, rows)
    return out


def _draw_classes(ax, v, extent, scheme) -> None:
    """Class values 1..K in the scheme's colours (as the GeoTIFF's colour
    table and its .qml), with a legend of the class labels."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    from debrisflow.hazard.intensity import class_colours, class_names

    colours = [tuple(c / 255.0 for c in rgb) for rgb in class_colours(scheme)]
    k = len(colours)
    ax.imshow(v, extent=extent, cmap=ListedColormap(colours), norm=BoundaryNorm(np.arange(0.5, k + 1.0), k),
              alpha=0.85, interpolation="nearest")
    ax.legend(handles=[Patch(facecolor=c, label=n) for c, n in zip(colours, class_names(scheme))][::-1],
              loc="upper right", fontsize=7, title=scheme.name, title_fontsize=7)


def _calibration_plot(p, rows) -> List[pathlib.Path]:
    from matplotlib.figure import Figure

    from debrisflow.postprocess.plots import _save

    if p.observed is None:
        return []
    score = p.ens.spec.calibration.score
    key = "runout_error_m" if score == "runout_error" else score
    ok = [r for r in rows if r["status"] in OK and r.get(key) is not None]
    params = [k for k in (p.members[0].params if p.members else {}) if all(
        isinstance(r["params"].get(k), (int, float)) for r in ok)]
    if not ok or not params:
        return []
    fig = Figure(figsize=(4 * len(params), 3.5))
    for i, k in enumerate(params):
        ax = fig.add_subplot(1, len(params), i + 1)
        ax.scatter([r["params"][k] for r in ok], [r[key] for r in ok], s=14)
        best = min(ok, key=lambda r: r.get("rank") or 1e9)
        ax.scatter([best["params"][k]], [best[key]], s=60, facecolors="none", edgecolors="red")
        ax.set_xlabel(k.split(".")[-1])
        ax.set_ylabel(key)
    fig.tight_layout()
    return [_save(fig, p.out / "calibration.png")]


def _release_union(p) -> Optional[np.ndarray]:
    union = None
    for m in p.members:
        f = store.rasters_dir(p.out, m.id) / "release_thickness.tif"
        if f.is_file():
            r = np.nan_to_num(read_product(f, p.grid), nan=0.0) > 0
            union = r if union is None else union | r
    return union
