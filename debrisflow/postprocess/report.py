"""The run report: ``report.json`` (machine-readable) and ``report.md``.

:func:`build_report` turns a run's results (:func:`debrisflow.io.open_results`)
into a plain dict; :func:`write_reports` writes it atomically. Quantities are
measured along the runout direction (``output.runout_direction``; default +x,
or downslope on an inclined plane). Units are in the key names (``_m``,
``_s``, ``_m_s``, ``_kg_m3``); the dimension-dependent ones (volume: m^3 in 2D,
m^2 in 1D; mass: kg or kg/m) are given in ``report["units"]``. Every key is
described in ``docs/output_format.md``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional

import numpy as np

import debrisflow
from debrisflow import diagnostics as dg
from debrisflow.io import atomic
from debrisflow.io.layout import REPORT_JSON, REPORT_MD, json_text
from debrisflow.io.snapshots import now_iso

REPORT_VERSION = 1
#: Mass lost (outflow, removed particles) above this fraction gets a warning.
MASS_LOSS_WARNING = 0.01


def _num(x) -> Optional[float]:
    """float, or None for NaN / missing (JSON has no NaN)."""
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _diff(a, b) -> Optional[float]:
    return None if a is None or b is None else a - b


def case_settings(results) -> dict:
    """Front threshold (m), deposit speed (m/s), dimension and runout direction
    from the case stored with the results (schema defaults when absent)."""
    case = results.case
    out = case.get("output") or {}
    bed = case.get("bed") or {}
    dim = results.dimension
    if dim is None and len(results):
        snap = results.snapshot(0)
        pos = next(iter(snap.phases.values()))["position"]
        dim = 1 if pos.ndim == 1 else pos.shape[1]
    dim = dim or 1
    direction = dg.runout_direction(
        dim, out.get("runout_direction"), bed.get("type", "horizontal"), float(bed.get("direction_deg", 0.0))
    )
    top = results.attrs.get("release_top")
    return {
        "dimension": int(dim),
        "front_threshold_m": float(out.get("front_threshold", 0.01)),
        "deposit_speed_m_s": float(out.get("deposit_speed", 0.01)),
        "runout_direction": [float(c) for c in direction],
        # on a DTM fronts are horizontal distances from the highest release point R, as the engine's monitor
        # measures them (engine.Engine.monitor); None: along runout_direction
        "runout_origin": ([float(c) for c in top[:2]] if bed.get("type") == "dtm" and top is not None else None),
    }


def phase_fronts(f: dict, cfg: dict):
    """(rear, front) of one phase's snapshot fields (m): along the runout
    direction, or on a DTM the smallest and largest horizontal distance from
    the highest release point R of the particles at least the front
    threshold deep (the definition of the monitor's fronts)."""
    thr = cfg["front_threshold_m"]
    origin = cfg.get("runout_origin")
    if origin is None:
        return dg.fronts(f["position"], f["height"], f["volume"], np.array(cfg["runout_direction"]), thr)
    if f["volume"].size == 0:
        return float("nan"), float("nan")
    pos = np.asarray(f["position"], dtype=float).reshape(f["volume"].size, -1)
    wet = np.asarray(f["height"]) >= thr
    if not wet.any():
        return float("nan"), float("nan")
    dist = np.hypot(pos[wet, 0] - origin[0], pos[wet, 1] - origin[1])
    return float(dist.min()), float(dist.max())


def front_series(results, phase, direction=None, threshold=None, snapshots=None) -> dict:
    """Front of ``phase`` against time: {'source': 'timeseries' | 'snapshots',
    'data': [[t (s), front (m) or None], ...]}, from /timeseries when it holds a
    front for the phase, else computed on every snapshot. ``direction`` and
    ``threshold`` (m) default to the case's :func:`case_settings`."""
    cfg = dict(case_settings(results))
    if direction is not None:
        cfg["runout_direction"] = list(direction)
    if threshold is not None:
        cfg["front_threshold_m"] = float(threshold)
    if snapshots is None:
        def snapshots():
            return (results.snapshot(i) for i in range(len(results)))
    ts = results.timeseries()
    col = ts.get(phase, {}).get("front") if ts else None
    if col is not None and np.any(np.isfinite(col)):
        return {"source": "timeseries", "data": [[float(t), _num(f)] for t, f in zip(ts["time"], col)]}
    data = []
    for snap in snapshots():
        f = snap.phases.get(phase)
        front = phase_fronts(f, cfg)[1] if f else None
        data.append([snap.time, _num(front)])
    return {"source": "snapshots", "data": data}


def _max_speed(results, phase, snapshots) -> dict:
    ts = results.timeseries()
    col = ts.get(phase, {}).get("max_speed") if ts else None
    if col is not None and np.any(np.isfinite(col)):
        i = int(np.nanargmax(col))
        return {"max_speed_m_s": float(col[i]), "max_speed_time_s": float(ts["time"][i]), "max_speed_source": "timeseries"}
    best, when = None, None
    for snap in snapshots():
        f = snap.phases.get(phase)
        if f is not None and f["velocity"].shape[0]:
            v = dg.max_speed(f["velocity"])
            if best is None or v > best:
                best, when = v, snap.time
    return {"max_speed_m_s": best, "max_speed_time_s": when, "max_speed_source": "snapshots"}


def _phase_report(results, phase, first, last, cfg, snapshots, warnings) -> dict:
    direction, thr = cfg["runout_direction"], cfg["front_threshold_m"]
    f0 = first.phases.get(phase)
    f1 = last.phases.get(phase)
    rho = results.density(phase)

    def fr(f):
        if f is None:
            return None, None
        rear, front = phase_fronts(f, cfg)
        return _num(rear), _num(front)

    rear0, front0 = fr(f0)
    rear1, front1 = fr(f1)
    vol0 = float(np.sum(f0["volume"])) if f0 is not None else 0.0
    vol1 = float(np.sum(f1["volume"])) if f1 is not None else 0.0
    rep = {
        "density_kg_m3": rho,
        "particles_initial": int(f0["volume"].size) if f0 is not None else 0,
        "particles_final": int(f1["volume"].size) if f1 is not None else 0,
        "initial_rear_m": rear0,
        "initial_front_m": front0,
        "rear_m": rear1,
        "front_m": front1,
        "extent_m": _diff(front1, rear1),
        # on a DTM the runout is the terrain section's: from R to the farthest point (here: the final front)
        "runout_m": front1 if cfg.get("runout_origin") is not None else _diff(front1, front0),
        "volume_initial": vol0,
        "volume_final": vol1,
    }
    if front1 is None:
        warnings.append(f"{phase}: no particle reaches the front threshold {thr:g} m at the end")

    dep = {"particles": 0, "rear_m": None, "front_m": None, "extent_m": None, "volume": 0.0, "max_height_m": None}
    if f1 is not None and f1["volume"].size:
        speed = np.sqrt(np.sum(np.asarray(f1["velocity"]).reshape(f1["volume"].size, -1) ** 2, axis=1))
        mask = (speed < cfg["deposit_speed_m_s"]) & (f1["height"] >= thr)
        if np.any(mask):
            d_rear, d_front = phase_fronts({k: np.asarray(v)[mask] for k, v in f1.items()}, cfg)
            dep = {
                "particles": int(mask.sum()),
                "rear_m": _num(d_rear),
                "front_m": _num(d_front),
                "extent_m": _num(d_front - d_rear),
                "volume": float(np.sum(f1["volume"][mask])),
                "max_height_m": float(np.max(f1["height"][mask])),
            }
    rep["deposit"] = dep
    rep.update(_max_speed(results, phase, snapshots))

    if rho is None:
        warnings.append(f"{phase}: density unknown, no mass balance")
        rep["mass"] = {"initial": None, "final": None, "lost": None, "relative_loss": None}
    else:
        m0, m1 = rho * vol0, rho * vol1
        rel = (m0 - m1) / m0 if m0 > 0 else None
        rep["mass"] = {"initial": m0, "final": m1, "lost": m0 - m1, "relative_loss": rel}
        if rel is not None and abs(rel) > MASS_LOSS_WARNING:
            warnings.append(f"{phase}: {100 * rel:.3g} % of the mass was lost (particles removed)")
    rep["front_vs_time"] = front_series(results, phase, direction, thr, snapshots)
    rep["fronts_measured"] = front_definition(cfg)
    return rep


def front_definition(cfg: dict) -> str:
    """What the fronts, rears and runouts of a report or plot are, in words."""
    if cfg.get("runout_origin") is not None:
        x, y = cfg["runout_origin"]
        return f"horizontal distance from the highest release point R (x = {x:.2f}, y = {y:.2f} m)"
    u = cfg["runout_direction"]
    return "position along " + ("+x" if len(u) == 1 and u[0] > 0 else "-x" if len(u) == 1 else
                                "(" + ", ".join(f"{c:.3g}" for c in u) + ")")


def build_report(results, *, observed_travel_angle_deg: Optional[float] = None) -> dict:
    """The report of ``results`` (a :class:`debrisflow.io.Results`) as a JSON-able dict.

    Per present phase: density; initial and final rear/front (m along the
    runout direction), extent and runout (final - initial front); the deposit
    at the last snapshot (|v| < deposit_speed and h >= front_threshold): rear,
    front, extent, volume, max height; the maximum speed over the run (time
    series, else snapshots); front against time; the mass balance between the
    first and last snapshots. Plus run statistics, case identity, versions and
    ``complete`` / ``warnings`` (incomplete results are flagged first).

    Runs on a DTM (a ``rasters/`` folder beside the snapshot file) also get
    ``terrain`` (:func:`debrisflow.postprocess.terrain_report.terrain_summary`
    at the front threshold): runout, travel angle (compared with
    ``observed_travel_angle_deg`` (deg) when given), areas and volumes; None
    with a warning when the rasters cannot be read. The observed angle
    defaults to the case's ``output.observed_travel_angle_deg``."""
    attrs = results.attrs
    if observed_travel_angle_deg is None:
        observed_travel_angle_deg = (results.case.get("output") or {}).get("observed_travel_angle_deg")
    warnings: List[str] = []
    if not results.complete:
        warnings.append(results.describe_status())
    cfg = case_settings(results)
    n = len(results)
    d = cfg["dimension"]
    report = {
        "report_version": REPORT_VERSION,
        "complete": bool(results.complete),
        "status": results.status,
        "status_message": results.status_message,
        "warnings": warnings,
        "source": results.path.name,
        "superseded_complete": (os.path.relpath(results.superseded, results.path.parent)
                                if results.superseded is not None else None),
        "generated": now_iso(),
        "case": {
            "title": (results.case.get("title") or attrs.get("title") or ""),
            "hash": attrs.get("case_hash"),
            "run_id": attrs.get("run_id"),
        },
        "versions": {
            "debrisflow": attrs.get("debrisflow_version"),
            "numpy": attrs.get("numpy_version"),
            "numba": attrs.get("numba_version"),
            "format_version": attrs.get("format_version"),
            "report_by": getattr(debrisflow, "__version__", None),
        },
        "height_convention": attrs.get("height_convention"),
        "coordinates": attrs.get("coordinates"),
        "settings": cfg,
        "units": {
            "length": "m",
            "time": "s",
            "speed": "m/s",
            "density": "kg/m^3",
            "volume": "m^3" if d == 2 else "m^2 (per unit width)",
            "mass": "kg" if d == 2 else "kg/m (per unit width)",
        },
        "snapshots": n,
        "time_initial_s": float(results.times[0]) if n else None,
        "time_final_s": float(results.times[-1]) if n else None,
        "phases": {},
        "run": _run_stats(results.stats, warnings),
    }
    _terrain(report, results, cfg, observed_travel_angle_deg, warnings)
    if report.get("terrain"):
        from debrisflow.postprocess.observed_report import observed_section

        report["observed"] = observed_section(results, report["terrain"], warnings)
    if n == 0:
        warnings.append("the results hold no snapshot")
        return report
    first, last = results.snapshot(0), (results.snapshot(-1) if n > 1 else None)
    last = last or first

    def snapshots():  # read lazily, only when the time series lacks a quantity
        return (results.snapshot(i) for i in range(n))

    for phase in results.phases:
        report["phases"][phase] = _phase_report(results, phase, first, last, cfg, snapshots, warnings)
    return report


def _terrain(report, results, cfg, observed, warnings) -> None:
    """Add ``report["terrain"]`` for results with a ``rasters/`` folder."""
    from debrisflow.postprocess import terrain_report as trep

    folder = results.path.parent
    if not trep.has_rasters(folder):
        return
    try:
        report["terrain"] = trep.terrain_summary(folder, cfg["front_threshold_m"],
                                                 observed_travel_angle_deg=observed, results=results)
    except (OSError, ValueError) as exc:  # unreadable rasters: the rest of the report still stands
        report["terrain"] = None
        warnings.append(f"terrain summary failed: {type(exc).__name__}: {exc}")


def _run_stats(stats: Optional[dict], warnings: List[str]) -> Optional[dict]:
    if stats is None:
        warnings.append("no run statistics: the run never finished")
        return None
    return {
        "status": stats.get("status"),
        "message": stats.get("message", ""),
        "end_time_s": stats.get("end_time"),
        "steps": stats.get("steps"),
        "dt_min_s": stats.get("dt_min"),
        "dt_max_s": stats.get("dt_max"),
        "wall_time_s": stats.get("wall_time"),
        "steps_on_threads": (stats.get("threads") or {}).get("steps_on", {}),
        "particles": stats.get("particles", {}),
        "removed": stats.get("removed", {}),
        "removed_volume": stats.get("removed_volume", {}),
        "eroded_volume": stats.get("eroded_volume", {}),
        "energy": stats.get("energy"),
    }


def write_reports(report: dict, output_dir: os.PathLike | str) -> List[Path]:
    """Write ``report.json`` and ``report.md`` into ``output_dir`` atomically
    (temporary file + os.replace); returns their paths."""
    from debrisflow.postprocess.markdown import render_markdown

    out = Path(output_dir)
    json_path = atomic.write_text(out / REPORT_JSON, json_text(report, indent=2) + "\n")
    md_path = atomic.write_text(out / REPORT_MD, render_markdown(report))
    return [json_path, md_path]
