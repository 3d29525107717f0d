"""Lowering on a DTM bed: the terrain window, the initial mass seeded on it.

Positions are map coordinates in the DTM's CRS. Each region gives lattice
points of spacing dx (numerics.particle_spacing) where it has mass, and at
each point the vertical thickness H of each phase (the SPH summation height
on a DTM is volume per unit map area, numerics/surface.py): a bed-normal
height h (``thickness_measured: bed_normal``, the default) becomes
H = h / cos(theta) at the point.

* rectangle / polygon / disk regions: the region's numbers; polygons (alias
  geojson) regions: each feature's thickness attribute or the region's height
  (io/vectors.py), lattice points inside the polygons by shapely; the
  particle volumes V = c H dx^2 with the lattice calibration c of setup.py,
  so that the summed height is the intended one at t = 0;
* raster regions: the thickness of the raster cell under each lattice point;
  the volumes are then scaled so that each phase's total equals the raster's
  volume (sum over cells of H A_cell) exactly.

A release over NODATA or off the DTM is an error that says where.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import List, Optional, Tuple

import numpy as np

from .config import schema as S
from .config.bed import DtmBed
from .config.regions import Region
from .terrain import Terrain, TerrainError, TerrainWindow, open_raster


def open_terrain(bed: DtmBed, base_dir: Path) -> TerrainWindow:
    """The DTM of a case: a raster file (windowed if large) or a generated terrain."""
    if bed.file is not None:
        return TerrainWindow(path=_resolve(base_dir, bed.file), margin=bed.window_margin,
                             full_read_cells=bed.full_read_cells, crs=bed.crs)
    from . import terrain_library

    g = bed.generated
    try:
        built = terrain_library.build(g.name, g.cell_size, **g.parameters)
    except (TypeError, ValueError, KeyError) as exc:
        raise TerrainError(f"bed.generated: {exc}") from None
    t = built if isinstance(built, Terrain) else built.terrain
    return TerrainWindow(terrain=t, margin=bed.window_margin)


def bed_scale(bed: DtmBed, cell: float, support: float) -> float:
    """The standard deviation (m) of the Gaussian that makes the flow-scale
    bed (terrain.Terrain.bed_sigma): ``bed.smoothing`` as given, or for
    'auto' the particles' kernel support radius at release (``support``),
    at least two DTM cells (``cell``). A particle's forces come from its
    support; slope and curvature from features smaller than that are the
    DTM's cell noise, not the flow's bed."""
    if bed.smoothing != "auto":
        return float(bed.smoothing)
    return max(float(support), 2.0 * float(cell))


def _resolve(base_dir: Path, p: str) -> Path:
    q = Path(p).expanduser()
    return q if q.is_absolute() else (Path(base_dir) / q)


# ------------------------------------------------------------------ extents
def region_bbox(reg: Region, i: int, base_dir: Path) -> Tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of a region's mass (m), before any raster is read."""
    s = reg.region
    if s.shape == "rectangle":
        return s.x_min, s.x_max, s.y_min, s.y_max
    if s.shape == "polygon":
        v = np.asarray(s.vertices, dtype=float)
        return v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()
    if s.shape == "disk":
        return s.center[0] - s.radius, s.center[0] + s.radius, s.center[1] - s.radius, s.center[1] + s.radius
    if s.shape in ("polygons", "geojson"):
        import shapely

        from .io.vectors import read_polygons

        polys = read_polygons(_resolve(base_dir, s.file), f"initial[{i}].region", None, layer=s.layer,
                              thickness_attribute=s.thickness_attribute)
        x0, y0, x1, y1 = shapely.total_bounds([p.geometry for p in polys])
        return x0, x1, y0, y1
    boxes = []
    for name in ("thickness", "h_s", "h_w"):
        f = getattr(s, name)
        if f is None:
            continue
        path = _resolve(base_dir, f)
        with open_raster(path, f"initial[{i}].region.{name}") as src:
            b = src.bounds
        boxes.append((b.left, b.right, b.bottom, b.top))
    b = np.array(boxes)
    return b[:, 0].min(), b[:, 1].max(), b[:, 2].min(), b[:, 3].max()


