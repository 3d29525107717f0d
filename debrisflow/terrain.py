"""Digital terrain models: reading, checking, and the surface geometry the
flow needs, computed once before the run (MODEL.md section 3).

A :class:`Terrain` holds the elevations Z (m) of a north-up raster on its cell
centres, NaN outside the domain (NODATA), and, derived once, the gradient
(Z_x, Z_y) and the second derivatives (Z_xx, Z_xy, Z_yy) by central
differences on the grid (the nodal recovery of the paper's section 3.4 on a
regular grid: exact for quadratic surfaces), one-sided next to NODATA and at
the edges. ``sample`` interpolates them bilinearly at particle positions.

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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Tuple

import numpy as np
from numba import njit, prange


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
    zx: np.ndarray = field(default=None, repr=False)
    zy: np.ndarray = field(default=None, repr=False)
    zxx: np.ndarray = field(default=None, repr=False)
    zxy: np.ndarray = field(default=None, repr=False)
    zyy: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        self.z = np.ascontiguousarray(self.z, dtype=np.float64)
        if self.zx is None:
            self.zx, self.zy, self.zxx, self.zxy, self.zyy = derivatives(self.z, self.dx)

    def fields(self) -> np.ndarray:
        """Z and its derivatives stacked (6, ny, nx), built once and kept
        (sampling runs several times a step; call :meth:`changed` after
        editing z or the derivatives)."""
        if getattr(self, "_stack", None) is None:
            self._stack = np.stack([self.z, self.zx, self.zy, self.zxx, self.zxy, self.zyy])
        return self._stack

    def changed(self) -> None:
        """Forget the stacked fields (z or its derivatives were replaced)."""
        self._stack = None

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
        """Bilinear Z, Z_x, Z_y, Z_xx, Z_xy, Z_yy at the points, and ``inside``
        (False outside the raster or where any of the four cells is NODATA)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        out = np.empty((6, x.size))
        inside = np.empty(x.size, dtype=np.bool_)
        _bilinear(self.fields(), self.x0, self.y0, self.dx, x.ravel(), y.ravel(), out, inside)
        keys = ("z", "zx", "zy", "zxx", "zxy", "zyy")
        res = {k: out[i].reshape(x.shape) for i, k in enumerate(keys)}
        res["inside"] = inside.reshape(x.shape)
        return res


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


@njit(cache=True, parallel=True)
def _bilinear(stack, x0, y0, dx, x, y, out, inside):
    nf, ny, nx = stack.shape
    for p in prange(x.size):
        fx = (x[p] - x0) / dx
        fy = (y0 - y[p]) / dx
        j = int(math.floor(fx))
        i = int(math.floor(fy))
        ok = 0 <= j < nx - 1 and 0 <= i < ny - 1
        if ok:
            tx = fx - j
            ty = fy - i
            for f in range(nf):
                v = ((1 - tx) * (1 - ty) * stack[f, i, j] + tx * (1 - ty) * stack[f, i, j + 1]
                     + (1 - tx) * ty * stack[f, i + 1, j] + tx * ty * stack[f, i + 1, j + 1])
                out[f, p] = v
                if f == 0 and not math.isfinite(v):
                    ok = False
        if not ok:
            for f in range(nf):
                out[f, p] = math.nan
        inside[p] = ok


