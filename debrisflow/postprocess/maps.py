"""PNG maps of a run on a DTM (matplotlib Agg canvas): :func:`draw_maps`.

For each of max_flow_depth, max_velocity, max_pressure, deposit_thickness and
arrival_time present in ``rasters/``: ``map_<name>.png``, the raster in
colour over a hillshade of elevation.tif (sun in the NW, 45 deg high), the
release outline (release_thickness = threshold), labelled elevation contours
(interval from the relief, :func:`contour_interval`), a colour bar with units,
axes in map metres (the DTM's CRS). Cells are transparent where the raster is
NODATA or zero: depth and thickness below the threshold, the others where the
flow never reached (max_flow_depth below the threshold, when that raster
exists). Plus ``front_travel.png``: the front travel distance against time per
phase (``/timeseries/<phase>/front``: on DTM runs, the largest horizontal
distance (m) from the highest release point). Files are written atomically.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Dict, List, Optional

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from debrisflow.postprocess.plots import PHASE_COLOURS, _save, png_metadata
from debrisflow.postprocess.terrain_report import Raster, load_rasters

#: name -> (title, colour-bar label, scale from SI, colormap); drawn in this order.
MAPS = {
    "max_flow_depth": ("Maximum flow depth", "flow depth h (m)", 1.0, "viridis"),
    "max_velocity": ("Maximum speed", "speed |v| (m/s)", 1.0, "plasma"),
    "max_pressure": ("Maximum pressure", "pressure (kPa)", 1e-3, "inferno"),
    "deposit_thickness": ("Deposit thickness", "deposit thickness (m)", 1.0, "YlOrBr"),
    "arrival_time": ("Arrival time", "first arrival t (s)", 1.0, "turbo"),
}
#: Rasters shown only where they reach the threshold (the others: where the flow reached).
THICKNESSES = ("max_flow_depth", "deposit_thickness")
SUN_AZIMUTH_DEG, SUN_ALTITUDE_DEG = 315.0, 45.0


def hillshade(z: np.ndarray, dx: float, azimuth_deg: float = SUN_AZIMUTH_DEG,
              altitude_deg: float = SUN_ALTITUDE_DEG) -> np.ndarray:
    """Illumination n . s in [0, 1] of the surface z (rows north to south,
    cell size dx (m)): n = (-Z_x, -Z_y, 1) / sqrt(1 + |grad Z|^2), sun
    s = (sin A cos h, cos A cos h, sin h) (east, north, up), azimuth A
    clockwise from north, altitude h. NaN where z is NaN."""
    filled = np.where(np.isfinite(z), z, np.nanmean(z) if np.any(np.isfinite(z)) else 0.0)
    if min(z.shape) < 2:
        return np.where(np.isfinite(z), math.sin(math.radians(altitude_deg)), np.nan)
    d_row, d_col = np.gradient(filled, dx)
    zx, zy = d_col, -d_row  # rows run southwards
    a, h = math.radians(azimuth_deg), math.radians(altitude_deg)
    s_east, s_north, s_up = math.sin(a) * math.cos(h), math.cos(a) * math.cos(h), math.sin(h)
    shade = (-zx * s_east - zy * s_north + s_up) / np.sqrt(1 + zx**2 + zy**2)
    return np.where(np.isfinite(z), np.clip(shade, 0.0, 1.0), np.nan)


def contour_interval(relief: float, lines: int = 10) -> float:
    """The smallest of 1, 2, 2.5, 5 x 10^k (m) giving at most about ``lines``
    contour lines over ``relief`` (m)."""
    if not relief > 0:
        return 1.0
    raw = relief / lines
    k = 10.0 ** math.floor(math.log10(raw))
    return next(m * k for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * k >= raw * (1 - 1e-12))


def visible(r: Dict[str, Raster], name: str, thr: float) -> np.ndarray:
    """Cells drawn in colour on the map of ``name``: depth and thickness >= thr
    (m); other rasters where finite and > 0 (arrival time: >= 0) and, when
    max_flow_depth exists, where it is >= thr (the flow reached the cell)."""
    v = np.nan_to_num(r[name].values, nan=-np.inf)
    if name in THICKNESSES:
        return v >= thr
    show = v >= 0 if name == "arrival_time" else v > 0
    if "max_flow_depth" in r:
        show &= np.nan_to_num(r["max_flow_depth"].values, nan=-np.inf) >= thr
    return show


def _view(r: Dict[str, Raster], thr: float):
    """(xmin, xmax, ymin, ymax): the flow's cells plus a 15 % margin, inside the raster."""
    elev = r["elevation"]
    mask = np.zeros(elev.values.shape, dtype=bool)
    for name in ("release_thickness", "max_flow_depth", "deposit_thickness"):
        if name in r:
            mask |= np.nan_to_num(r[name].values, nan=0.0) >= thr
    left, right, bottom, top = elev.extent()
    if not mask.any():
        return left, right, bottom, top
    xc, yc = elev.centres()
    rows, cols = np.nonzero(mask)
    x0, x1, y0, y1 = xc[cols].min(), xc[cols].max(), yc[rows].min(), yc[rows].max()
    m = 0.15 * max(x1 - x0, y1 - y0) + elev.dx
    return max(left, x0 - m), min(right, x1 + m), max(bottom, y0 - m), min(top, y1 + m)