# ------------------------------------------------------------------ seeding
def seed_dtm_region(reg: Region, i: int, window: TerrainWindow, dx: float, base_dir: Path,
                    warnings: List[str], given: Optional[list] = None):
    """Lattice points of one region on the DTM.

    Returns (pts (N x 2), area (N) m^2, H_s (N), H_w (N) vertical thicknesses
    in m, exact) where ``exact`` is (V_s, V_w) target volumes (m^3) for a
    raster region, the string "surface" for a region filled to a
    ``surface_elevation`` (whose summation heights the engine then matches to
    H exactly, engine.match_initial_heights), else None. A raster region
    appends its input thickness grids (solid, fluid; vertical, on the
    window's cells) to ``given``."""
    from .setup import seed_region

    t = window.terrain
    s = reg.region
    field = f"initial[{i}]"
    exact = None
    if s.shape in ("rectangle", "polygon", "disk"):
        pts, area, prof = seed_region(reg, dx)
        hs, hw = reg.phase_heights()
        H_s, H_w = hs * prof, hw * prof
        if reg.surface_elevation is not None:  # only where the bed lies below the surface
            z = t.sample(pts[:, 0], pts[:, 1])["z"]
            wet = ~(z >= reg.surface_elevation)
            pts, area, H_s, H_w = pts[wet], area[wet], H_s[wet], H_w[wet]
    elif s.shape in ("polygons", "geojson"):
        pts, area, H_s, H_w = _seed_polygons(reg, i, t, dx, base_dir, warnings)
    else:
        pts, area, H_s, H_w, exact, grids = _seed_raster(reg, i, window, dx, base_dir, warnings)
        if given is not None:
            given.append(grids)
    samp = t.sample(pts[:, 0], pts[:, 1])
    bad = ~samp["inside"] & ((H_s > 0) | (H_w > 0))
    if bad.any():
        j = int(np.nonzero(bad)[0][0])
        over = np.array([_nearest_is_nodata(t, p) for p in pts[bad]])
        if not _in_bounds(window, pts[j]):
            where = "off the DTM (outside its cell centres)"
        elif over.all():
            where = "over NODATA cells of the DTM"
        elif not over.any():
            where = ("within half a cell of NODATA cells of the DTM (the bed's slope there needs the four "
                     "surrounding cells)")
        else:
            where = "over or within half a cell of NODATA cells of the DTM"
        if bad.all():
            raise TerrainError(f"{field}: the whole release lies {where} (first point x = {pts[j, 0]:.2f}, "
                               f"y = {pts[j, 1]:.2f}); DTM {window.path or 'generated'} covers x "
                               f"{window.bounds()[0]:.1f}..{window.bounds()[1]:.1f}, y "
                               f"{window.bounds()[2]:.1f}..{window.bounds()[3]:.1f}")
        raise TerrainError(f"{field}: {int(bad.sum())} of {len(pts)} release points lie {where}, the first at "
                           f"x = {pts[j, 0]:.2f}, y = {pts[j, 1]:.2f}; the release must lie on valid cells of the "
                           f"DTM {window.path or '(generated)'}")
    if reg.surface_elevation is not None:  # a lake: vertical thickness up to the surface
        H = np.maximum(0.0, reg.surface_elevation - np.nan_to_num(samp["z"], nan=np.inf))
        n = reg.porosity
        return pts, area, (1.0 - n) * H, n * H, "surface"
    if reg.thickness_measured == "bed_normal" and s.shape != "raster":
        cos = 1.0 / np.sqrt(1.0 + samp["zx"] ** 2 + samp["zy"] ** 2)
        H_s, H_w = H_s / cos, H_w / cos
    return pts, area, H_s, H_w, exact


def _seed_polygons(reg: Region, i: int, t: Terrain, dx: float, base_dir: Path, warnings):
    """Lattice points inside the polygons of a vector file (io/vectors.py), each
    with its feature's thickness h (the later feature where they overlap),
    split into the phases by the region's porosity or h_s : h_w."""
    import shapely

    from .io.vectors import inside, read_polygons, thicknesses

    s = reg.region
    field = f"initial[{i}].region"
    path = _resolve(base_dir, s.file)
    polys = read_polygons(path, field, t, layer=s.layer, thickness_attribute=s.thickness_attribute,
                          warnings=warnings)
    hs, hw = reg.phase_heights()
    const = None if reg.thickness_from_attribute() else hs + hw
    th = thicknesses(polys, const, path, f"{field}.thickness_attribute")
    attr = [p.name for p in polys if p.thickness is not None]
    if const is not None and attr:  # the attribute wins (documented); say so, as the case also gives a height
        warnings.append(f"{path}: {field}: {len(attr)} of {len(polys)} feature(s) take their thickness attribute, "
                        f"not the region's height {const:g} m (which applies where the attribute is null); give "
                        "'porosity' alone to take every thickness from the file")
    x0, y0, x1, y1 = shapely.total_bounds([p.geometry for p in polys])
    pts, area = _lattice_box(x0, x1, y0, y1, dx, _corner(t))
    h = np.zeros(len(pts))
    for p, hk in zip(polys, th):
        h[inside(p.geometry, pts[:, 0], pts[:, 1])] = hk
    keep = h > 0
    if not keep.any():
        total = float(sum(p.geometry.area for p in polys))
        raise TerrainError(f"{path}: {field}.file: no point of the particle lattice (spacing {dx:g} m) lies inside "
                           f"a polygon of positive thickness (polygon area {total:.6g} m2, thickness max "
                           f"{th.max():g} m); use a smaller numerics.particle_spacing or a thickness > 0")
    if const is None or const == 0.0:  # split by porosity (or nothing to split)
        f_s = 1.0 - reg.porosity if reg.porosity is not None else 0.0
        f_w = reg.porosity if reg.porosity is not None else 0.0
    else:
        f_s, f_w = hs / const, hw / const
    h = h[keep]
    return pts[keep], area[keep], f_s * h, f_w * h


