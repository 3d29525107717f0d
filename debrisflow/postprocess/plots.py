"""PNG plots of a run (matplotlib, Agg canvas: no screen, no pyplot state).

1D cases: ``profiles.png`` (h_s dashed and total depth h = h_s + h_w solid, one
colour per snapshot time, as in Pastor et al. 2017 Figs. 3, 6-8),
``porosity.png`` (two-phase runs only, Fig. 4) and ``front.png`` (front
against time per phase, Fig. 9). 2D cases: ``depth_map.png`` (plan view of the
final flow depth with the initial outline) and ``front.png``. Runs on a DTM
(a ``rasters/`` folder beside the snapshot file) add the maps of
:func:`debrisflow.postprocess.maps.draw_maps`. Every file is written
atomically (temporary file, then os.replace).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional, Tuple

import matplotlib
import numpy as np
from matplotlib import cm, colors
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from debrisflow.io import atomic
from debrisflow.postprocess.report import case_settings, front_definition, front_series

PHASE_COLOURS = {"solid": "tab:brown", "fluid": "tab:blue"}
#: With more snapshots than this the times go on a colour bar, not a legend.
LEGEND_MAX_TIMES = 10
DPI = 150


def png_metadata(results) -> dict:
    """The PNG text chunks that say which run a plot shows: its run id and case hash."""
    attrs = results.attrs if results is not None else {}
    return {"Software": f"debrisflow {attrs.get('debrisflow_version', '')}".strip(),
            "Description": f"run_id={attrs.get('run_id', '')} case_hash={attrs.get('case_hash', '')} "
                           f"status={attrs.get('status', '')}"}


def _save(fig: Figure, path: Path, metadata: Optional[dict] = None) -> Path:
    FigureCanvasAgg(fig)
    with atomic.replacing(path) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI, metadata=metadata)
    return path


def _x(fields: dict) -> np.ndarray:
    return np.asarray(fields["position"], dtype=float).reshape(fields["volume"].size, -1)[:, 0]


def total_depth_1d(phases: dict) -> Tuple[np.ndarray, np.ndarray]:
    """(x, h) of the total flow depth along a 1D snapshot, sorted by x (m, m).

    At solid particles h is their ``flow_depth``; fluid particles contribute
    their ``flow_depth`` only where there is no solid, i.e. farther from the
    nearest solid particle than that particle's smoothing length."""
    solid, fluid = phases.get("solid"), phases.get("fluid")
    parts = []
    xs = _x(solid) if solid is not None else np.empty(0)
    if xs.size:
        parts.append((xs, solid["flow_depth"]))
    if fluid is not None and fluid["volume"].size:
        xw = _x(fluid)
        keep = np.ones(xw.size, dtype=bool)
        if xs.size:
            order = np.argsort(xs)
            xs_sorted = xs[order]
            reach = solid.get("smoothing_length")
            reach = reach[order] if reach is not None else np.full(xs.size, np.median(np.diff(xs_sorted)) if xs.size > 1 else 0.0)
            j = np.clip(np.searchsorted(xs_sorted, xw), 1, max(xs.size - 1, 1))
            left = np.clip(j - 1, 0, xs.size - 1)
            right = np.clip(j, 0, xs.size - 1)
            pick = np.where(np.abs(xw - xs_sorted[left]) <= np.abs(xs_sorted[right] - xw), left, right)
            keep = np.abs(xw - xs_sorted[pick]) > reach[pick]
        parts.append((xw[keep], fluid["flow_depth"][keep]))
    if not parts:
        return np.empty(0), np.empty(0)
    x = np.concatenate([p[0] for p in parts])
    h = np.concatenate([p[1] for p in parts])
    order = np.argsort(x, kind="stable")
    return x[order], h[order]


def _time_colours(fig, ax, times) -> list:
    """One colour per snapshot time (viridis); a colour bar when there are many."""
    t0, t1 = float(times[0]), float(times[-1])
    norm = colors.Normalize(vmin=t0, vmax=t1 if t1 > t0 else t0 + 1.0)
    cmap = matplotlib.colormaps["viridis"]
    cols = [cmap(norm(t)) for t in times]
    if len(times) > LEGEND_MAX_TIMES:
        fig.colorbar(cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="time t (s)")
    return cols


