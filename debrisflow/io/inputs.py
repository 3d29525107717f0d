"""Input rasters and polygons of a case, brought onto the DTM grid, checked once.

Everything here runs before the run, at the edge (DESIGN.md habit 1): each
problem is one :class:`~debrisflow.terrain.TerrainError` whose one-line message
names the file, the case field (``initial[0].region.thickness``), the offending
value and what is allowed. Warnings are returned as strings for the caller to
show.

Rasters (:func:`read_on_grid`): band 1 of anything rasterio reads (GeoTIFF, ESRI
ASCII grid with or without its ``.prj``), returned on the DTM's cells.

- No CRS (an ``.asc`` without ``.prj``): the DTM's CRS (its own or ``bed.crs``);
  silently when the raster has the DTM's cells, else with a warning naming it.
- Another CRS: an error naming both, unless ``reproject=True`` (then
  ``rasterio.warp.reproject`` onto the DTM grid, with a warning).
- The DTM's grid: read as is. The DTM's cell size with an origin offset by whole
  cells (e.g. the DTM is a window of the raster's grid): copied cell by cell,
  nothing interpolated.
- Any other grid: resampled onto the DTM grid with a warning saying from which
  grid to which. Continuous fields (porosity, erodible depth): bilinear.
  Thickness: the raster is padded with a border of zeros (thickness is zero
  beyond it), then ``Resampling.average`` (area-weighted mean of the source
  cells) when the DTM cells are coarser, bilinear otherwise; the result is then
  rescaled by one factor so that its volume sum(h) dx^2 equals the raster's
  volume inside the DTM's bounds (source cells weighted by the fraction of
  their area inside; for a rotated or reprojected raster, cells whose centre
  falls inside). The factor is printed in the warning; it is within a few per
  cent of 1 unless the release is only a few cells across.

Values outside the raster and at its NODATA: thickness and erodible depth 0,
porosity NaN (not given: the case's porosity applies there). Value checks, on
the cells read, before any resampling: thickness >= 0, depth >= 0,
0 <= porosity <= 1.

Polygons (:func:`read_polygons`): any vector file pyogrio reads, as shapely
geometries, in :mod:`debrisflow.io.vectors`.
"""

from __future__ import annotations

import contextlib
import math
import re
from pathlib import Path
from typing import List, Tuple

import numpy as np

from debrisflow.terrain import LOCAL_CRS, Terrain, TerrainError, open_raster, read_failure

KINDS = ("thickness", "porosity", "depth")
_TOL = 1e-6  # grid coincidence, in cells


# ------------------------------------------------------------------ small helpers
@contextlib.contextmanager
def _cells_readable(path: Path, field: str):
    """Reading a raster's cells: a rasterio read error (a truncated file) becomes a TerrainError."""
    from rasterio.errors import RasterioError

    try:
        yield
    except RasterioError as exc:
        raise read_failure(path, field, exc) from None



def dtm_bounds(grid: Terrain) -> Tuple[float, float, float, float]:
    """(left, bottom, right, top) of the DTM's cells (m)."""
    ny, nx = grid.shape
    h = 0.5 * grid.dx
    return grid.x0 - h, grid.y0 - (ny - 1) * grid.dx - h, grid.x0 + (nx - 1) * grid.dx + h, grid.y0 + h


def _num(v: float) -> str:
    """A coordinate in m, up to mm, no trailing zeros."""
    return f"{v:.3f}".rstrip("0").rstrip(".")


def _fmt_bounds(b) -> str:
    return f"x {_num(b[0])}..{_num(b[2])}, y {_num(b[1])}..{_num(b[3])}"


def _overlap(a, b) -> bool:
    """Do two (left, bottom, right, top) boxes share some area?"""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def crs_name(crs) -> str:
    """'EPSG:32632' when the CRS has an EPSG code, else the name in its WKT."""
    if crs is None:
        return "no CRS"
    epsg = crs.to_epsg()
    if epsg:
        return f"EPSG:{epsg}"
    m = re.match(r'\s*\w+\["([^"]+)"', crs.to_wkt())
    return m.group(1) if m else crs.to_string()[:60]


