"""Input rasters and polygons of a case, brought onto the DTM grid, checked once.

Everything here runs before the run, at the edge (DESIGN.md habit 1): each
problem is one :class:`~debrisflow.terrain.TerrainError` whose one-line message
names the file, the case field (``initial[0].region.thickness``), the offending
value and what is allowed. Warnings are returned as strings for the caller to
show.

Rasters (:func:`read_on_grid`): band 1 of anything rasterio reads (GeoTIFF, ESRI
ASCII grid with or without its ``.prj``), returned on the DTM's cells.

- No CRS (an ``.asc`` without ``.prj``): the DTM's CRS is assumed, with a warning.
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

Polygons (:func:`read_polygons`): GeoJSON with the json stdlib. Each polygon is
returned as a list of rings, (k, 2) arrays of map coordinates with the closing
vertex dropped: ``rings[0]`` the outer ring, the others its holes. A point is
inside the polygon when a ray from it crosses the edges of all its rings an odd
number of times (even-odd rule, :func:`inside_rings`), which makes holes holes
whatever their orientation.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from debrisflow.terrain import LOCAL_CRS, Terrain, TerrainError

KINDS = ("thickness", "porosity", "depth")
_TOL = 1e-6  # grid coincidence, in cells


# ------------------------------------------------------------------ small helpers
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
    import rasterio
    from rasterio.errors import RasterioIOError
    from rasterio.warp import transform_bounds

    if kind not in KINDS:
        raise TerrainError(f"{path}: {field}: kind '{kind}' unknown; allowed: {', '.join(KINDS)}")
    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{path}: {field}: no such file")
    try:
        src = rasterio.open(path)
    except RasterioIOError as exc:
        raise TerrainError(f"{path}: {field}: not a raster rasterio can read ({exc})") from None
    warnings: List[str] = []
    with src:
        dst_crs = _grid_crs(grid)
        src_crs = src.crs
        if src_crs is None and dst_crs is None:
            from rasterio.crs import CRS

            warnings.append(f"{path}: {field}: neither the raster nor the DTM has a CRS; taken as the same")
            src_crs = dst_crs = CRS.from_string(LOCAL_CRS)  # any one CRS: the resampling is then planar
        elif src_crs is None:
            if dst_crs is not None:
                warnings.append(f"{path}: {field}: the raster has no CRS (no .prj beside it?); "
                                f"assumed the DTM's {crs_name(dst_crs)}")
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


def _read_checked(src, window, kind, path, field) -> Tuple[np.ndarray, np.ndarray]:
    """Band 1 (float64) and its valid mask, with the value checks of ``kind``."""
    band = src.read(1, window=window, masked=True).astype(np.float64)  # integer rasters too
    vals = np.asarray(band.filled(np.nan))
    valid = ~np.ma.getmaskarray(band) & ~np.isnan(vals)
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


def _fill(kind):
    return np.nan if kind == "porosity" else 0.0


def _copy_aligned(src, grid, row_off, col_off, kind, path, field, warnings):
    """The raster has the DTM's cells; DTM cell (i, j) is raster cell (i + row_off, j + col_off)."""
    from rasterio.windows import Window

    ny, nx = grid.shape
    r0, r1 = max(0, row_off), min(src.height, row_off + ny)
    c0, c1 = max(0, col_off), min(src.width, col_off + nx)
    out = np.full((ny, nx), _fill(kind))
    vals, valid = _read_checked(src, Window(c0, r0, c1 - c0, r1 - r0), kind, path, field)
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

    vals, valid = _read_checked(src, None, kind, path, field)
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


# ------------------------------------------------------------------ polygons
class PolygonRegion(NamedTuple):
    """One polygon: ``rings[0]`` the outer ring, the others holes, each a (k, 2)
    array of map coordinates (m) without the closing vertex; ``thickness`` the
    feature's ``thickness`` property (m) or None."""

    rings: List[np.ndarray]
    thickness: Optional[float]