def _nearest_is_nodata(t: Terrain, p) -> bool:
    """The cell under point p is NODATA or off the window."""
    j = int(round((p[0] - t.x0) / t.dx))
    i = int(round((t.y0 - p[1]) / t.dx))
    return not (0 <= i < t.shape[0] and 0 <= j < t.shape[1]) or not np.isfinite(t.z[i, j])


def _in_bounds(window: TerrainWindow, p) -> bool:
    b = window.bounds()
    return b[0] <= p[0] <= b[1] and b[2] <= p[1] <= b[3]


def _lattice_box(x0, x1, y0, y1, dx, origin=(0.0, 0.0)):
    """Lattice of spacing dx covering the box, its cells' edges at ``origin`` +
    multiples of dx. With the DTM's cell corner as the origin, a case moved
    with its rasters to other map coordinates (a local grid, UTM) gets the same
    particles relative to its cells: the seeding does not depend on where the
    coordinates' zero is."""
    from .setup import _lattice_2d

    ox, oy = origin
    a, b = ox + math.floor((x0 - ox) / dx) * dx, ox + math.ceil((x1 - ox) / dx) * dx
    c, d = oy + math.floor((y0 - oy) / dx) * dx, oy + math.ceil((y1 - oy) / dx) * dx
    return _lattice_2d(a, max(b, a + dx), c, max(d, c + dx), dx)


def _corner(t: Terrain):
    """The north-west corner of the DTM window's cell (0, 0) (m): the seeding lattice's origin."""
    return t.x0 - 0.5 * t.dx, t.y0 + 0.5 * t.dx


def _seed_raster(reg: Region, i: int, window: TerrainWindow, dx: float, base_dir: Path, warnings):
    from .io.inputs import check_release, read_on_grid

    t = window.terrain
    s = reg.region
    field = f"initial[{i}].region"

    def read(name, kind):
        arr, warn = read_on_grid(_resolve(base_dir, getattr(s, name)), t, f"{field}.{name}",
                                 reproject=s.reproject, kind=kind)
        warnings.extend(warn)
        return np.nan_to_num(np.asarray(arr, dtype=float))

    if s.thickness is not None:
        h = read("thickness", "thickness")
        n = read("porosity_file", "porosity") if s.porosity_file is not None else np.full(h.shape, reg.porosity)
        grids = ((1.0 - n) * h, n * h)
        total = h
    else:
        zero = np.zeros(t.shape)
        grids = (read("h_s", "thickness") if s.h_s is not None else zero,
                 read("h_w", "thickness") if s.h_w is not None else zero)
        total = grids[0] + grids[1]
    src = _resolve(base_dir, s.thickness or s.h_s or s.h_w)  # relative to the case file, as read above
    check_release(total, t, f"{field}.{'thickness' if s.thickness else 'h_s/h_w'}", src)
    if reg.thickness_measured == "bed_normal":
        cos = 1.0 / np.sqrt(1.0 + np.nan_to_num(t.zx) ** 2 + np.nan_to_num(t.zy) ** 2)
        grids = tuple(g / cos for g in grids)
        total = grids[0] + grids[1]
    rows, cols = np.nonzero(total > 0)
    xc, yc = t.cell_centres()
    half = 0.5 * t.dx
    pts, area = _lattice_box(xc[cols].min() - half, xc[cols].max() + half,
                             yc[rows].min() - half, yc[rows].max() + half, dx, _corner(t))
    # each particle takes the mean thickness over its own cell (dx x dx), however the raster's cells fall
    # on it; a particle whose cell is less than half covered by the release is left out (its mass goes to
    # the others through the volume scaling below), so no particle gets a sliver's volume
    (H_s, H_w, covered) = _cell_means([grids[0], grids[1], (total > 0).astype(float)], t, pts, dx)
    keep = ((H_s + H_w) > 0) & (covered >= 0.5)
    if not keep.any():
        raise TerrainError(f"{field}: the release ({src}) is thinner than one particle spacing "
                           f"({dx:g} m) everywhere; use a smaller numerics.particle_spacing")
    pts, area, H_s, H_w = pts[keep], area[keep], H_s[keep], H_w[keep]
    cell = t.dx * t.dx
    exact = (float(grids[0].sum() * cell), float(grids[1].sum() * cell))
    # the volumes are scaled to the raster's (setup.lower): move the particles so that their centre of
    # mass is the raster's too (a shift of a fraction of a spacing: the lattice samples the cells unevenly)
    mass = H_s * area + H_w * area
    w = total.ravel()
    xg, yg = np.meshgrid(xc, yc)
    want = np.array([w @ xg.ravel(), w @ yg.ravel()]) / w.sum()
    have = mass @ pts / mass.sum()
    shift = want - have
    if np.all(np.abs(shift) < 0.5 * dx):
        pts = pts + shift
    return pts, area, H_s, H_w, exact, np.stack(grids)