def same_crs(a, b) -> bool:
    if a == b:
        return True
    ea, eb = a.to_epsg(), b.to_epsg()
    return ea is not None and ea == eb


def _grid_crs(grid: Terrain):
    from rasterio.crs import CRS

    return CRS.from_wkt(grid.crs) if grid.crs else None


def _describe(width, height, transform, bounds) -> str:
    a, e = transform.a, -transform.e
    cells = f"{a:g} m" if math.isclose(a, e, rel_tol=1e-9) else f"{a:g} x {e:g}"
    return f"{width} x {height} cells of {cells}, {_fmt_bounds(bounds)}"


# ------------------------------------------------------------------ rasters
def read_on_grid(path, grid: Terrain, field: str, *, reproject: bool = False,
                 kind: str = "thickness") -> Tuple[np.ndarray, List[str]]:
    """Band 1 of the raster at ``path`` on the cells of ``grid``: an (ny, nx)
    float64 array (m for thickness and depth, - for porosity) and the warnings.

    ``kind``: ``thickness`` (>= 0, NODATA and outside 0, volume-conserving
    resampling), ``depth`` (erodible depth >= 0, NODATA and outside 0, bilinear)
    or ``porosity`` (0..1, NODATA and outside NaN, bilinear). See the module
    docstring for the CRS and grid rules. Raises TerrainError."""
    from rasterio.warp import transform_bounds

    if kind not in KINDS:
        raise TerrainError(f"{path}: {field}: kind '{kind}' unknown; allowed: {', '.join(KINDS)}")
    path = Path(path)
    src = open_raster(path, field)
    warnings: List[str] = []
    with src, _cells_readable(path, field):
        dst_crs = _grid_crs(grid)
        src_crs = src.crs
        if src_crs is None and dst_crs is None:
            from rasterio.crs import CRS

            warnings.append(f"{path}: {field}: neither the raster nor the DTM has a CRS; taken as the same")
            src_crs = dst_crs = CRS.from_string(LOCAL_CRS)  # any one CRS: the resampling is then planar
        elif src_crs is None:  # on the DTM's cells: plainly the DTM's CRS; elsewhere assumed so, said
            if not _on_cells(src.transform, grid.transform):
                warnings.append(f"{path}: {field}: the raster has no CRS (no .prj beside it?) and is not on the "
                                f"DTM's cells; assumed the DTM's {crs_name(dst_crs)}")
            src_crs = dst_crs
        elif dst_crs is None:
            warnings.append(f"{path}: {field}: the DTM has no CRS; the raster's {crs_name(src_crs)} "
                            "is taken as the DTM's (not checked)")
            dst_crs = src_crs
        reprojected = not same_crs(src_crs, dst_crs)
        if reprojected and not reproject:
            raise TerrainError(f"{path}: {field}: CRS {crs_name(src_crs)} differs from the DTM's "
                               f"{crs_name(dst_crs)}; give the raster in the DTM's CRS "
                               "(e.g. gdalwarp -t_srs) or allow reprojection (reproject: true)")
        if reprojected:
            warnings.append(f"{path}: {field}: reprojected from {crs_name(src_crs)} to the DTM's "
                            f"{crs_name(dst_crs)} (reproject: true)")
        src_bounds = tuple(src.bounds)
        in_dst = transform_bounds(src_crs, dst_crs, *src_bounds) if reprojected else src_bounds
        if not _overlap(in_dst, dtm_bounds(grid)):
            raise TerrainError(f"{path}: {field}: the raster ({_fmt_bounds(in_dst)}) does not overlap "
                               f"the DTM ({_fmt_bounds(dtm_bounds(grid))}); it must cover part of the terrain")
        t, dt = src.transform, grid.transform
        rotated = t.b != 0 or t.d != 0
        same_cells = (not reprojected and not rotated and math.isclose(t.a, dt.a, rel_tol=1e-9)
                      and math.isclose(t.e, dt.e, rel_tol=1e-9))
        col = (dt.c - t.c) / dt.a if same_cells else 0.0
        row = (dt.f - t.f) / dt.e if same_cells else 0.0
        if same_cells and abs(col - round(col)) < _TOL and abs(row - round(row)) < _TOL:
            out = _copy_aligned(src, grid, round(row), round(col), kind, path, field, warnings)
        else:
            out = _resample(src, grid, src_crs, dst_crs, kind, path, field, warnings, reprojected)
    return out, warnings