def _profiles(results, snaps, out: Path) -> Path:
    fig = Figure(figsize=(9, 4.8), layout="constrained")
    ax = fig.add_subplot()
    cols = _time_colours(fig, ax, results.times)
    two_phase = "solid" in results.phases and "fluid" in results.phases
    handles = []
    for snap, c in zip(snaps, cols):
        x, h = total_depth_1d(snap.phases)
        ax.plot(x, h, "-", color=c, lw=1.4)
        solid = snap.phases.get("solid")
        if two_phase and solid is not None and solid["volume"].size:
            xs = _x(solid)
            o = np.argsort(xs)
            ax.plot(xs[o], solid["height"][o], "--", color=c, lw=1.1)
        if len(snaps) <= LEGEND_MAX_TIMES:
            handles.append(Line2D([], [], color=c, lw=3, label=f"t = {snap.time:g} s"))
    if two_phase:
        handles += [
            Line2D([], [], color="k", ls="-", label="total h = h_s + h_w"),
            Line2D([], [], color="k", ls="--", label="solid h_s"),
        ]
    ax.set_xlabel("x (m)")
    ax.set_ylabel("height (m)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.set_title("Flow-depth profiles" + (" (solid dashed, total solid line)" if two_phase else f" ({results.phases[0]})"))
    if handles:
        ax.legend(handles=handles, fontsize="small", ncol=2 if len(handles) > 6 else 1)
    return _save(fig, out / "profiles.png", png_metadata(results))


def _porosity(results, snaps, out: Path) -> Optional[Path]:
    if not ("solid" in results.phases and "fluid" in results.phases):
        return None
    fig = Figure(figsize=(9, 4.8), layout="constrained")
    ax = fig.add_subplot()
    cols = _time_colours(fig, ax, results.times)
    drawn = False
    for snap, c in zip(snaps, cols):
        solid = snap.phases.get("solid")
        if solid is None or "porosity" not in solid or not solid["volume"].size:
            continue
        xs = _x(solid)
        o = np.argsort(xs)
        label = f"t = {snap.time:g} s" if len(snaps) <= LEGEND_MAX_TIMES else None
        ax.plot(xs[o], solid["porosity"][o], "-", color=c, lw=1.3, label=label)
        drawn = True
    if not drawn:
        return None
    ax.set_xlabel("x (m)")
    ax.set_ylabel("porosity n = h_w / h (-)")
    ax.set_ylim(0.0, 1.0)
    ax.grid(alpha=0.3)
    ax.set_title("Porosity at the solid particles")
    if len(snaps) <= LEGEND_MAX_TIMES:
        ax.legend(fontsize="small")
    return _save(fig, out / "porosity.png", png_metadata(results))


def _front(results, cfg, snaps, out: Path) -> Optional[Path]:
    fig = Figure(figsize=(7, 4.5), layout="constrained")
    ax = fig.add_subplot()
    drawn = False
    for phase in results.phases:
        series = front_series(results, phase, cfg["runout_direction"], cfg["front_threshold_m"], lambda: iter(snaps))
        data = np.array([[t, np.nan if f is None else f] for t, f in series["data"]], dtype=float).reshape(-1, 2)
        if data.size and np.any(np.isfinite(data[:, 1])):
            ax.plot(data[:, 0], data[:, 1], "-", color=PHASE_COLOURS.get(phase), label=f"{phase} front")
            drawn = True
    if not drawn:
        return None
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("front: distance from R (m)" if cfg.get("runout_origin") is not None
                  else f"front position along {direction_label(cfg['runout_direction'])} (m)")
    ax.set_title(f"Front (height contour {cfg['front_threshold_m']:g} m) against time", fontsize="medium")
    ax.text(0.01, 0.01, front_definition(cfg), transform=ax.transAxes, fontsize="x-small", va="bottom")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, out / "front.png", png_metadata(results))


