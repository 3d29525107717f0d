"""Release polygons from vector files (pyogrio + shapely), checked once.

A region ``{shape: polygons, file: ...}`` (alias ``geojson``) names any vector
file pyogrio (GDAL) reads: shapefile, GeoPackage, GeoJSON, FlatGeobuf, ... A
shapefile needs its ``.shx`` and ``.dbf`` beside it (:func:`missing_parts`). One
layer is read (``layer``, or the file's only one); every feature must be a
Polygon or MultiPolygon (holes are holes), valid in the OGC sense, with a
finite area, and overlap the DTM.

Thickness: each feature's value of ``thickness_attribute`` (default:
``thickness`` when the layer has that attribute), a number >= 0 in m (numeric
text is accepted). A feature whose value is null (or NaN, how shapefiles store
null) takes the region's constant height; with no height that is an error
naming the feature.

CRS: the file's own (pyogrio's metadata, from the ``.prj`` of a shapefile)
must be the DTM's (for a CRS-less DTM raster, ``bed.crs``); another CRS is an
error naming both (reproject the file, e.g. ``ogr2ogr -t_srs``). A file with no
CRS (a shapefile without ``.prj``) is taken in the DTM's CRS with a warning,
unless its coordinates all look like lon/lat degrees while the DTM lies far
outside that range (an error). GDAL reports EPSG:4326 for every GeoJSON
without a ``crs`` member (RFC 7946), so for GeoJSON EPSG:4326 counts as "no
CRS stated".

Invalid polygons (self-intersecting rings, rings of fewer than three distinct
points, ...) are an error with shapely's reason and where, not repaired
silently: a repair (``shapely.make_valid``, QGIS "Fix geometries") can change
the release area, so the user should see and choose it.

Every problem is one :class:`~debrisflow.terrain.TerrainError` whose message
names the file, the case field (``initial[0].region.file``), the value and
what is allowed; warnings are appended to the caller's list.
"""

from __future__ import annotations

import math
import warnings as _warnings
from pathlib import Path
from typing import List, NamedTuple, Optional

import numpy as np

from debrisflow.terrain import Terrain, TerrainError

POLYGON_TYPES = ("Polygon", "MultiPolygon")


class PolygonRegion(NamedTuple):
    """One feature: its (multi)polygon in map coordinates (m), its thickness
    (m) from the attribute or None (the region's height applies), and its
    name in messages ("feature 0 (FID 1)")."""

    geometry: object  # shapely Polygon or MultiPolygon
    thickness: Optional[float]
    name: str


def read_polygons(path, field: str, grid: Optional[Terrain], *, layer: Optional[str] = None,
                  thickness_attribute: Optional[str] = None,
                  warnings: Optional[List[str]] = None) -> List[PolygonRegion]:
    """The features of one layer of the vector file at ``path``.

    ``field``: the region's case field (``initial[0].region``); messages name
    its ``file``, ``layer`` or ``thickness_attribute``. ``grid``: the DTM
    (None: no CRS or placement checks, e.g. for a bounding box before the DTM
    window is read). Raises TerrainError; warnings go to ``warnings``."""
    import pyogrio
    from pyogrio.errors import DataLayerError, DataSourceError

    path = Path(path)
    ff, fl, ft = f"{field}.file", f"{field}.layer", f"{field}.thickness_attribute"
    if not path.exists():
        raise TerrainError(f"{path}: {ff}: no such file")
    lost = missing_parts(path)
    if lost:
        raise TerrainError(f"{path}: {ff}: the shapefile's {', '.join(q.name for q in lost)} missing beside it; a "
                           "shapefile is read with its .shx (index) and .dbf (attributes, e.g. thickness)")
    try:
        layers = [str(n) for n in pyogrio.list_layers(path)[:, 0]]
    except (DataSourceError, DataLayerError, OSError) as exc:
        raise TerrainError(f"{path}: {ff}: not a vector file pyogrio (GDAL) can read ({_one_line(exc)})") from None
    if layer is not None and layer not in layers:
        raise TerrainError(f"{path}: {fl}: no layer {layer!r}; the file has: {', '.join(layers) or 'none'}")
    if layer is None and len(layers) != 1:
        raise TerrainError(f"{path}: {fl}: the file has {len(layers)} layers ({', '.join(layers) or 'none'}); "
                           "name the one with the release polygons")
    name = layer if layer is not None else layers[0]
    try:
        info = pyogrio.read_info(path, layer=name)
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore")
            meta, fids, wkb, data = pyogrio.raw.read(path, layer=name, return_fids=True)
    except (DataSourceError, DataLayerError, OSError, ValueError) as exc:
        raise TerrainError(f"{path}: {ff}: layer {name!r} cannot be read ({_one_line(exc)})") from None
    if len(wkb) == 0:
        raise TerrainError(f"{path}: {ff}: layer {name!r} has no features; at least one polygon is required")
    names = [f"feature {k} (FID {int(fid)})" for k, fid in enumerate(fids)]
    geoms = _geometries(wkb, names, path, ff)
    fields = [str(f) for f in meta["fields"]]
    attr = thickness_attribute if thickness_attribute is not None else ("thickness" if "thickness" in fields else None)
    if attr is not None and attr not in fields:
        raise TerrainError(f"{path}: {ft}: layer {name!r} has no attribute {attr!r}; its attributes: "
                           f"{', '.join(fields) or 'none'}")
    values = data[fields.index(attr)] if attr is not None else [None] * len(geoms)
    thick = [_thickness(v, names[k], attr, path, ft) for k, v in enumerate(values)]
    out = [PolygonRegion(g, t, n) for g, t, n in zip(geoms, thick, names)]
    if grid is not None:
        _check_crs(out, meta.get("crs"), info.get("driver"), path, ff, grid, warnings)
        _check_placement(out, path, ff, grid)
    return out