def _on_cells(t, dt) -> bool:
    """Does a raster with transform t have the DTM's cells (size, orientation,
    origin offset by whole cells)?"""
    if t.b != 0 or t.d != 0 or not (math.isclose(t.a, dt.a, rel_tol=1e-9) and math.isclose(t.e, dt.e, rel_tol=1e-9)):
        return False
    col, row = (dt.c - t.c) / dt.a, (dt.f - t.f) / dt.e
    return abs(col - round(col)) < _TOL and abs(row - round(row)) < _TOL


def _read_checked(src, window, kind, path, field, warnings) -> Tuple[np.ndarray, np.ndarray]:
    """Band 1 (float64) and its valid mask, with the value checks of ``kind``
    (and, for a thickness, a warning for the holes in the release)."""
    band = src.read(1, window=window, masked=True).astype(np.float64)  # integer rasters too
    vals = np.asarray(band.filled(np.nan))
    valid = ~np.ma.getmaskarray(band) & ~np.isnan(vals)
    if kind == "thickness":
        _warn_holes(vals, valid, abs(src.transform.a * src.transform.e), path, field, warnings)
    v = vals[valid]
    if np.isinf(v).any():
        raise TerrainError(f"{path}: {field}: {int(np.isinf(v).sum())} cells are infinite; "
                           "finite values or NODATA are required")
    if kind in ("thickness", "depth"):
        neg = v < 0
        if neg.any():
            what = "thickness" if kind == "thickness" else "erodible depth"
            raise TerrainError(f"{path}: {field}: {int(neg.sum())} cells have negative {what} (minimum "
                               f"{v.min():g} m); {what} must be >= 0 (NODATA counts as 0)")
    else:
        bad = (v < 0) | (v > 1)
        if bad.any():
            raise TerrainError(f"{path}: {field}: {int(bad.sum())} cells have porosity outside [0, 1] "
                               f"(min {v.min():g}, max {v.max():g}); porosity n = h_w / h must be in [0, 1]")
    return vals, valid


def _warn_holes(vals, valid, cell_area, path, field, warnings) -> None:
    """Cells without a value (NaN or NODATA) enclosed by the release's positive
    cells are holes in it, taken as 0: say how many and about how much volume
    they leave out (at the release's mean thickness around them)."""
    from scipy import ndimage

    pos = valid & (np.nan_to_num(vals, nan=0.0) > 0.0)
    if not pos.any() or valid.all():
        return
    hole = ndimage.binary_fill_holes(pos) & ~valid
    n = int(hole.sum())
    if n == 0:
        return
    rim = ndimage.binary_dilation(hole) & pos
    mean = float(vals[rim].mean())
    warnings.append(f"{path}: {field}: {n} cells without a value (NaN or NODATA) lie inside the release; they "
                    f"are taken as 0 m, leaving out about {n * cell_area * mean:.4g} m3 at the thickness around "
                    f"them ({mean:.3g} m). Fill them if they are part of the release")


def _fill(kind):
    return np.nan if kind == "porosity" else 0.0