def _cell_means(grids, t: Terrain, pts: np.ndarray, dx: float):
    """The mean of each grid (on the DTM window's cells) over each point's
    square cell of side ``dx``: exact for cell-wise constant values, from a
    summed-area table (bilinear in it: the integral up to a point inside a
    cell is linear in each coordinate). Parts outside the window count as 0."""
    ny, nx = t.shape
    c = t.dx
    left, top = t.x0 - 0.5 * c, t.y0 + 0.5 * c
    d = 0.5 * dx
    u = np.clip(np.stack([pts[:, 0] - d - left, pts[:, 0] + d - left]) / c, 0.0, nx)
    v = np.clip(np.stack([top - (pts[:, 1] + d), top - (pts[:, 1] - d)]) / c, 0.0, ny)
    out = []
    for g in grids:
        sat = np.zeros((ny + 1, nx + 1))
        sat[1:, 1:] = np.cumsum(np.cumsum(np.nan_to_num(g) * (c * c), axis=0), axis=1)

        def at(vv, uu):
            i0 = np.minimum(np.floor(vv).astype(int), ny - 1)
            j0 = np.minimum(np.floor(uu).astype(int), nx - 1)
            fv, fu = vv - i0, uu - j0
            return ((1 - fv) * (1 - fu) * sat[i0, j0] + (1 - fv) * fu * sat[i0, j0 + 1]
                    + fv * (1 - fu) * sat[i0 + 1, j0] + fv * fu * sat[i0 + 1, j0 + 1])

        integral = at(v[1], u[1]) - at(v[0], u[1]) - at(v[1], u[0]) + at(v[0], u[0])
        out.append(integral / (dx * dx))
    return out


def release_top(phases, given: Optional[np.ndarray] = None, t: Optional[Terrain] = None) -> np.ndarray:
    """(x, y, z) of the highest release point R (m): the origin of the travel
    distances and of the travel angle. From the input (``given``: the release
    thickness grids on the cells of ``t``) the centre and elevation of the
    highest cell holding mass; else the highest initial particle."""
    if given is not None and t is not None:
        z = np.where(given.sum(axis=0) > 0.0, t.z, -np.inf)
        if np.isfinite(z.max()):
            i, j = np.unravel_index(int(np.argmax(z)), z.shape)
            xc, yc = t.cell_centres()
            return np.array((xc[j], yc[i], z[i, j]))
    best = None
    for p in phases.values():
        if p.z0 is None or p.z0.size == 0:
            continue
        j = int(np.argmax(p.z0))
        if best is None or p.z0[j] > best[2]:
            best = (p.pos[j, 0], p.pos[j, 1], p.z0[j])
    return np.array(best if best is not None else (0.0, 0.0, 0.0))


def make_erosion(er: S.GrowthRateErosion, window: TerrainWindow, base_dir: Path, densities: dict,
                 warnings: List[str]):
    """The erosion state on the DTM window (numerics/erosion_step.py), or None when off."""
    if er.law == "none":
        return None
    from .numerics.erosion_step import ErosionGrid
    from .physics.erosion import EROSION_HUNGR

    t = window.terrain
    if er.erodible_depth_file is not None:
        from .io.inputs import read_on_grid

        depth, warn = read_on_grid(_resolve(base_dir, er.erodible_depth_file), t, "erosion.erodible_depth_file",
                                   reproject=er.reproject, kind="depth")
        warnings.extend(warn)
        depth = np.nan_to_num(np.asarray(depth, dtype=float))
    else:
        depth = float(er.erodible_depth)
    depth = np.where(np.isfinite(t.z), depth, 0.0)  # no bed to erode on NODATA cells
    return ErosionGrid(t, depth, float(er.growth_rate), float(er.bed_porosity), densities, law=EROSION_HUNGR)