def inside_rings(x, y, rings) -> np.ndarray:
    """Even-odd point-in-polygon test of the points (x, y) against all the
    rings of one polygon (holes excluded whatever their orientation)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    inside = np.zeros(x.shape, dtype=bool)
    for ring in rings:
        x1, y1 = ring[:, 0], ring[:, 1]
        x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
        for k in range(len(ring)):
            if y1[k] == y2[k]:
                continue
            cross = ((y1[k] > y) != (y2[k] > y)) & (x < (x2[k] - x1[k]) * (y - y1[k]) / (y2[k] - y1[k]) + x1[k])
            inside ^= cross
    return inside


def polygons_on_grid(polygons, grid: Terrain, field: str, default_thickness: Optional[float] = None) -> np.ndarray:
    """Thickness on the DTM grid from polygons: each cell whose centre is inside
    a polygon gets its ``thickness`` (or ``default_thickness``); where polygons
    overlap, the later one wins."""
    out = np.zeros(grid.shape)
    xs, ys = grid.cell_centres()
    for k, (rings, th) in enumerate(polygons):
        h = th if th is not None else default_thickness
        if h is None:
            raise TerrainError(f"{field}: polygon {k} has no 'thickness' property and no height was given; "
                               "give the region's height or a thickness property")
        lo, hi = rings[0].min(axis=0), rings[0].max(axis=0)
        cj = np.nonzero((xs >= lo[0]) & (xs <= hi[0]))[0]
        ci = np.nonzero((ys >= lo[1]) & (ys <= hi[1]))[0]
        if cj.size == 0 or ci.size == 0:
            continue
        X, Y = np.meshgrid(xs[cj], ys[ci])
        m = inside_rings(X, Y, rings)
        sub = out[ci[0]:ci[-1] + 1, cj[0]:cj[-1] + 1]
        sub[m] = h
    return out


_GEOM_TYPES = ("FeatureCollection", "Feature", "Polygon", "MultiPolygon")


def read_polygons(path, field: str, grid: Terrain) -> List[PolygonRegion]:
    """The polygons of a GeoJSON file (FeatureCollection, Feature, Polygon or
    MultiPolygon), one :class:`PolygonRegion` per polygon (a MultiPolygon gives
    several, sharing the feature's thickness). Coordinates must be in the DTM's
    CRS: an old-style ``crs`` member naming another CRS is an error; without
    one, coordinates that all look like lon/lat degrees while the DTM lies far
    outside that range are an error. Raises TerrainError."""
    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{path}: {field}: no such file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise TerrainError(f"{path}: {field}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except UnicodeDecodeError:
        raise TerrainError(f"{path}: {field}: not a text (UTF-8) GeoJSON file") from None
    if not isinstance(doc, dict) or doc.get("type") not in _GEOM_TYPES:
        got = doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        raise TerrainError(f"{path}: {field}: GeoJSON type {got!r}; allowed: {', '.join(_GEOM_TYPES)}")
    _check_geojson_crs(doc, path, field, grid)
    if doc["type"] == "FeatureCollection":
        feats = doc.get("features")
        if not isinstance(feats, list):
            raise TerrainError(f"{path}: {field}: the FeatureCollection has no 'features' list")
    elif doc["type"] == "Feature":
        feats = [doc]
    else:
        feats = [{"type": "Feature", "geometry": doc, "properties": {}}]
    out: List[PolygonRegion] = []
    for k, feat in enumerate(feats):
        geom = feat.get("geometry") if isinstance(feat, dict) else None
        gtype = geom.get("type") if isinstance(geom, dict) else None
        if gtype not in ("Polygon", "MultiPolygon"):
            raise TerrainError(f"{path}: {field}: feature {k} has geometry {gtype!r}; allowed: Polygon, MultiPolygon")
        th = _thickness_property(feat, k, path, field)
        polys = [geom.get("coordinates")] if gtype == "Polygon" else geom.get("coordinates")
        if not isinstance(polys, list) or not polys:
            raise TerrainError(f"{path}: {field}: feature {k} has no coordinates")
        for poly in polys:
            out.append(PolygonRegion(_rings(poly, k, path, field), th))
    if not out:
        raise TerrainError(f"{path}: {field}: no polygons in the file; at least one Polygon is required")
    _check_placement(out, path, field, grid, has_crs="crs" in doc)
    return out


def _thickness_property(feat, k, path, field) -> Optional[float]:
    props = feat.get("properties") or {}
    if not isinstance(props, dict) or props.get("thickness") is None:
        return None
    th = props["thickness"]
    if isinstance(th, bool) or not isinstance(th, (int, float)) or not math.isfinite(th) or th < 0:
        raise TerrainError(f"{path}: {field}: feature {k} has thickness {th!r}; a number >= 0 (m) is required")
    return float(th)


def _rings(poly, k, path, field) -> List[np.ndarray]:
    if not isinstance(poly, list) or not poly:
        raise TerrainError(f"{path}: {field}: feature {k}: a polygon must be a list of rings")
    rings = []
    for r, ring in enumerate(poly):
        try:
            a = np.array([[float(p[0]), float(p[1])] for p in ring], dtype=np.float64)
        except (TypeError, ValueError, IndexError):
            raise TerrainError(f"{path}: {field}: feature {k} ring {r}: positions must be [x, y] numbers") from None
        if a.size and not np.isfinite(a).all():
            raise TerrainError(f"{path}: {field}: feature {k} ring {r}: non-finite coordinates")
        if len(a) > 1 and np.array_equal(a[0], a[-1]):
            a = a[:-1]
        if len(a) < 3:
            raise TerrainError(f"{path}: {field}: feature {k} ring {r} has {len(a)} distinct vertices; "
                               "a ring needs at least 3")
        x, y = a[:, 0], a[:, 1]
        if 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) == 0.0:
            raise TerrainError(f"{path}: {field}: feature {k} ring {r} has zero area")
        rings.append(a)
    return rings


def _check_geojson_crs(doc, path, field, grid):
    if "crs" not in doc or doc["crs"] is None:
        return
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    c = doc["crs"]
    props = c.get("properties", {}) if isinstance(c, dict) else {}
    name = props.get("name") if isinstance(props, dict) else None
    if name is None and isinstance(props, dict) and "code" in props:
        name = f"EPSG:{props['code']}"
    if not isinstance(name, str):
        raise TerrainError(f"{path}: {field}: 'crs' member {json.dumps(c)[:80]} not understood; "
                           "name the CRS (e.g. \"urn:ogc:def:crs:EPSG::32632\") or drop the member")
    try:
        crs = CRS.from_user_input(name)
    except CRSError:
        raise TerrainError(f"{path}: {field}: 'crs' {name!r} is not a CRS PROJ knows") from None
    dst = _grid_crs(grid)
    if dst is not None and not same_crs(crs, dst):
        raise TerrainError(f"{path}: {field}: CRS {crs_name(crs)} ({name}) differs from the DTM's "
                           f"{crs_name(dst)}; the polygons must be in the DTM's CRS")


def _check_placement(polys, path, field, grid, has_crs):
    b = dtm_bounds(grid)
    allpts = np.concatenate([r for p in polys for r in p.rings])
    lonlat = (np.abs(allpts[:, 0]) <= 180).all() and (np.abs(allpts[:, 1]) <= 90).all()
    if not has_crs and lonlat and not _overlap(b, (-180.0, -90.0, 180.0, 90.0)):
        raise TerrainError(f"{path}: {field}: coordinates (x {allpts[:, 0].min():.6g}..{allpts[:, 0].max():.6g}, "
                           f"y {allpts[:, 1].min():.6g}..{allpts[:, 1].max():.6g}) seem to be WGS84 degrees "
                           f"(lon/lat) but the DTM is in metres ({_fmt_bounds(b)}); the file must be in the "
                           "DTM's CRS")
    for k, p in enumerate(polys):
        lo, hi = p.rings[0].min(axis=0), p.rings[0].max(axis=0)
        if not _overlap((lo[0], lo[1], hi[0], hi[1]), b):
            raise TerrainError(f"{path}: {field}: polygon {k} ({_fmt_bounds((lo[0], lo[1], hi[0], hi[1]))}) "
                               f"lies entirely outside the DTM ({_fmt_bounds(b)})")