def _crop(r: Dict[str, Raster], view) -> Dict[str, Raster]:
    """The rasters cut to the view plus one cell (drawing a large DTM whole is slow)."""
    elev = r["elevation"]
    xc, yc = elev.centres()
    cols = np.nonzero((xc >= view[0] - elev.dx) & (xc <= view[1] + elev.dx))[0]
    rows = np.nonzero((yc >= view[2] - elev.dx) & (yc <= view[3] + elev.dx))[0]
    if not (cols.size and rows.size):
        return r
    i0, i1, j0, j1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    return {k: Raster(values=v.values[i0:i1, j0:j1], x0=v.x0 + j0 * v.dx, y0=v.y0 - i0 * v.dx, dx=v.dx, crs=v.crs)
            for k, v in r.items()}


def _base(ax, r: Dict[str, Raster], shade: np.ndarray, thr: float) -> None:
    """Hillshade, labelled elevation contours and the release outline."""
    elev = r["elevation"]
    ax.imshow(np.ma.masked_invalid(shade), cmap="gray", vmin=-0.6, vmax=1.0, extent=elev.extent(),
              origin="upper", interpolation="nearest")
    xc, yc = elev.centres()
    z = elev.values
    if np.any(np.isfinite(z)) and min(z.shape) >= 2:
        lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
        step = contour_interval(hi - lo)
        levels = np.arange(math.ceil(lo / step) * step, hi + 1e-9, step)
        if levels.size:
            cs = ax.contour(xc, yc, np.ma.masked_invalid(z), levels=levels, colors="0.2", linewidths=0.5, alpha=0.8)
            ax.clabel(cs, levels=levels[:: max(1, levels.size // 8)], fmt="%g m", fontsize=6, inline=True)
    rel = r.get("release_thickness")
    if rel is not None and np.nanmax(np.nan_to_num(rel.values, nan=0.0)) >= thr and min(z.shape) >= 2:
        ax.contour(xc, yc, np.nan_to_num(rel.values, nan=0.0), levels=[thr], colors="red", linewidths=1.2)
        ax.plot([], [], color="red", lw=1.2, label=f"release area (thickness >= {thr:g} m)")


def _map(r: Dict[str, Raster], name: str, shade, thr: float, view, out: Path, title: str,
         metadata: Optional[dict] = None) -> Path:
    label, cbar, scale, cmap_name = MAPS[name]
    v = r[name].values
    hide = ~visible(r, name, thr)
    data = np.ma.masked_array(np.where(hide, 0.0, v) * scale, mask=hide)
    aspect = (view[3] - view[2]) / max(view[1] - view[0], 1e-9)
    fig = Figure(figsize=(8.0, float(np.clip(6.4 * aspect + 1.4, 3.5, 9.0))), layout="constrained")
    ax = fig.add_subplot()
    _base(ax, r, shade, thr)
    cmap = matplotlib.colormaps[cmap_name].with_extremes(bad=(0.0, 0.0, 0.0, 0.0))
    shown = data.compressed()
    vmin = 0.0 if name != "arrival_time" or not shown.size else float(shown.min())
    vmax = float(shown.max()) if shown.size else 1.0
    im = ax.imshow(data, cmap=cmap, vmin=vmin, vmax=vmax if vmax > vmin else vmin + 1.0, alpha=0.85,
                   extent=r[name].extent(), origin="upper", interpolation="nearest")
    fig.colorbar(im, ax=ax, label=cbar, shrink=0.85)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x, easting (m)")
    ax.set_ylabel("y, northing (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_title(f"{label}{': ' + title if title else ''}")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize="small")
    return _save(fig, out / f"map_{name}.png", metadata)


def _front_travel(results, out: Path) -> Optional[Path]:
    ts = results.timeseries() if results is not None else {}
    if not ts:
        return None
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot()
    drawn = False
    for phase in results.phases or [p for p in PHASE_COLOURS if p in ts]:
        front = ts.get(phase, {}).get("front")
        if front is not None and np.any(np.isfinite(front)):
            ax.plot(ts["time"], front, "-", color=PHASE_COLOURS.get(phase), label=f"{phase} front")
            drawn = True
    if not drawn:
        return None
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("front travel distance from the highest release point (m)")
    ax.set_title("Front travel distance against time")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, out / "front_travel.png", png_metadata(results))


def draw_maps(results_dir: os.PathLike | str, out_dir: os.PathLike | str, *, threshold: float = 0.01,
              results=None, title: str = "") -> List[Path]:
    """Draw the maps of the rasters in ``results_dir/rasters`` (and
    ``front_travel.png`` from the time series of ``results``, opened from
    ``results_dir`` when None) into ``out_dir``; returns the files written.
    ``threshold`` (m): release outline and the thickness below which cells are
    transparent. Raises ValueError / OSError for missing or unreadable rasters."""
    out = Path(out_dir)
    thr = float(threshold)
    if results is None:
        from debrisflow.io import open_results

        try:
            results = open_results(results_dir)
        except (FileNotFoundError, OSError):
            results = None
    full = load_rasters(results_dir, str(results.attrs.get("run_id", "")) if results is not None else "")
    view = _view(full, thr)
    r = _crop(full, view)
    shade = hillshade(r["elevation"].values, r["elevation"].dx)
    meta = png_metadata(results)
    paths: List[Optional[Path]] = [_map(r, name, shade, thr, view, out, title, meta) for name in MAPS if name in r]
    paths.append(_front_travel(results, out))
    return [p for p in paths if p is not None]