def missing_parts(path) -> List[Path]:
    """The files a shapefile needs beside its ``.shp`` that are absent: the
    ``.shx`` index (without it GDAL will not open the file) and the ``.dbf``
    attributes (without it every thickness attribute would silently be
    missing). Other formats: []."""
    path = Path(path)
    if path.suffix.lower() != ".shp":
        return []
    lost = []
    for ext in (".shx", ".dbf"):
        alt = [path.with_suffix(ext), path.with_suffix(ext.upper())]
        if not any(q.exists() for q in alt):
            lost.append(alt[0])
    return lost


def thicknesses(polys: List[PolygonRegion], height: Optional[float], path, field: str) -> np.ndarray:
    """Each feature's thickness (m): its attribute, else ``height`` (the
    region's constant); an error naming the first feature with neither."""
    out = []
    for p in polys:
        if p.thickness is None and height is None:
            raise TerrainError(f"{path}: {field}: {p.name} has no thickness (attribute absent, null or NaN) and "
                               "the region gives no height; give every feature a thickness >= 0 (m) or the "
                               "region's height")
        out.append(p.thickness if p.thickness is not None else float(height))
    return np.asarray(out, dtype=np.float64)


def inside(geometry, x, y) -> np.ndarray:
    """Points (x, y) strictly inside a (multi)polygon (holes excluded): shapely.contains_xy.
    A point on an edge (of the outer ring or of a hole) is outside."""
    import shapely

    shapely.prepare(geometry)
    return shapely.contains_xy(geometry, np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))


def polygons_on_grid(polygons, grid: Terrain, field: str, default_thickness: Optional[float] = None) -> np.ndarray:
    """Thickness on the DTM grid from polygons: each cell whose centre is inside
    a polygon gets its thickness (or ``default_thickness``); where polygons
    overlap, the later one wins. ``polygons``: :class:`PolygonRegion` items, or
    (rings, thickness) pairs with rings[0] the outer ring (k x 2) and the
    others its holes."""
    import shapely

    out = np.zeros(grid.shape)
    xs, ys = grid.cell_centres()
    for k, item in enumerate(polygons):
        if isinstance(item, PolygonRegion):
            geom, th, name = item
        else:
            rings, th = item
            geom, name = shapely.Polygon(rings[0], rings[1:]), f"polygon {k}"
        h = th if th is not None else default_thickness
        if h is None:
            raise TerrainError(f"{field}: {name} has no thickness and no height was given; give the region's "
                               "height or a thickness attribute")
        x0, y0, x1, y1 = shapely.bounds(geom)
        cj = np.nonzero((xs >= x0) & (xs <= x1))[0]
        ci = np.nonzero((ys >= y0) & (ys <= y1))[0]
        if cj.size == 0 or ci.size == 0:
            continue
        X, Y = np.meshgrid(xs[cj], ys[ci])
        sub = out[ci[0]:ci[-1] + 1, cj[0]:cj[-1] + 1]
        sub[inside(geom, X, Y)] = h
    return out


# ------------------------------------------------------------------ checks
def _one_line(exc) -> str:
    return " ".join(str(exc).split())[:200]


