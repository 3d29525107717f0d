"""Lowering: a validated :class:`~debrisflow.config.schema.Case` becomes plain
arrays and floats (:class:`Setup`) for the engine. Nothing after this sees a
pydantic object or a string-valued law.

Particles are seeded on a regular lattice of spacing dx inside each region
(rings for a disk), one particle per lattice site and phase where that phase's
height is positive, with volume ``V = c h dx^d`` where ``c`` calibrates the
kernel's lattice sum (``kernels.lattice_volume_factor``) so that the summed
height equals the intended one in the bulk at t = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from .config import schema as S
from .config.bed import DtmBed, InclinedPlaneBed
from .config.regions import PointWall, PolylineWall, Region
from .numerics.kernels import KERNEL_IDS, SUPPORT, lattice_volume_factor
from .physics import drag as D
from .physics import friction as Fr


@dataclass
class PhaseSetup:
    name: str
    density: float
    pos: np.ndarray  # N x 2 (case / slope coordinates; y = 0 in 1D)
    vel: np.ndarray  # N x 2
    V: np.ndarray  # N, constant volume (m^3 in 2D, m^2 in 1D)
    h0: np.ndarray  # N, intended initial height (m; on a DTM the vertical thickness)
    z0: Optional[np.ndarray] = None  # N, bed elevation under each particle at t = 0 (DTM beds)
    h_target: Optional[np.ndarray] = None  # N, summation height to match exactly at t = 0 (NaN: none)

    @property
    def n(self) -> int:
        return self.V.shape[0]


@dataclass
class Setup:
    dim: int
    g: float
    # numerics
    kernel: int
    eta: float
    growth: float
    grad_h: bool
    integrator: str
    cfl: float
    dt_max: float
    dt_min: float
    alpha: float
    beta: float
    min_solid_fraction: float
    consistent_cross: bool
    dx: float
    # bed: normal and tangential gravity (uniform for flat beds and planes)
    g_n: float
    g_t: np.ndarray  # (2,)
    slope_angle: float  # rad, 0 on a flat bed
    slope_dir: np.ndarray  # (2,) unit downslope direction in the case frame
    # laws
    drag_law: int
    drag_p: tuple
    solid_law: int
    tan_phi: float
    xi: float
    stress_mode: int
    fluid_law: int
    n_manning: float
    # geometry
    walls_1d: np.ndarray  # (K,) x positions
    walls_2d: np.ndarray  # (K, 4) segments x0 y0 x1 y1
    wall_corners: np.ndarray  # (C, 2) indices of consecutive segments of a polyline
    # time
    t_end: float
    snapshot_times: np.ndarray
    monitor_interval: float
    stop_ke_fraction: float
    stop_min_time: float
    stop_max_speed: float
    stop_min_height: float
    max_steps: int
    # output
    front_threshold: float
    deposit_speed: float
    runout_direction: np.ndarray  # (2,), map frame
    threads: int
    split_enabled: bool
    split_area: float  # m^2 in 2D, m in 1D: split leading particles with V/h above this
    split_min_h: float
    split_max_factor: float
    sleep_after: int  # steps at rest before a particle may sleep; 0: never (numerics.sleeping)
    phases: Dict[str, PhaseSetup] = field(default_factory=dict)
    # DTM bed (terrain_setup.py): the window of the DTM in memory, else None
    terrain: Optional[object] = None
    curvature: bool = True
    vertical: bool = False  # DTM with bed.pressure: vertical (Saint-Venant, well balanced)
    explicit_sources: bool = False  # numerics.source_terms: explicit (the paper's scheme, a baseline)
    release_top: Optional[np.ndarray] = None  # (x, y, z) of the highest release point R (m)
    release_input: Optional[np.ndarray] = None  # (2, ny, nx): solid, fluid input thickness (m) on the window
    erosion: Optional[object] = None  # erosion state on the DTM grid, None when off
    rasters: bool = False
    intensity: Optional[object] = None  # the IntensityScheme of rasters/intensity_class.tif (None: none)
    warnings: List[str] = field(default_factory=list)

    def to_map(self, pos: np.ndarray) -> np.ndarray:
        """Case (slope-aligned) coordinates -> map (horizontal) coordinates, N x 2.

        On an inclined plane the along-slope coordinate s = x . d shortens to
        s cos(theta) on the map; the cross-slope one is unchanged."""
        if self.slope_angle == 0.0:
            return pos
        d = self.slope_dir
        s = pos @ d
        return pos - np.outer(s * (1.0 - math.cos(self.slope_angle)), d)


# ------------------------------------------------------------------ seeding
def _lattice_1d(a: float, b: float, dx: float):
    n = max(1, int(round((b - a) / dx)))
    step = (b - a) / n
    x = a + (np.arange(n) + 0.5) * step
    return np.column_stack([x, np.zeros(n)]), np.full(n, step)


def _lattice_2d(x0, x1, y0, y1, dx):
    nx = max(1, int(round((x1 - x0) / dx)))
    ny = max(1, int(round((y1 - y0) / dx)))
    sx, sy = (x1 - x0) / nx, (y1 - y0) / ny
    gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * sx, y0 + (np.arange(ny) + 0.5) * sy)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    return pts, np.full(pts.shape[0], sx * sy)


def _inside_polygon(pts: np.ndarray, verts: np.ndarray) -> np.ndarray:
    """Even-odd rule, vectorised over points."""
    x, y = pts[:, 0], pts[:, 1]
    inside = np.zeros(len(pts), dtype=bool)
    n = len(verts)
    for i in range(n):
        x1, y1 = verts[i]
        x2, y2 = verts[(i + 1) % n]
        cond = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cond & (x < xc)
    return inside


def _rings(center, radius, dx):
    """A centre particle and concentric rings at r_k = k dr (Rodriguez-Paz &
    Bonet's cylindrical dam break): N rings with dr = R / (N + 1/2), so that
    the centre covers r < dr/2 and ring k the annulus of width dr around r_k;
    about 2 pi k particles on ring k, alternately staggered."""
    nr = max(0, int(round(radius / dx - 0.5)))
    dr = radius / (nr + 0.5)
    pts = [np.array([[center[0], center[1]]])]
    areas = [np.array([math.pi * 0.25 * dr * dr])]
    for k in range(1, nr + 1):
        r = k * dr
        m = max(1, int(round(2.0 * math.pi * k)))
        th = (np.arange(m) + 0.5 * (k % 2)) * 2.0 * math.pi / m
        pts.append(np.column_stack([center[0] + r * np.cos(th), center[1] + r * np.sin(th)]))
        areas.append(np.full(m, 2.0 * math.pi * r * dr / m))
    return np.vstack(pts), np.concatenate(areas)


def seed_region(reg: Region, dx: float):
    """Lattice points (N x 2), their plan areas (N), and the height profile factor (N)."""
    s = reg.region
    if s.shape == "interval":
        pts, area = _lattice_1d(s.x_min, s.x_max, dx)
    elif s.shape == "rectangle":
        pts, area = _lattice_2d(s.x_min, s.x_max, s.y_min, s.y_max, dx)
    elif s.shape == "polygon":
        v = np.asarray(s.vertices, dtype=float)
        x0, y0 = v.min(axis=0)
        x1, y1 = v.max(axis=0)
        x0, y0 = math.floor(x0 / dx) * dx, math.floor(y0 / dx) * dx
        pts, area = _lattice_2d(x0, x0 + math.ceil((x1 - x0) / dx) * dx, y0, y0 + math.ceil((y1 - y0) / dx) * dx, dx)
        keep = _inside_polygon(pts, v)
        pts, area = pts[keep], area[keep]
    else:  # disk
        pts, area = _rings(s.center, s.radius, dx)
    prof = np.ones(len(pts))
    if reg.profile == "paraboloid":
        if s.shape == "interval":
            c, R = np.array([0.5 * (s.x_min + s.x_max), 0.0]), 0.5 * (s.x_max - s.x_min)
        else:
            c, R = np.asarray(s.center), s.radius
        r2 = ((pts - c) ** 2).sum(axis=1)
        prof = np.clip(1.0 - r2 / R**2, 0.0, None)
    return pts, area, prof


# ------------------------------------------------------------------ lowering
def _corners(segs: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """Pairs of wall segments that share an end point, whichever polylines they
    belong to (walls.py makes the double-mirror ghosts of a corner)."""
    ends = [(segs[i, :2], segs[i, 2:]) for i in range(len(segs))]
    pairs = []
    for i in range(len(segs)):
        for j in range(i + 1, len(segs)):
            if any(np.allclose(a, b, atol=tol) for a in ends[i] for b in ends[j]):
                pairs.append([i, j])
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def _snapshot_times(t: S.Time) -> np.ndarray:
    if t.snapshot_times is not None:
        ts = sorted(set([0.0] + [float(x) for x in t.snapshot_times if x <= t.end] + [t.end]))
    else:
        dt = t.snapshot_interval or t.end / 10.0
        n = int(math.floor(t.end / dt + 1e-9))
        ts = sorted(set([i * dt for i in range(n + 1)] + [t.end]))
    return np.asarray(ts)


def lower(case: S.Case, base_dir=".") -> Setup:
    """Validated case -> :class:`Setup` (arrays and floats). ``base_dir``: the
    case file's folder, against which the files a DTM case names are resolved."""
    from pathlib import Path

    d = case.dimension
    num = case.numerics
    g = case.gravity
    dx = num.particle_spacing
    if isinstance(case.bed, InclinedPlaneBed):
        th = math.radians(case.bed.angle_deg)
        a = math.radians(case.bed.direction_deg)
        sdir = np.array([math.cos(a), math.sin(a)]) if d == 2 else np.array([math.copysign(1.0, math.cos(a)), 0.0])
    else:
        th, sdir = 0.0, np.array([1.0, 0.0])
    g_n = g * math.cos(th)
    g_t = g * math.sin(th) * sdir
    window, warnings = None, []
    if isinstance(case.bed, DtmBed):  # per-particle geometry in the engine (numerics/surface.py)
        from . import terrain_setup as TS

        window = TS.open_terrain(case.bed, Path(base_dir))
        window.set_bed_scale(TS.bed_scale(case.bed, window.dx, SUPPORT * num.eta(d) * dx))
        if window.terrain is None:  # a large raster: read the window around the mass
            boxes = np.array([TS.region_bbox(r, i, Path(base_dir)) for i, r in enumerate(case.initial)])
            window.open(boxes[:, 0].min(), boxes[:, 1].max(), boxes[:, 2].min(), boxes[:, 3].max())
        g_t = np.zeros(2)

    solid, fluid = case.phases.solid, case.phases.fluid
    # drag
    if isinstance(case.drag, S.DarcyDrag):
        drag_law, drag_p = D.DRAG_DARCY, (case.drag.viscosity / case.drag.permeability, 0.0)
    elif isinstance(case.drag, S.AndersonDrag):
        drag_law, drag_p = D.DRAG_ANDERSON, (case.drag.terminal_velocity, case.drag.exponent)
    else:
        drag_law, drag_p = D.DRAG_NONE, (0.0, 0.0)
    # basal laws
    s_law, tan_phi, xi, stress = Fr.BASAL_NONE, 0.0, 1.0, Fr.STRESS_TOTAL
    if solid is not None:
        b = solid.basal
        if isinstance(b, S.CoulombFriction):
            s_law, tan_phi = Fr.BASAL_COULOMB, math.tan(math.radians(b.friction_angle_deg))
        elif isinstance(b, S.VoellmyFriction):
            s_law, tan_phi, xi = Fr.BASAL_VOELLMY, math.tan(math.radians(b.friction_angle_deg)), b.turbulence
        stress = Fr.STRESS_EFFECTIVE if (solid.basal_normal_stress == "effective" and fluid is not None) else Fr.STRESS_TOTAL
    w_law, n_man = Fr.BASAL_NONE, 0.0
    if fluid is not None and isinstance(fluid.basal, S.ManningFriction):
        w_law, n_man = Fr.BASAL_MANNING, fluid.basal.coefficient

    # particles
    eta = num.eta(d)
    c = lattice_volume_factor(num.kernel, d, eta) if num.calibrate_volumes else 1.0
    acc = {"solid": [], "fluid": []}
    given: list = []  # the input thickness grids of raster regions (the release as given)
    for i, reg in enumerate(case.initial):
        if window is not None:
            pts, area, H_s, H_w, exact = TS.seed_dtm_region(reg, i, window, dx, Path(base_dir), warnings, given)
            per_phase = {"solid": H_s, "fluid": H_w}
        else:
            pts, area, prof = seed_region(reg, dx)
            hs, hw = reg.phase_heights()
            per_phase, exact = {"solid": hs * prof, "fluid": hw * prof}, None
        f = reg.thickness_factor
        if f != 1.0:  # the whole region scaled: its heights, its raster's volumes, its input grids
            per_phase = {k: f * v for k, v in per_phase.items()}
            if isinstance(exact, tuple):
                exact = (f * exact[0], f * exact[1])
                if reg.region.shape == "raster":
                    given[-1] = f * given[-1]
        for ip, name in enumerate(("solid", "fluid")):
            h = per_phase[name]
            keep = h > 0.0
            if not keep.any():
                continue
            vel = np.zeros((int(keep.sum()), 2))
            v0 = getattr(reg, f"{name}_velocity") or reg.velocity
            if v0 is not None:
                vel[:, :d] = v0
            target = np.full(int(keep.sum()), np.nan)
            if isinstance(exact, tuple):  # a raster: the volumes add up to the raster's
                V = h[keep] * area[keep]
                V *= exact[ip] / V.sum()
            else:
                V = c * h[keep] * area[keep]
                if exact == "surface":  # a lake: its heights are matched exactly by the engine
                    target = h[keep].copy()
            acc[name].append((pts[keep], vel, V, h[keep], target))
    phases = {}
    for name, spec in (("solid", solid), ("fluid", fluid)):
        if spec is None or not acc[name]:
            continue
        pos = np.vstack([a[0] for a in acc[name]])
        vel = np.vstack([a[1] for a in acc[name]])
        V = np.concatenate([a[2] for a in acc[name]])
        h0 = np.concatenate([a[3] for a in acc[name]])
        tgt = np.concatenate([a[4] for a in acc[name]])
        z0 = window.sample(pos[:, 0], pos[:, 1])["z"] if window is not None else None
        phases[name] = PhaseSetup(name, spec.density, np.ascontiguousarray(pos), np.ascontiguousarray(vel), V, h0, z0,
                                  tgt if np.isfinite(tgt).any() else None)

    walls_1d = np.array([w.x for w in case.walls if isinstance(w, PointWall)], dtype=float)
    segs = []
    for w in case.walls:
        if isinstance(w, PolylineWall):
            pts = list(w.points) + ([w.points[0]] if w.closed else [])
            for p, q in zip(pts[:-1], pts[1:]):
                segs.append([p[0], p[1], q[0], q[1]])
    walls_2d = np.array(segs, dtype=float).reshape(-1, 4)
    wall_corners = _corners(walls_2d)

    visc = num.viscosity
    alpha, beta = (visc.alpha, visc.beta) if isinstance(visc, S.MonaghanViscosity) else (0.0, 0.0)
    t = case.time
    stop = t.stop
    out = case.output
    if out.runout_direction is not None:
        rd = np.zeros(2)
        rd[:d] = out.runout_direction
    else:
        rd = sdir.copy()
    nrm = np.linalg.norm(rd)
    rd = rd / nrm if nrm > 0 else np.array([1.0, 0.0])
    # when every region is a raster, the release as given: its rasters, its area, its highest point R
    release_input = np.sum(given, axis=0) if given and len(given) == len(case.initial) else None
    return Setup(
        dim=d, g=g, kernel=KERNEL_IDS[num.kernel], eta=eta, growth=num.max_smoothing_growth,
        grad_h=num.grad_h, integrator=num.integrator, cfl=num.cfl, dt_max=num.dt_max, dt_min=num.dt_min,
        alpha=alpha, beta=beta, min_solid_fraction=num.min_solid_fraction,
        consistent_cross=(num.cross_gradient == "consistent"
                          or (num.cross_gradient == "auto" and drag_law == D.DRAG_NONE)), dx=dx,
        g_n=g_n, g_t=g_t, slope_angle=th, slope_dir=sdir,
        drag_law=drag_law, drag_p=drag_p, solid_law=s_law, tan_phi=tan_phi, xi=xi, stress_mode=stress,
        fluid_law=w_law, n_manning=n_man, walls_1d=walls_1d, walls_2d=walls_2d, wall_corners=wall_corners,
        t_end=t.end, snapshot_times=_snapshot_times(t),
        monitor_interval=out.monitor_interval or t.end / 200.0,
        stop_ke_fraction=stop.kinetic_energy_fraction if stop else 0.0,
        stop_min_time=stop.min_time if stop else 0.0, stop_max_speed=stop.max_speed if stop else 0.0,
        stop_min_height=stop.min_height if stop else 0.0, max_steps=t.max_steps,
        front_threshold=out.front_threshold, deposit_speed=out.deposit_speed, runout_direction=rd,
        threads=num.threads,
        split_enabled=bool(num.splitting.enabled),
        split_area=num.splitting.area_ratio * dx * dx if d == 2 else num.splitting.length_ratio * dx,
        split_min_h=num.splitting.min_height,
        split_max_factor=num.splitting.max_particles_factor,
        sleep_after=num.sleeping.after_steps if num.sleeping.enabled else 0, phases=phases,
        terrain=window, curvature=getattr(case.bed, "curvature", True),
        vertical=window is not None and case.bed.pressure == "vertical",
        explicit_sources=num.source_terms == "explicit",
        erosion=(TS.make_erosion(case.erosion, window, Path(base_dir), {k: p.density for k, p in phases.items()},
                                 warnings) if window is not None else None),
        release_top=(TS.release_top(phases, release_input, window.terrain) if window is not None else None),
        release_input=release_input,
        rasters=window is not None and out.rasters, intensity=out.intensity_scheme(), warnings=warnings,
    )