# ------------------------------------------------------------------ reading
def load_dtm(path, window=None) -> Terrain:
    """Read a DTM (any raster rasterio reads: GeoTIFF, ESRI ASCII grid, ...).

    ``window``: an optional rasterio Window to read only part of the raster.
    Raises :class:`TerrainError` for a missing file, a CRS that is not
    projected in metres, non-square or rotated cells."""
    import rasterio
    from rasterio.errors import RasterioIOError

    path = Path(path)
    if not path.is_file():
        raise TerrainError(f"{path}: bed.file: no such file")
    try:
        src = rasterio.open(path)
    except RasterioIOError as exc:
        raise TerrainError(f"{path}: bed.file: not a raster rasterio can read ({exc})") from None
    with src:
        crs = src.crs
        if crs is None:
            raise TerrainError(f"{path}: bed.file has no CRS; a projected CRS in metres is required")
        if not crs.is_projected:
            raise TerrainError(f"{path}: bed.file CRS {crs.to_string()} is geographic (degrees); "
                               "a projected CRS in metres (e.g. UTM) is required")
        units = (crs.linear_units or "").lower()
        if units not in ("metre", "meter", "m"):
            raise TerrainError(f"{path}: bed.file CRS {crs.to_string()} has units '{crs.linear_units}'; "
                               "metres are required")
        t = src.transform
        if t.b != 0 or t.d != 0:
            raise TerrainError(f"{path}: bed.file is rotated (transform {tuple(t)[:6]}); north-up rasters only")
        if t.e >= 0:
            raise TerrainError(f"{path}: bed.file is not north-up (row spacing {t.e}); north-up rasters only")
        if not math.isclose(t.a, -t.e, rel_tol=1e-6):
            raise TerrainError(f"{path}: bed.file cells are {t.a} x {-t.e} m; square cells are required "
                               "(resample the raster, e.g. with gdalwarp -tr)")
        z = src.read(1, window=window, masked=True).astype(np.float64).filled(np.nan)
        tw = src.window_transform(window) if window is not None else t
        wkt = crs.to_wkt()
    dx = float(tw.a)
    return Terrain(z=z, x0=tw.c + 0.5 * dx, y0=tw.f - 0.5 * dx, dx=dx, crs=wkt, source=str(path))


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
    Derivatives are computed on the window with ``PAD`` extra cells read on
    each side (where the raster has them), so they equal the full-raster ones
    everywhere the flow can be.
    """

    PAD = 2

    def __init__(self, path=None, terrain: Optional[Terrain] = None, margin: float = 100.0,
                 full_read_cells: int = 4_000_000):
        if (path is None) == (terrain is None):
            raise ValueError("TerrainWindow needs a path or a terrain")
        self.margin = float(margin)
        self.path = None if path is None else Path(path)
        self.grows = 0
        if terrain is not None:
            self._whole(terrain)
            return
        import rasterio

        probe = load_dtm(self.path, window=_rio_window(0, 0, 1, 1))  # all the checks, one cell read
        with rasterio.open(self.path) as src:
            self.full_shape = (src.height, src.width)
        self.dx = probe.dx
        self._x_origin = probe.x0  # centre of raster column 0
        self._y_origin = probe.y0  # centre of raster row 0
        self.crs = probe.crs
        if self.full_shape[0] * self.full_shape[1] <= full_read_cells:
            self._whole(load_dtm(self.path))
        else:
            self.terrain = None
            self.row0 = self.col0 = 0

    def _whole(self, terrain: Terrain):
        self.terrain = terrain
        self.z_original = terrain.z.copy()
        self.full_shape = terrain.shape
        self.dx = terrain.dx
        self._x_origin, self._y_origin = terrain.x0, terrain.y0
        self.crs = terrain.crs
        self.row0 = self.col0 = 0
        self.windowed = False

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
        c0 = max(0, int(math.floor((xmin - self._x_origin) / self.dx)) - self.PAD)
        c1 = min(nx, int(math.ceil((xmax - self._x_origin) / self.dx)) + 1 + self.PAD)
        r0 = max(0, int(math.floor((self._y_origin - ymax) / self.dx)) - self.PAD)
        r1 = min(ny, int(math.ceil((self._y_origin - ymin) / self.dx)) + 1 + self.PAD)
        return r0, max(r1, r0 + 1), c0, max(c1, c0 + 1)

    def open(self, xmin, xmax, ymin, ymax) -> None:
        """Read the window around a box (the initial mass) plus the margin."""
        if self.terrain is not None:
            return
        m = self.margin
        self._read(*self._cells(xmin - m, xmax + m, ymin - m, ymax + m))

    def _read(self, r0, r1, c0, c1):
        self.terrain = load_dtm(self.path, window=_rio_window(r0, c0, r1 - r0, c1 - c0))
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
        t.zx, t.zy, t.zxx, t.zxy, t.zyy = derivatives(t.z, t.dx)
        t.changed()


def _rio_window(row, col, nrows, ncols):
    from rasterio.windows import Window

    return Window(col, row, ncols, nrows)