def direction_label(u) -> str:
    """'+x' / '-x' in 1D, '(u_x, u_y)' in 2D."""
    if len(u) == 1:
        return "+x" if u[0] > 0 else "-x"
    return "(" + ", ".join(f"{c:.3g}" for c in u) + ")"


def _outline(ax, snap) -> None:
    """Contour of the cells occupied by the particles of ``snap`` (any phase)."""
    pos = [np.asarray(f["position"]).reshape(-1, 2) for f in snap.phases.values() if f["volume"].size]
    spacing = [np.sqrt(f["volume"] / np.maximum(f["height"], 1e-12)) for f in snap.phases.values() if f["volume"].size]
    if not pos:
        return
    p = np.concatenate(pos)
    dx = 1.5 * float(np.median(np.concatenate(spacing)))
    lo, hi = p.min(axis=0) - 2 * dx, p.max(axis=0) + 2 * dx
    nbins = np.clip(np.ceil((hi - lo) / max(dx, 1e-12)).astype(int), 3, 800)
    counts, ex, ey = np.histogram2d(p[:, 0], p[:, 1], bins=nbins, range=[[lo[0], hi[0]], [lo[1], hi[1]]])
    cx, cy = 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ey[1:] + ey[:-1])
    ax.contour(cx, cy, (counts > 0).T.astype(float), levels=[0.5], colors="k", linewidths=1.0, linestyles="--")
    ax.plot([], [], "k--", lw=1.0, label=f"initial outline (t = {snap.time:g} s)")


def _depth_map(results, out: Path) -> Path:
    first, last = results.snapshot(0), results.snapshot(-1)
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    ax = fig.add_subplot()
    depths = [f["flow_depth"] for f in last.phases.values() if f["volume"].size]
    vmax = float(max(np.max(d) for d in depths)) if depths else 1.0
    norm = colors.Normalize(vmin=0.0, vmax=vmax if vmax > 0 else 1.0)
    for phase in ("fluid", "solid"):  # solid drawn on top
        f = last.phases.get(phase)
        if f is None or not f["volume"].size:
            continue
        p = np.asarray(f["position"]).reshape(-1, 2)
        size = max(2.0, 4000.0 / max(p.shape[0], 1) ** 0.75)
        ax.scatter(p[:, 0], p[:, 1], c=f["flow_depth"], s=size, cmap="viridis", norm=norm, linewidths=0)
    fig.colorbar(cm.ScalarMappable(norm=norm, cmap="viridis"), ax=ax, label="flow depth h (m)")
    _outline(ax, first)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Flow depth at t = {last.time:g} s")
    ax.legend(loc="upper right", fontsize="small")
    ax.grid(alpha=0.2)
    return _save(fig, out / "depth_map.png", png_metadata(results))


def draw_plots(results, output_dir: os.PathLike | str) -> List[Path]:
    """Draw the plots of ``results`` into ``output_dir``; returns the files
    written (only what exists: no porosity plot for a single-phase run, none
    at all without snapshots)."""
    out = Path(output_dir)
    if len(results) == 0 or not results.phases:
        return []
    cfg = case_settings(results)
    paths: List[Optional[Path]] = []
    if cfg["dimension"] == 1:
        snaps = [results.snapshot(i) for i in range(len(results))]
        paths += [_profiles(results, snaps, out), _porosity(results, snaps, out), _front(results, cfg, snaps, out)]
    else:
        paths.append(_depth_map(results, out))
        ts = results.timeseries()
        need = not all("front" in ts.get(p, {}) for p in results.phases)
        snaps = [results.snapshot(i) for i in range(len(results))] if need else []
        paths.append(_front(results, cfg, snaps, out))
    from debrisflow.postprocess.terrain_report import has_rasters

    if has_rasters(results.path.parent):
        from debrisflow.postprocess.maps import draw_maps

        title = results.case.get("title") or results.attrs.get("title") or ""
        paths += draw_maps(results.path.parent, out, threshold=cfg["front_threshold_m"], results=results, title=title)
    return [p for p in paths if p is not None]