def _copy_aligned(src, grid, row_off, col_off, kind, path, field, warnings):
    """The raster has the DTM's cells; DTM cell (i, j) is raster cell (i + row_off, j + col_off)."""
    from rasterio.windows import Window

    ny, nx = grid.shape
    r0, r1 = max(0, row_off), min(src.height, row_off + ny)
    c0, c1 = max(0, col_off), min(src.width, col_off + nx)
    out = np.full((ny, nx), _fill(kind))
    vals, valid = _read_checked(src, Window(c0, r0, c1 - c0, r1 - r0), kind, path, field, warnings)
    out[r0 - row_off:r1 - row_off, c0 - col_off:c1 - col_off] = np.where(valid, vals, _fill(kind))
    covered = (r1 - r0) * (c1 - c0)
    if covered < ny * nx:
        warnings.append(f"{path}: {field}: the raster ({_describe(src.width, src.height, src.transform, src.bounds)}) "
                        f"has the DTM's cells but covers only {covered} of its {ny * nx} cells; copied "
                        f"without resampling, {'NaN' if kind == 'porosity' else '0'} elsewhere")
    return out


def _resample(src, grid, src_crs, dst_crs, kind, path, field, warnings, reprojected):
    from affine import Affine
    from rasterio.warp import Resampling, reproject, transform_bounds

    vals, valid = _read_checked(src, None, kind, path, field, warnings)
    t = src.transform
    b = transform_bounds(src_crs, dst_crs, *src.bounds) if reprojected else tuple(src.bounds)
    src_dx = math.sqrt(((b[2] - b[0]) / src.width) * ((b[3] - b[1]) / src.height))  # in DTM units
    ny, nx = grid.shape
    out = np.full((ny, nx), np.nan)
    if kind == "thickness":
        a = np.where(valid, vals, 0.0)
        k = math.ceil(grid.dx / src_dx) + 1  # a zero border at least one DTM cell wide
        padded = np.pad(a, k)
        method = Resampling.average if grid.dx > src_dx * (1 + 1e-9) else Resampling.bilinear
        reproject(padded, out, src_transform=t @ Affine.translation(-k, -k), src_crs=src_crs,
                  dst_transform=grid.transform, dst_crs=dst_crs, resampling=method,
                  src_nodata=None, dst_nodata=np.nan)
        out = np.clip(np.nan_to_num(out, nan=0.0), 0.0, None)
        v_src = _volume_inside(a, t, src_crs, dst_crs, grid, reprojected)
        v_dst = float(out.sum()) * grid.dx ** 2
        if math.isfinite(v_src) and v_dst > 0:
            factor = v_src / v_dst
            out *= factor
            how = (f"{method.name}, volume rescaled by {factor:.4f} to the raster's {v_src:.6g} m3 "
                   "inside the DTM")
        elif math.isfinite(v_src):
            how = f"{method.name}, no positive thickness inside the DTM"
        else:
            how = f"{method.name}, volume {v_dst:.6g} m3 as resampled (source cells in degrees: not rescaled)"

    else:
        a = np.where(valid, vals, np.nan)
        method = Resampling.bilinear
        reproject(a, out, src_transform=t, src_crs=src_crs, dst_transform=grid.transform, dst_crs=dst_crs,
                  resampling=method, src_nodata=np.nan, dst_nodata=np.nan)
        if kind == "depth":
            out = np.nan_to_num(out, nan=0.0)
        else:
            out = np.clip(out, 0.0, 1.0)  # bilinear stays in range; guard round-off
        how = "bilinear"
    dt = grid.transform
    warnings.append(f"{path}: {field}: resampled from the raster's grid "
                    f"({_describe(src.width, src.height, t, src.bounds)}) to the DTM's "
                    f"({_describe(nx, ny, dt, dtm_bounds(grid))}) ({how})")
    return out


