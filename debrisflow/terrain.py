"""Digital terrain models: reading, checking, and the bed surface the flow
sees, built once before the run (MODEL.md section 3).

A :class:`Terrain` holds the elevations Z (m) of a north-up raster on its cell
centres, NaN outside the domain (NODATA). The flow does not see the raw
cells: it sees **the bed at the flow's scale**, the DTM smoothed by a
Gaussian of standard deviation ``bed_sigma`` (m; ``bed.smoothing``, by
default the particles' kernel support radius, at least two cells:
terrain_setup.bed_scale), and represented by one C2 cubic B-spline through
the smoothed cell values (numerics/bed_spline.py). Elevation, slope and
curvature at a particle are exact derivatives of that one surface, which is
what makes the flow's energy balance hold (a frictionless point mass keeps
its energy, numerics/surface.py); interpolating them separately from
finite differences of the raw cells did not: cell noise fed energy into
thin, fast particles until they ran away. Smoothing leaves planes unchanged
(the raster is padded by point reflection at its edges) and shifts a
quadratic surface by a constant only, so analytic beds keep their answers.

``sample`` gives Z, Z_x, Z_y, Z_xx, Z_xy, Z_yy of that surface at particle
positions; the grid fields ``zx``, ``zy``, ``zxx``, ``zxy``, ``zyy`` are
central differences of the smoothed bed on the cells (for converting
release thicknesses), and ``z`` stays the DTM as read (rasters, erosion).

Geometry of the surface z = Z(x, y) (|grad Z| = tan theta):
    unit normal            n = (-Z_x, -Z_y, 1) / sqrt(1 + |grad Z|^2)
    cos theta              = 1 / sqrt(1 + |grad Z|^2)
    curvature along a horizontal velocity u (for the centripetal term of
    g_n): kappa_u = (u^T H u) / |u|^2 * cos^3 theta (H the Hessian of Z),
    which is 0 on a plane. How the engine uses these (horizontal coordinates
    with metric factors) is the terrain step of the engine, not this module.

Only rasters in a projected CRS with metre units and square cells are
accepted; anything else is a :class:`TerrainError` naming the file, what is
wrong and what is allowed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Tuple

import numpy as np


class TerrainError(ValueError):
    """A DTM that cannot be used, with one message saying why."""


@dataclass
class Terrain:
    """A north-up elevation raster. Cell (i, j) (row i from the north, column
    j from the west) has its centre at x = x0 + j dx, y = y0 - i dx."""

    z: np.ndarray  # (ny, nx) m, NaN outside the domain
    x0: float  # x of the centre of column 0 (m)
    y0: float  # y of the centre of row 0 (m), the northernmost
    dx: float  # cell size (m), square cells
    crs: str = ""  # WKT of the CRS
    source: str = ""
    bed_sigma: float = 0.0  # Gaussian standard deviation of the flow-scale bed (m); 0: the cells as they are

    def __post_init__(self):
        self.z = np.ascontiguousarray(self.z, dtype=np.float64)
        self.changed()

    def set_bed_scale(self, sigma: float) -> None:
        """Smooth the bed the flow sees at this scale (m) from now on."""
        self.bed_sigma = float(sigma)
        self.changed()

    def changed(self) -> None:
        """Forget the flow-scale bed (z or bed_sigma changed): rebuilt when next used."""
        self._spline = None
        self._grid = None

    def bed_z(self) -> np.ndarray:
        """Elevations of the flow-scale bed on the cells (m), NaN on NODATA."""
        return self._bed()[2]

    def _bed(self):
        """(spline coefficients, validity mask, smoothed elevations), built once."""
        if self._spline is None:
            self._spline = flow_scale_bed(self.z, self.dx, self.bed_sigma)
        return self._spline

    def _derivs(self):
        if self._grid is None:
            self._grid = derivatives(self.bed_z(), self.dx)
        return self._grid

    # the flow-scale bed's derivatives on the cells (central differences; for release thicknesses)
    zx = property(lambda self: self._derivs()[0])
    zy = property(lambda self: self._derivs()[1])
    zxx = property(lambda self: self._derivs()[2])
    zxy = property(lambda self: self._derivs()[3])
    zyy = property(lambda self: self._derivs()[4])

    @property
    def shape(self) -> Tuple[int, int]:
        return self.z.shape

    @property
    def transform(self):
        """The rasterio/affine transform of the cell corners."""
        from affine import Affine

        return Affine(self.dx, 0.0, self.x0 - 0.5 * self.dx, 0.0, -self.dx, self.y0 + 0.5 * self.dx)

    def cell_centres(self) -> Tuple[np.ndarray, np.ndarray]:
        ny, nx = self.z.shape
        return self.x0 + self.dx * np.arange(nx), self.y0 - self.dx * np.arange(ny)

    def sample(self, x: np.ndarray, y: np.ndarray) -> dict:
        """Z, Z_x, Z_y, Z_xx, Z_xy, Z_yy of the flow-scale bed at the points,
        and ``inside`` (False outside the raster or where any of the four
        cells around the point is NODATA; the fields are NaN there)."""
        from .numerics.bed_spline import sample_spline

        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        out = np.empty((6, x.size))
        inside = np.empty(x.size, dtype=np.bool_)
        coef, valid, _ = self._bed()
        sample_spline(coef, SPLINE_PAD, valid, self.x0, self.y0, self.dx, x.ravel(), y.ravel(), out, inside)
        keys = ("z", "zx", "zy", "zxx", "zxy", "zyy")
        res = {k: out[i].reshape(x.shape) for i, k in enumerate(keys)}
        res["inside"] = inside.reshape(x.shape)
        return res


# ------------------------------------------------------------------ the flow-scale bed
SPLINE_PAD = 8  # cells of padding around the spline coefficients: the prefilter's edge effect decays as 0.27^k
GAUSS_TRUNCATE = 4.0  # the Gaussian is cut at this many standard deviations


def flow_scale_bed(z: np.ndarray, dx: float, sigma: float):
    """The bed as the flow sees it: (spline coefficients padded by
    SPLINE_PAD, validity mask (uint8), smoothed elevations with NaN on
    NODATA).

    NODATA cells take the value of the nearest valid cell first (they are
    never inside the bed, but the smoothing and the spline reach into them),
    then the raster is padded by point reflection (2 Z_edge - Z_inside: a
    plane continues as itself), smoothed by a Gaussian of ``sigma`` (m) and
    prefiltered into cubic B-spline coefficients."""
    from scipy import ndimage

    valid = np.isfinite(z)
    filled = z
    if not valid.any():  # nothing inside: a bed of NaN that every point lies outside of
        filled = np.zeros_like(z)
    elif not valid.all():
        idx = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
        filled = z[tuple(idx)]
    reach = int(math.ceil(GAUSS_TRUNCATE * sigma / dx)) if sigma > 0 else 0
    pad = SPLINE_PAD + reach
    zp = np.pad(filled, pad, mode="reflect", reflect_type="odd") if min(z.shape) > 1 else np.pad(filled, pad, mode="edge")
    if sigma > 0:
        zp = ndimage.gaussian_filter(zp, sigma / dx, mode="nearest", truncate=GAUSS_TRUNCATE)
    zp = zp[reach:zp.shape[0] - reach, reach:zp.shape[1] - reach]
    coef = np.ascontiguousarray(ndimage.spline_filter(zp, order=3, mode="mirror"))
    smooth = zp[SPLINE_PAD:-SPLINE_PAD, SPLINE_PAD:-SPLINE_PAD].copy()
    smooth[~valid] = np.nan
    return coef, valid.astype(np.uint8), smooth


# ------------------------------------------------------------------ geometry
def derivatives(z: np.ndarray, dx: float):
    """First and second derivatives of Z on the grid (x east, y north).

    Central differences where both neighbours are valid, second-order
    one-sided ones where one is NODATA or off the raster (so exact for
    quadratic surfaces everywhere), NaN where no neighbour is valid."""
    zx = _d1(z, dx, axis=1)
    zy = -_d1(z, dx, axis=0)  # rows run southwards
    zxx = _d2(z, dx, axis=1)
    zyy = _d2(z, dx, axis=0)
    zxy = -_d1(zx, dx, axis=0)
    return zx, zy, zxx, zxy, zyy


def _shift(a, k, axis):
    """a shifted by k cells along axis, NaN-filled."""
    out = np.full_like(a, np.nan)
    src = [slice(None)] * 2
    dst = [slice(None)] * 2
    if k > 0:
        src[axis], dst[axis] = slice(k, None), slice(None, -k)
    else:
        src[axis], dst[axis] = slice(None, k), slice(-k, None)
    out[tuple(dst)] = a[tuple(src)]
    return out


def _d1(a, dx, axis):
    """Central; else second-order one-sided (exact for quadratics); else first order."""
    plus, minus = _shift(a, 1, axis), _shift(a, -1, axis)
    p2, m2 = _shift(a, 2, axis), _shift(a, -2, axis)
    c = (plus - minus) / (2 * dx)
    fwd2 = (-3 * a + 4 * plus - p2) / (2 * dx)
    bwd2 = (3 * a - 4 * minus + m2) / (2 * dx)
    fwd = (plus - a) / dx
    bwd = (a - minus) / dx
    out = np.where(np.isfinite(bwd), bwd, np.nan)
    for cand in (fwd, bwd2, fwd2, c):
        out = np.where(np.isfinite(cand), cand, out)
    return out


def _d2(a, dx, axis):
    plus, minus = _shift(a, 1, axis), _shift(a, -1, axis)
    c = (plus - 2 * a + minus) / (dx * dx)
    # one-sided: the second difference of the nearest valid triple
    p2, m2 = _shift(a, 2, axis), _shift(a, -2, axis)
    fwd = (p2 - 2 * plus + a) / (dx * dx)
    bwd = (a - 2 * minus + m2) / (dx * dx)
    return np.where(np.isfinite(c), c, np.where(np.isfinite(fwd), fwd, bwd))


def slope_cos(zx, zy):
    """cos(theta) = 1 / sqrt(1 + |grad Z|^2) (-)."""
    return 1.0 / np.sqrt(1.0 + zx * zx + zy * zy)


# ------------------------------------------------------------------ reading
def open_raster(path, field: str):
    """Open the raster ``path`` (the case field ``field`` names it) with
    rasterio, or raise :class:`TerrainError` naming both: no such file, not a
    raster, or no georeferencing at all (no geotransform: a truncated or
    damaged GeoTIFF loses it, a plain image never had one). Reading its cells
    later may still fail for a truncated file: see :func:`read_failure`."""
    import warnings

    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioError

    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{path}: {field}: no such file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", NotGeoreferencedWarning)
            src = rasterio.open(path)
    except NotGeoreferencedWarning:
        raise TerrainError(f"{path}: {field}: the raster has no georeferencing (no geotransform): the file is "
                           "truncated or damaged, or it is not a GeoTIFF/ESRI grid of the terrain") from None
    except RasterioError as exc:
        raise TerrainError(f"{path}: {field}: not a raster rasterio can read ({exc})") from None
    try:  # the last row: a file cut short loses its last cells (and often its CRS)
        from rasterio.windows import Window

        src.read(1, window=Window(0, src.height - 1, src.width, 1))
    except RasterioError as exc:
        src.close()
        raise read_failure(path, field, exc) from None
    return src


def read_failure(path, field: str, exc: BaseException) -> TerrainError:
    """The error for cells of ``path`` that cannot be read (a truncated or damaged file)."""
    return TerrainError(f"{path}: {field}: cannot read its cells: the file is truncated or damaged ({exc})")


def load_dtm(path, window=None, crs=None) -> Terrain:
    """Read a DTM (any raster rasterio reads: GeoTIFF, ESRI ASCII grid, ...).

    ``window``: an optional rasterio Window to read only part of the raster.
    ``crs`` (case field ``bed.crs``, e.g. "EPSG:31287"): the CRS of a raster
    that has none of its own (an ``.asc`` without ``.prj``); an error if the
    raster has a CRS that differs from it. Raises :class:`TerrainError` for a
    missing file, no CRS at all, a CRS that is not projected in metres,
    non-square or rotated cells."""
    from rasterio.errors import RasterioError

    path = Path(path)
    src = open_raster(path, "bed.file")
    with src:
        what = "bed.file CRS" if src.crs is not None else "bed.crs"
        crs = _dtm_crs(path, src.crs, crs)
        if not crs.is_projected:
            raise TerrainError(f"{path}: {what} {crs.to_string()} is geographic (degrees); "
                               "a projected CRS in metres (e.g. UTM) is required")
        units = (crs.linear_units or "").lower()
        if units not in ("metre", "meter", "m"):
            raise TerrainError(f"{path}: {what} {crs.to_string()} has units '{crs.linear_units}'; "
                               "metres are required")
        t = src.transform
        if t.b != 0 or t.d != 0:
            raise TerrainError(f"{path}: bed.file is rotated (transform {tuple(t)[:6]}); north-up rasters only")
        if t.e >= 0:
            raise TerrainError(f"{path}: bed.file is not north-up (row spacing {t.e}); north-up rasters only")
        if not math.isclose(t.a, -t.e, rel_tol=1e-6):
            raise TerrainError(f"{path}: bed.file cells are {t.a} x {-t.e} m; square cells are required "
                               "(resample the raster, e.g. with gdalwarp -tr)")
        try:
            z = src.read(1, window=window, masked=True).astype(np.float64).filled(np.nan)
        except RasterioError as exc:
            raise read_failure(path, "bed.file", exc) from None
        inf = np.isinf(z)
        if inf.any():  # a damaged DTM, or infinity used for NODATA: name it, do not compute with it
            i, j = np.argwhere(inf)[0]
            raise TerrainError(f"{path}: bed.file: {int(inf.sum())} cells are infinite (the first at row {i}, "
                               f"column {j}); elevations must be finite or NODATA (set those cells to the "
                               "raster's NODATA value)")
        tw = src.window_transform(window) if window is not None else t
        wkt = crs.to_wkt()
    dx = float(tw.a)
    return Terrain(z=z, x0=tw.c + 0.5 * dx, y0=tw.f - 0.5 * dx, dx=dx, crs=wkt, source=str(path))


def _dtm_crs(path, own, given):
    """The DTM's CRS: the raster's own, or ``bed.crs`` when it has none (the
    two must agree when both are there)."""
    if given is None:
        if own is None:
            raise TerrainError(f"{path}: bed.file has no CRS (no .prj beside it?); set bed.crs to the CRS of "
                               "its coordinates (e.g. bed.crs: EPSG:31287), a projected CRS in metres")
        return own
    from rasterio.crs import CRS
    from rasterio.errors import CRSError

    from .io.inputs import crs_name, same_crs

    try:
        want = CRS.from_user_input(given)
    except CRSError:
        raise TerrainError(f"{path}: bed.crs {given!r} is not a CRS PROJ knows; give e.g. 'EPSG:31287'") from None
    if own is not None and not same_crs(own, want):
        raise TerrainError(f"{path}: bed.crs {given} ({crs_name(want)}) differs from the raster's own CRS "
                           f"{crs_name(own)}; drop bed.crs or make it the raster's")
    return want


def write_geotiff(path, terrain: Terrain, values: Optional[np.ndarray] = None, nodata: float = -9999.0) -> Path:
    """Write ``values`` (default: the elevations) on the terrain's grid as a
    float32 GeoTIFF with its transform and CRS; NaN becomes ``nodata``.
    Written to a temporary name and renamed, so a reader never sees half a file."""
    import rasterio

    path = Path(path)
    data = terrain.z if values is None else np.asarray(values, dtype=np.float64)
    out = np.where(np.isfinite(data), data, nodata).astype(np.float32)
    tmp = path.with_name(path.name + ".tmp")
    with rasterio.open(tmp, "w", driver="GTiff", height=out.shape[0], width=out.shape[1], count=1,
                       dtype="float32", crs=terrain.crs or None, transform=terrain.transform,
                       nodata=nodata, compress="deflate") as dst:
        dst.write(out, 1)
    tmp.replace(path)
    return path


# ------------------------------------------------------------------ generated terrain
LOCAL_CRS = "EPSG:32632"  # a projected CRS in metres for generated terrain (UTM 32N)


def generated(func: Callable[[np.ndarray, np.ndarray], np.ndarray], x_range, y_range, dx,
              crs: str = LOCAL_CRS) -> Terrain:
    """A terrain from Z = func(x, y) on cell centres covering the ranges (m)."""
    from rasterio.crs import CRS

    nx = int(round((x_range[1] - x_range[0]) / dx)) + 1
    ny = int(round((y_range[1] - y_range[0]) / dx)) + 1
    x = x_range[0] + dx * np.arange(nx)
    y = y_range[1] - dx * np.arange(ny)
    X, Y = np.meshgrid(x, y)
    return Terrain(z=func(X, Y), x0=float(x[0]), y0=float(y[0]), dx=float(dx), crs=CRS.from_string(crs).to_wkt(),
                   source="generated")


def inclined_plane(angle_deg: float, direction_deg: float = 0.0):
    """Z(x, y) of a plane falling at ``angle_deg`` towards ``direction_deg``
    (counter-clockwise from +x): Z = -tan(theta) (x cos a + y sin a)."""
    t = math.tan(math.radians(angle_deg))
    a = math.radians(direction_deg)
    return lambda X, Y: -t * (X * math.cos(a) + Y * math.sin(a))


# ------------------------------------------------------------------ windows of a large DTM
class TerrainWindow:
    """The part of a DTM held in memory, grown as the flow spreads.

    A raster of at most ``full_read_cells`` cells (or a generated terrain) is
    held whole. A larger one is read in a window: the bounding box of the
    initial mass plus ``margin`` (m) on each side; when the flow's bounding
    box comes within ``margin / 2`` of a side that is not the raster's own
    edge, that side moves out by ``margin`` (re-read and derivatives
    recomputed; a few reads per run). Cells of the window keep their indices
    in the full raster: window cell (i, j) is raster cell (row0 + i, col0 + j).
    The flow-scale bed (Terrain.bed_sigma) is built on the window with
    ``pad`` extra cells read on each side (where the raster has them: the
    Gaussian's reach, the spline's and the derivatives'), so it equals the
    full raster's everywhere the flow can be.
    """

    def __init__(self, path=None, terrain: Optional[Terrain] = None, margin: float = 100.0,
                 full_read_cells: int = 4_000_000, crs: Optional[str] = None, bed_sigma: float = 0.0):
        if (path is None) == (terrain is None):
            raise ValueError("TerrainWindow needs a path or a terrain")
        self.margin = float(margin)
        self.bed_sigma = float(bed_sigma)
        self.bed_crs = crs  # bed.crs: the CRS of a raster without one (load_dtm)
        self.path = None if path is None else Path(path)
        self.grows = 0
        if terrain is not None:
            self._whole(terrain)
            return
        import rasterio

        probe = load_dtm(self.path, window=_rio_window(0, 0, 1, 1), crs=crs)  # all the checks, one cell read
        with rasterio.open(self.path) as src:
            self.full_shape = (src.height, src.width)
        self.dx = probe.dx
        self._x_origin = probe.x0  # centre of raster column 0
        self._y_origin = probe.y0  # centre of raster row 0
        self.crs = probe.crs
        if self.full_shape[0] * self.full_shape[1] <= full_read_cells:
            self._whole(load_dtm(self.path, crs=crs))
        else:
            self.terrain = None
            self.row0 = self.col0 = 0

    def _whole(self, terrain: Terrain):
        if terrain.bed_sigma != self.bed_sigma:
            terrain.set_bed_scale(self.bed_sigma)
        self.terrain = terrain
        self.z_original = terrain.z.copy()
        self.full_shape = terrain.shape
        self.dx = terrain.dx
        self._x_origin, self._y_origin = terrain.x0, terrain.y0
        self.crs = terrain.crs
        self.row0 = self.col0 = 0
        self.windowed = False

    def set_bed_scale(self, sigma: float) -> None:
        """The flow-scale bed's Gaussian (m) for the window and every later read."""
        self.bed_sigma = float(sigma)
        if self.terrain is not None:
            self.terrain.set_bed_scale(sigma)

    @property
    def pad(self) -> int:
        """Cells read beyond the flow's reach: the derivatives' 2, the spline's 4 and the Gaussian's."""
        return 6 + int(math.ceil(GAUSS_TRUNCATE * self.bed_sigma / self.dx))

    @property
    def is_whole(self) -> bool:
        return self.terrain is not None and self.terrain.shape == self.full_shape

    def bounds(self) -> Tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the full raster's cell centres (m)."""
        ny, nx = self.full_shape
        return (self._x_origin, self._x_origin + (nx - 1) * self.dx,
                self._y_origin - (ny - 1) * self.dx, self._y_origin)

    def _cells(self, xmin, xmax, ymin, ymax):
        """Raster (row0, row1, col0, col1), end-exclusive, covering a box, clipped to the raster."""
        ny, nx = self.full_shape
        pad = self.pad
        c0 = max(0, int(math.floor((xmin - self._x_origin) / self.dx)) - pad)
        c1 = min(nx, int(math.ceil((xmax - self._x_origin) / self.dx)) + 1 + pad)
        r0 = max(0, int(math.floor((self._y_origin - ymax) / self.dx)) - pad)
        r1 = min(ny, int(math.ceil((self._y_origin - ymin) / self.dx)) + 1 + pad)
        return r0, max(r1, r0 + 1), c0, max(c1, c0 + 1)

    def open(self, xmin, xmax, ymin, ymax) -> None:
        """Read the window around a box (the initial mass) plus the margin."""
        if self.terrain is not None:
            return
        m = self.margin
        self._read(*self._cells(xmin - m, xmax + m, ymin - m, ymax + m))

    def _read(self, r0, r1, c0, c1):
        self.terrain = load_dtm(self.path, window=_rio_window(r0, c0, r1 - r0, c1 - c0), crs=self.bed_crs)
        self.terrain.set_bed_scale(self.bed_sigma)
        self.z_original = self.terrain.z.copy()
        self.row0, self.col0 = r0, c0
        self.windowed = True

    def ensure(self, xmin, xmax, ymin, ymax) -> Optional[Tuple[int, int]]:
        """Grow the window if the box (the flow's extent) comes within margin/2
        of a side that can move; returns (rows, cols) by which the old window's
        cell (0, 0) moved in the new one, or None if nothing changed."""
        if self.is_whole:
            return None
        t = self.terrain
        ny, nx = t.shape
        fy, fx = self.full_shape
        half, m = 0.5 * self.margin, self.margin
        wx0, wy1 = t.x0, t.y0
        wx1, wy0 = t.x0 + (nx - 1) * t.dx, t.y0 - (ny - 1) * t.dx
        r0, r1, c0, c1 = self.row0, self.row0 + ny, self.col0, self.col0 + nx
        grow = False
        if xmin < wx0 + half and c0 > 0:
            c0, grow = max(0, c0 - int(math.ceil(m / t.dx))), True
        if xmax > wx1 - half and c1 < fx:
            c1, grow = min(fx, c1 + int(math.ceil(m / t.dx))), True
        if ymax > wy1 - half and r0 > 0:
            r0, grow = max(0, r0 - int(math.ceil(m / t.dx))), True
        if ymin < wy0 + half and r1 < fy:
            r1, grow = min(fy, r1 + int(math.ceil(m / t.dx))), True
        if not grow:
            return None
        shift = (self.row0 - r0, self.col0 - c0)
        self._read(r0, r1, c0, c1)
        self.grows += 1
        return shift

    def sample(self, x, y) -> dict:
        return self.terrain.sample(x, y)

    def lower_bed(self, depth: np.ndarray) -> None:
        """Bed elevation = the DTM's minus ``depth`` (m, vertical; erosion),
        with the derivatives recomputed on the window."""
        t = self.terrain
        t.z = self.z_original - depth
        t.changed()


def _rio_window(row, col, nrows, ncols):
    from rasterio.windows import Window

    return Window(col, row, ncols, nrows)
