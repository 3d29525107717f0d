"""Runout, travel angle, areas and volumes of a run on a DTM, from the rasters
of ``<output>/rasters/`` (and the snapshots for the flow path):
:func:`terrain_summary`, the ``terrain`` section of ``report.json``.

All rasters share the DTM grid (cell size dx (m), cell area A = dx^2 (m^2));
thicknesses are vertical (m), so a volume is sum(thickness) * A (m^3).
Definitions (threshold h_min (m), normally ``output.front_threshold``):

* highest release point R: the cell centre of greatest elevation among the
  cells with release_thickness >= h_min; farthest deposit point D: among the
  cells with deposit_thickness >= h_min, the one farthest from R horizontally
  (first in row order on ties);
* runout length L = |D - R| horizontal (m), drop dZ = z(R) - z(D) (m), travel
  angle (Fahrboeschung) alpha = atan(dZ / L) (deg);
* runout along the flow path: the length along the terrain surface (3D,
  elevations interpolated bilinearly in elevation.tif) of the polyline
  R -> centre of mass of the flow at each snapshot (all phases, weighted by
  particle volume) -> D; each segment is cut at the grid lines and into steps
  of at most dx / 4, the 3D length of a step is sqrt(ds^2 + dz^2) (ds alone
  where z is NODATA). Without 2D snapshots the polyline is R -> D;
* areas: cells with the quantity >= h_min, times A; volumes: the sum of the
  whole raster (all valid cells) times A.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

from debrisflow.records import PHASES

RASTERS_DIR = "rasters"
#: The rasters summarised (file stem -> meaning); per-phase variants add _solid / _fluid.
RASTERS = {
    "elevation": "DTM window of the run (m)",
    "release_thickness": "release thickness (m)",
    "deposit_thickness": "deposit thickness (m)",
    "max_flow_depth": "maximum flow depth (m)",
    "max_velocity": "maximum speed (m/s)",
    "max_pressure": "maximum pressure (Pa)",
    "arrival_time": "first arrival time (s)",
    "erosion_depth": "eroded bed depth (m)",
}
#: Steps of the along-path integration: at most this fraction of a cell.
PATH_STEP_CELLS = 0.25


@dataclass
class Raster:
    """A band of a north-up GeoTIFF: ``values`` (ny, nx) float64 with NaN for
    NODATA; ``x0``, ``y0`` the centre of cell (0, 0) (m), ``dx`` the cell size (m)."""

    values: np.ndarray
    x0: float
    y0: float
    dx: float
    crs: str = ""
    run_id: str = ""  # the tag of the run that wrote it ("" for files without one)

    @property
    def cell_area(self) -> float:
        return self.dx * self.dx

    def centre(self, i: int, j: int):
        return self.x0 + j * self.dx, self.y0 - i * self.dx

    def extent(self):
        """(left, right, bottom, top) of the cell edges (m), for imshow."""
        ny, nx = self.values.shape
        h = 0.5 * self.dx
        return (self.x0 - h, self.x0 + (nx - 1) * self.dx + h, self.y0 - (ny - 1) * self.dx - h, self.y0 + h)

    def centres(self):
        """1-D x (columns) and y (rows) of the cell centres (m)."""
        ny, nx = self.values.shape
        return self.x0 + self.dx * np.arange(nx), self.y0 - self.dx * np.arange(ny)

    def sample(self, x, y) -> np.ndarray:
        """Bilinear interpolation between cell centres at points (m); points in
        the outer half cells take the edge values, NaN outside the raster or
        next to NODATA."""
        z = self.values
        ny, nx = z.shape
        fx = (np.asarray(x, float) - self.x0) / self.dx
        fy = (self.y0 - np.asarray(y, float)) / self.dx
        outside = (fx < -0.5) | (fx > nx - 0.5) | (fy < -0.5) | (fy > ny - 0.5)
        fx, fy = np.clip(fx, 0, nx - 1), np.clip(fy, 0, ny - 1)
        j = np.minimum(np.floor(fx).astype(int), max(nx - 2, 0))
        i = np.minimum(np.floor(fy).astype(int), max(ny - 2, 0))
        tx, ty = fx - j, fy - i
        j1, i1 = np.minimum(j + 1, nx - 1), np.minimum(i + 1, ny - 1)
        v = ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i, j1] + (1 - tx) * ty * z[i1, j] + tx * ty * z[i1, j1])
        return np.where(outside, np.nan, v)


def read_raster(path: os.PathLike | str) -> Raster:
    """Band 1 of a north-up raster with square cells, NODATA as NaN."""
    import rasterio

    with rasterio.open(path) as src:
        t = src.transform
        if t.b != 0 or t.d != 0 or t.e >= 0 or not math.isclose(t.a, -t.e, rel_tol=1e-6):
            raise ValueError(f"{path}: not a north-up raster with square cells (transform {tuple(t)[:6]})")
        values = src.read(1, masked=True).astype(np.float64).filled(np.nan)
        crs = src.crs.to_string() if src.crs else ""
        run_id = src.tags().get("run_id", "")
    dx = float(t.a)
    return Raster(values=values, x0=t.c + 0.5 * dx, y0=t.f - 0.5 * dx, dx=dx, crs=crs, run_id=run_id)


def load_rasters(results_dir: os.PathLike | str, run_id: str = "") -> Dict[str, Raster]:
    """Every ``rasters/*.tif`` of an output directory by file stem; they must
    share elevation.tif's grid (ValueError naming the file otherwise) and,
    when ``run_id`` is given, carry that run id (MixedRunsError otherwise)."""
    from debrisflow.io.run_dir import MixedRunsError

    folder = Path(results_dir) / RASTERS_DIR
    rasters = {p.stem: read_raster(p) for p in sorted(folder.glob("*.tif"))}
    if run_id:
        for name, r in rasters.items():
            if r.run_id != run_id:
                raise MixedRunsError(f"{folder / (name + '.tif')} is from run {r.run_id or '(no run id)'}, not "
                                     f"from run {run_id} of the snapshots: the files of two runs cannot be combined")
    if "elevation" not in rasters:
        raise ValueError(f"{folder}: no elevation.tif (the DTM window of the run)")
    ref = rasters["elevation"]
    for name, r in rasters.items():
        if r.values.shape != ref.values.shape or not np.allclose((r.x0, r.y0, r.dx), (ref.x0, ref.y0, ref.dx)):
            raise ValueError(f"{folder / (name + '.tif')} is not on the grid of elevation.tif")
    return rasters


def _num(x) -> Optional[float]:
    return float(x) if x is not None and np.isfinite(x) else None


def _point(r: Raster, elev: Raster, i: int, j: int) -> dict:
    x, y = r.centre(i, j)
    return {"x_m": x, "y_m": y, "z_m": _num(elev.values[i, j])}


def _area(r: Optional[Raster], thr: float) -> Optional[float]:
    return None if r is None else float(np.count_nonzero(np.nan_to_num(r.values, nan=-np.inf) >= thr) * r.cell_area)


def _volume(r: Optional[Raster]) -> Optional[float]:
    return None if r is None else float(np.nansum(r.values) * r.cell_area)


def _max(r: Optional[Raster]) -> Optional[float]:
    return None if r is None or not np.any(np.isfinite(r.values)) else float(np.nanmax(r.values))


def path_length(points: np.ndarray, elev: Raster):
    """(3D length along the surface, horizontal length) of a polyline of map
    points (k, 2) (m), as defined in the module docstring."""
    total3, total2 = 0.0, 0.0
    for a, b in zip(points[:-1], points[1:]):
        d = b - a
        seg = float(math.hypot(*d))
        if seg == 0.0:
            continue
        n = max(1, int(math.ceil(seg / (PATH_STEP_CELLS * elev.dx))))
        s = [np.linspace(0.0, 1.0, n + 1)]
        for c, origin, sign in ((0, elev.x0, 1.0), (1, elev.y0, -1.0)):  # grid-line crossings
            if d[c] != 0.0:
                k0, k1 = sorted(((a[c] - origin) * sign / elev.dx, (b[c] - origin) * sign / elev.dx))
                lines = origin + sign * elev.dx * np.arange(math.ceil(k0), math.floor(k1) + 1)
                s.append((lines - a[c]) / d[c])
        s = np.unique(np.clip(np.concatenate(s), 0.0, 1.0))
        z = elev.sample(a[0] + s * d[0], a[1] + s * d[1])
        ds, dz = np.diff(s) * seg, np.diff(z)
        total3 += float(np.sum(np.where(np.isfinite(dz), np.hypot(ds, np.nan_to_num(dz)), ds)))
        total2 += seg
    return total3, total2


def centre_of_mass_path(snapshots_path: os.PathLike | str) -> np.ndarray:
    """(k, 2) volume-weighted centre (m) of all phases' particles at each
    snapshot with particles, in time order; (0, 2) for 1D results."""
    from debrisflow.io.results import _open

    out = []
    with _open(Path(snapshots_path)) as f:
        snaps = f.get("snapshots")
        for name in sorted(snaps.keys()) if snaps is not None else []:
            group = snaps[name]
            if "time" not in group.attrs:
                continue
            wsum, vsum = np.zeros(2), 0.0
            for p in PHASES:
                if p in group and group[p]["position"].ndim == 2 and group[p]["position"].shape[1] == 2:
                    v = group[p]["volume"][()]
                    wsum += v @ group[p]["position"][()]
                    vsum += float(v.sum())
            if vsum > 0:
                out.append(wsum / vsum)
    return np.array(out, dtype=float).reshape(-1, 2)


def _runout(r: Dict[str, Raster], thr: float, com: np.ndarray, observed, top=None) -> dict:
    """Travel from the highest release point R to the farthest deposit cell.
    ``top``: the run's R (x, y, z) (root attribute release_top: the highest
    released particle, the origin of the monitor's fronts), else the highest
    cell of release_thickness.tif (the particles' splat, wider by a smoothing
    length)."""
    elev, rel, dep = r["elevation"], r.get("release_thickness"), r.get("deposit_thickness")
    out = {"release_point": None, "deposit_point": None, "horizontal_m": None, "drop_m": None,
           "travel_angle_deg": None, "observed_travel_angle_deg": _num(observed), "travel_angle_difference_deg": None,
           "along_path_m": None, "along_path_horizontal_m": None, "path_points": 0, "path_source": None}
    if rel is None:
        return out
    z_rel = np.where((np.nan_to_num(rel.values, nan=-np.inf) >= thr) & np.isfinite(elev.values), elev.values, -np.inf)
    if not np.isfinite(z_rel.max()):
        return out
    ir, jr = np.unravel_index(int(np.argmax(z_rel)), z_rel.shape)
    out["release_point"] = _point(elev, elev, ir, jr)
    xr, yr = elev.centre(ir, jr)
    if top is not None:
        xr, yr = float(top[0]), float(top[1])
        out["release_point"] = {"x_m": xr, "y_m": yr, "z_m": float(top[2])}
    if dep is None or not np.any(np.nan_to_num(dep.values, nan=-np.inf) >= thr):
        return out
    xc, yc = elev.centres()
    dist = np.hypot(xc[None, :] - xr, yc[:, None] - yr)
    dist = np.where(np.nan_to_num(dep.values, nan=-np.inf) >= thr, dist, -1.0)
    idp, jdp = np.unravel_index(int(np.argmax(dist)), dist.shape)
    out["deposit_point"] = _point(elev, elev, idp, jdp)
    L = float(dist[idp, jdp])
    z0, z1 = out["release_point"]["z_m"], out["deposit_point"]["z_m"]
    out["horizontal_m"] = L
    if z0 is not None and z1 is not None:
        out["drop_m"] = z0 - z1
        out["travel_angle_deg"] = math.degrees(math.atan2(z0 - z1, L)) if L > 0 else None
    if out["travel_angle_deg"] is not None and out["observed_travel_angle_deg"] is not None:
        out["travel_angle_difference_deg"] = out["travel_angle_deg"] - out["observed_travel_angle_deg"]
    pts = np.vstack([[(xr, yr)], com, [elev.centre(idp, jdp)]])
    out["along_path_m"], out["along_path_horizontal_m"] = path_length(pts, elev)
    out["path_points"] = int(pts.shape[0])
    out["path_source"] = "snapshots" if com.shape[0] else "straight"
    return out


def _phase(r: Dict[str, Raster], phase: str, thr: float) -> Optional[dict]:
    dep, depth, press = (r.get(f"{k}_{phase}") for k in ("deposit_thickness", "max_flow_depth", "max_pressure"))
    if dep is None and depth is None and press is None:
        return None
    volume = _volume(dep)
    if dep is None and phase == "fluid" and "deposit_thickness_solid" in r and "deposit_thickness" in r:
        volume = _volume(r["deposit_thickness"]) - _volume(r["deposit_thickness_solid"])  # total - solid
    return {"deposit_area_m2": _area(dep, thr), "deposit_volume_m3": volume, "inundated_area_m2": _area(depth, thr),
            "max_flow_depth_m": _max(depth), "max_pressure_pa": _max(press)}


def terrain_summary(results_dir: os.PathLike | str, threshold: float, *, observed_travel_angle_deg=None,
                    results=None) -> dict:
    """The ``terrain`` section of the report (JSON-able) of the output
    directory ``results_dir`` with a ``rasters/`` folder; ``threshold`` h_min (m).
    ``results``: its :class:`debrisflow.io.Results` (opened here when None)
    for the flow path and the run statistics. Raises ValueError / OSError for
    missing or unreadable rasters."""
    if results is None:
        from debrisflow.io import open_results

        try:
            results = open_results(results_dir)
        except (FileNotFoundError, OSError):
            results = None
    r = load_rasters(results_dir, str(results.attrs.get("run_id", "")) if results is not None else "")
    thr = float(threshold)
    elev = r["elevation"]
    com = centre_of_mass_path(results.path) if results is not None and len(results) else np.empty((0, 2))
    stats = (results.stats if results is not None else None) or {}
    dep, rel, ero = r.get("deposit_thickness"), r.get("release_thickness"), r.get("erosion_depth")
    phases = {p: s for p in PHASES if (s := _phase(r, p, thr)) is not None}
    return {
        "threshold_m": thr,
        "crs": elev.crs,
        "cell_size_m": elev.dx,
        "rasters": sorted(r),
        "runout": _runout(r, thr, com, observed_travel_angle_deg,
                          results.attrs.get("release_top") if results is not None else None),
        "release": {"area_m2": _area(rel, thr), "volume_m3": _volume(rel), "max_thickness_m": _max(rel)},
        "deposit": {"area_m2": _area(dep, thr), "volume_m3": _volume(dep), "max_thickness_m": _max(dep)},
        "inundated_area_m2": _area(r.get("max_flow_depth"), thr),
        "maxima": {"flow_depth_m": _max(r.get("max_flow_depth")), "velocity_m_s": _max(r.get("max_velocity")),
                   "pressure_pa": _max(r.get("max_pressure")), "arrival_time_s": _max(r.get("arrival_time"))},
        "erosion": None if ero is None else {"area_m2": _area(ero, thr), "volume_m3": _volume(ero),
                                             "max_depth_m": _max(ero)},
        "run": {"removed_particles": stats.get("removed", {}), "removed_volume_m3": stats.get("removed_volume", {}),
                "eroded_volume_m3": stats.get("eroded_volume", {})},
        "phases": phases,
    }


def has_rasters(results_dir: os.PathLike | str) -> bool:
    """True when the output directory has a ``rasters/`` folder (a DTM run)."""
    return (Path(results_dir) / RASTERS_DIR).is_dir()


__all__: List[str] = ["terrain_summary", "has_rasters", "load_rasters", "read_raster", "Raster", "path_length",
                      "centre_of_mass_path", "RASTERS_DIR"]