def _volume_inside(a, t, src_crs, dst_crs, grid, reprojected) -> float:
    """Volume (m3) of the source thickness inside the DTM's bounds: exact area
    fractions for a north-up raster in the DTM's CRS, else centres inside."""
    left, bottom, right, top = dtm_bounds(grid)
    area = abs(t.a * t.e - t.b * t.d)
    if not reprojected and t.b == 0 and t.d == 0:
        xe = t.c + t.a * np.arange(a.shape[1] + 1)
        ye = t.f + t.e * np.arange(a.shape[0] + 1)
        fx = np.clip(np.minimum(np.maximum(xe[:-1], xe[1:]), right) - np.maximum(np.minimum(xe[:-1], xe[1:]), left),
                     0, None) / abs(t.a)
        fy = np.clip(np.minimum(np.maximum(ye[:-1], ye[1:]), top) - np.maximum(np.minimum(ye[:-1], ye[1:]), bottom),
                     0, None) / abs(t.e)
        return float(fy @ a @ fx) * area
    from rasterio.warp import transform

    i, j = np.nonzero(a > 0)
    if i.size == 0:
        return 0.0
    xs = t.c + t.a * (j + 0.5) + t.b * (i + 0.5)
    ys = t.f + t.d * (j + 0.5) + t.e * (i + 0.5)
    if reprojected:
        xs, ys = transform(src_crs, dst_crs, list(np.atleast_1d(xs)), list(np.atleast_1d(ys)))
        if src_crs.is_geographic:  # cell areas in degrees mean nothing: keep the resampler's volume
            return float("nan")
    xs, ys = np.asarray(xs), np.asarray(ys)
    inside = (xs > left) & (xs < right) & (ys > bottom) & (ys < top)
    return float(a[i, j][inside].sum()) * area


def check_release(thickness_grid: np.ndarray, grid: Terrain, field: str, source) -> float:
    """Check a release thickness on the DTM grid; return its volume sum(h) dx^2 (m3).

    ``source``: the raster's path (its bounds are compared with the DTM's
    before anything is read, so a raster elsewhere is reported as such) or any
    text naming where the thickness came from. Errors: a raster that does not
    overlap the DTM; no DTM cell with thickness > 0 (the release lies entirely
    outside the DTM, or is zero); cells with thickness > 0 on NODATA of the DTM
    (how many, and the coordinates of the first)."""
    t = np.asarray(thickness_grid, dtype=np.float64)
    if t.shape != grid.shape:
        raise TerrainError(f"{source}: {field}: thickness array of shape {t.shape}, the DTM grid is {grid.shape}")
    b = _raster_bounds(Path(str(source)), grid)
    if b is not None and not _overlap(b, dtm_bounds(grid)):
        raise TerrainError(f"{source}: {field}: the release raster ({_fmt_bounds(b)}) lies entirely "
                           f"outside the DTM ({_fmt_bounds(dtm_bounds(grid))}); it must overlap the terrain")
    pos = np.nan_to_num(t, nan=0.0) > 0
    if not pos.any():
        raise TerrainError(f"{source}: {field}: no DTM cell has thickness > 0 (maximum "
                           f"{np.nanmax(t) if np.isfinite(t).any() else float('nan'):g} m): the release lies "
                           f"entirely outside the DTM ({_fmt_bounds(dtm_bounds(grid))}) or is empty; "
                           "it must put mass on the terrain")
    bad = pos & ~np.isfinite(grid.z)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        x, y = grid.x0 + j * grid.dx, grid.y0 - i * grid.dx
        raise TerrainError(f"{source}: {field}: {int(bad.sum())} cells with thickness > 0 lie on NODATA of the "
                           f"DTM, the first at x = {x:.2f}, y = {y:.2f}; the release must lie on valid terrain")
    return float(t[pos].sum()) * grid.dx ** 2


def _raster_bounds(p: Path, grid: Terrain):
    """The bounds of the raster at p in the DTM's CRS (header only), or None
    when p is not a raster file (e.g. a GeoJSON, or just a description)."""
    if not p.is_file():
        return None
    import rasterio
    from rasterio.errors import RasterioIOError
    from rasterio.warp import transform_bounds

    try:
        with rasterio.open(p) as src:
            b, crs = tuple(src.bounds), src.crs
    except RasterioIOError:
        return None
    dst_crs = _grid_crs(grid)
    if crs is not None and dst_crs is not None and not same_crs(crs, dst_crs):
        b = transform_bounds(crs, dst_crs, *b)
    return b