def _geometries(wkb, names, path, ff) -> list:
    import shapely

    geoms = []
    for k, b in enumerate(wkb):
        g = shapely.from_wkb(b, on_invalid="ignore") if b is not None else None
        if g is None or g.is_empty:
            what = "no geometry" if b is None or g is not None else "a geometry shapely cannot build"
            raise TerrainError(f"{path}: {ff}: {names[k]} has {what}; every feature must be a Polygon or "
                               "MultiPolygon")
        if g.geom_type not in POLYGON_TYPES:
            raise TerrainError(f"{path}: {ff}: {names[k]} has geometry {g.geom_type!r}; allowed: "
                               f"{', '.join(POLYGON_TYPES)}")
        g = shapely.force_2d(g)
        if not np.isfinite(shapely.get_coordinates(g)).all():
            raise TerrainError(f"{path}: {ff}: {names[k]} has non-finite coordinates")
        if not g.is_valid:
            raise TerrainError(f"{path}: {ff}: {names[k]} is not a valid polygon ({shapely.is_valid_reason(g)}); "
                               "fix it in the GIS (e.g. QGIS 'Fix geometries', shapely.make_valid) and check "
                               "the release area")
        if not g.area > 0:
            raise TerrainError(f"{path}: {ff}: {names[k]} has zero area")
        geoms.append(g)
    return geoms


def _thickness(v, name, attr, path, ft) -> Optional[float]:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return None
    bad = isinstance(v, (bool, np.bool_))
    try:
        th = float(v)
    except (TypeError, ValueError):
        bad = True
    if bad or not math.isfinite(th) or th < 0:
        shown = v.item() if isinstance(v, np.generic) else v  # -1, not np.int32(-1)
        raise TerrainError(f"{path}: {ft}: {name} has {attr} = {shown!r}; a number >= 0 (m) is required")
    return th


def _check_crs(polys, crs_text, driver, path, ff, grid, warnings):
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    from .inputs import _grid_crs, _overlap, crs_name, dtm_bounds, same_crs

    dst = _grid_crs(grid)
    src = None
    if crs_text:
        try:
            src = CRS.from_user_input(crs_text)
        except CRSError:
            raise TerrainError(f"{path}: {ff}: its CRS {str(crs_text)[:80]!r} is not one PROJ knows") from None
    if src is not None and driver == "GeoJSON" and src.to_epsg() == 4326:
        src = None  # GDAL's default for a GeoJSON without a 'crs' member: nothing stated
    b = dtm_bounds(grid)
    if src is None:
        xy = np.concatenate([_coords(p.geometry) for p in polys])
        lonlat = (np.abs(xy[:, 0]) <= 180).all() and (np.abs(xy[:, 1]) <= 90).all()
        if lonlat and not _overlap(b, (-180.0, -90.0, 180.0, 90.0)):
            raise TerrainError(f"{path}: {ff}: coordinates (x {xy[:, 0].min():.6g}..{xy[:, 0].max():.6g}, "
                               f"y {xy[:, 1].min():.6g}..{xy[:, 1].max():.6g}) seem to be lon/lat degrees (WGS84) "
                               f"but the DTM is in metres ({crs_name(dst)}, x {b[0]:.1f}..{b[2]:.1f}, "
                               f"y {b[1]:.1f}..{b[3]:.1f}); the file must be in the DTM's CRS")
        if dst is not None and warnings is not None:
            warnings.append(f"{path}: {ff}: the file states no CRS (no .prj beside it?); taken in the DTM's "
                            f"{crs_name(dst)}")
        return
    if dst is not None and not same_crs(src, dst):
        deg = " (lon/lat degrees)" if src.is_geographic else ""
        raise TerrainError(f"{path}: {ff}: CRS {crs_name(src)}{deg} differs from the DTM's {crs_name(dst)}; the "
                           f"polygons must be in the DTM's CRS (reproject them, e.g. ogr2ogr -t_srs "
                           f"{crs_name(dst)})")


def _coords(g) -> np.ndarray:
    import shapely

    return shapely.get_coordinates(g)


def _check_placement(polys, path, ff, grid):
    import shapely

    from .inputs import _fmt_bounds, _overlap, dtm_bounds

    b = dtm_bounds(grid)
    for p in polys:
        x0, y0, x1, y1 = shapely.bounds(p.geometry)
        if not _overlap((x0, y0, x1, y1), b):
            raise TerrainError(f"{path}: {ff}: {p.name} ({_fmt_bounds((x0, y0, x1, y1))}) lies entirely outside "
                               f"the DTM ({_fmt_bounds(b)}); the polygons must lie on the terrain")
