"""The engine: the particle state of one run and the stages of one step
(the loop around it, its outputs and stop criteria: debrisflow/run_loop.py).

One step from t^n (MODEL.md section 4, and where it does better):

1. evaluate the right-hand side at (x^n, v^n): ghosts for walls, a multi-level
   cell grid shared by both phases, neighbour lists (the last ones kept
   while the particles have moved less than their margin: Engine._reusable),
   summation heights (Newton on l), the other phase interpolated at each
   particle (its height by a sum,
   its velocity by a linearly consistent fit), partial pressures, accelerations;
2. dt = CFL min l/(c + |v|), clipped to dt_max and to the next output time;
3. the remaining stages of the explicit Runge-Kutta tableau (hyperbolic part);
4. the local implicit step (``numerics.local_step``): drag exactly, Coulomb
   friction as a projection, in one solve per particle with the other phase's
   velocities interpolated at x^n. The velocity change it makes is spread
   over the step in the positions (x += dt/2 (v' - v*)), so a particle that
   was at rest and stays at rest does not move at all;
5. walls: particles that crossed one are put back; finiteness checks.

Absent things cost nothing: a missing phase has no arrays and no loops, no
walls means no ghosts, no drag and no friction skip step 4. A deposit held at
rest sleeps (numerics/sleep.py): its rows are left out of the neighbour
lists, the Newton solves and the forces, its last heights kept for its
neighbours, until something moves within reach. Optionally (2D),
particles stretched at thin fronts are split between steps (numerics/splitting.py).

What the state reads as (snapshots, monitor rows, speeds, kinetic energy, the
grid outputs' arrays) is in debrisflow/engine_views.py, a base of Engine.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import Dict, Optional

import numpy as np

from .engine_views import EngineViews
from .numerics import sleep, sph
from .numerics.integrators import REAL_AXIS_LIMIT, tableau
from .numerics.kernels import SUPPORT
from .numerics.local_step import explicit_sources, local_update
from .numerics.neighbours import (ScanBuffer, build_grid, grid_frame, max_distance, neighbour_list, splice_rows,
                                  transpose)
from .numerics.energy_line import EnergyLine
from .numerics.splitting import offsets, split, stretched
from .numerics.surface import surface_terms, zero_non_finite
from .numerics.walls import enforce, first_leak, make_ghosts, mirror_velocity
from .setup import Setup

NEWTON_TOL = 1e-8
NEWTON_MAXIT = 30
EXPLICIT_SAFETY = 0.9  # of the real-axis stability limit, for explicit drag
# On a terrain a step carries no particle further than this share of the bed's feature
# length (the flow-scale bed's Gaussian sigma, at least one DTM cell): the integrator
# then resolves the slope and curvature it meets along its path, and a frictionless
# particle's energy error converges at its order instead of growing with the speed.
BED_STEP = 0.25
EXTEND_FRACTION = 0.05  # up to this share of a phase's particles outgrowing their lists: extend those rows only
REUSE_ROOM = 1.02  # kept lists serve while every support, grown by this, plus twice the motion fits them
CELL_MARGIN = 1.1  # search radius = support * margin, so that l may grow by 10% within a stage (else the lists are rebuilt)


class StageClock:
    """Wall time per stage of the run loop (s), for the throughput benchmark:
    ``lap(name)`` adds the time since the previous lap (or ``start``) to name."""

    STAGES = ("neighbours", "heights", "interpolation", "forces", "integration", "local_step", "terrain",
              "output")

    def __init__(self):
        self.total = {k: 0.0 for k in self.STAGES}
        self._t = _time.perf_counter()

    def start(self) -> None:
        self._t = _time.perf_counter()

    def lap(self, name: str) -> None:
        t = _time.perf_counter()
        self.total[name] += t - self._t
        self._t = t


class RunFailed(RuntimeError):
    """A non-finite value, a collapsing step or a similar breakdown."""


class LeftDTM(Exception):
    """Every particle of a phase has left the DTM (or reached NODATA): the
    run ends well (status left_dtm), its products up to here are complete."""


@dataclass
class PhaseEval:
    """Per-phase fields at one evaluation (rows: real particles, then ghosts)."""

    pos: np.ndarray
    vel: np.ndarray
    V: np.ndarray
    l: np.ndarray
    h: np.ndarray
    om: np.ndarray
    h_oth: np.ndarray
    v_oth: np.ndarray
    c: np.ndarray
    acc: np.ndarray
    n: int
    parent: np.ndarray
    vmap: np.ndarray  # ghost velocity maps (K x 2 x 2)
    own: tuple  # (offs, nbr): neighbours in this phase's rows
    cross: Optional[tuple] = None  # (offs, nbr): neighbours in the other phase's rows
    l_all: Optional[np.ndarray] = None  # l and h extended to the ghost rows
    h_all: Optional[np.ndarray] = None
    geo: Optional["Geometry"] = None  # the bed under the real particles
    rate: Optional[np.ndarray] = None  # drag relaxation rate (1/s), explicit source terms only
    v_sm: Optional[np.ndarray] = None  # own velocity interpolated at the particles (the drag's slip), with drag
    hdot: Optional[np.ndarray] = None  # dh/dt along the motion (m/s): the next stage's first guess of l


@dataclass
class Geometry:
    """The bed under each real particle at one evaluation (numerics/surface.py):
    g_n bed-normal gravity (friction), g_p = g_n cos (pressure, multiplies the
    summation height; its centripetal part bounded, numerics/surface.py), g_t
    driving gravity (N x 2), and on a DTM the inverse
    metric (N x 3), cos(theta), grad Z (N x 2) and Z."""

    gn: np.ndarray
    gp: np.ndarray
    gt: np.ndarray
    ginv: np.ndarray
    cos: np.ndarray
    slope: np.ndarray
    z: Optional[np.ndarray] = None


class Engine(EngineViews):
    """Holds the particle state of one run and advances it."""

    def __init__(self, setup: Setup):
        self.s = setup
        self.names = list(setup.phases)
        self.rho = {k: p.density for k, p in setup.phases.items()}
        self.pos = {k: p.pos.copy() for k, p in setup.phases.items()}
        self.vel = {k: p.vel.copy() for k, p in setup.phases.items()}
        self.V = {k: p.V.copy() for k, p in setup.phases.items()}
        d = setup.dim
        # initial smoothing length from the lattice: l = eta (V/h)^(1/d)
        self.l = {k: setup.eta * (p.V / p.h0) ** (1.0 / d) for k, p in setup.phases.items()}
        self.l0 = {k: v.copy() for k, v in self.l.items()}  # resolution of each particle at its creation
        self.l_cap = {k: setup.growth * v for k, v in self.l.items()}
        self.n_initial = {k: p.n for k, p in setup.phases.items()}
        self._lists = None  # the last neighbour lists built and what they cover (see _reusable)
        self._awake_version = 0
        self._rows_est: Dict[tuple, np.ndarray] = {}  # the last list's row lengths, per list kind (_neighbours)
        self._scan_buf = ScanBuffer()  # the list scans' buffer, reused build after build
        self.t = 0.0
        self.step = 0
        self.wall_hits = 0
        self._dt_now = float("nan")  # the step being taken (messages)
        self.two = "solid" in self.names and "fluid" in self.names
        r = self.rho.get("fluid", 0.0) / self.rho["solid"] if "solid" in self.rho else 0.0
        self.r = r
        self.a_tab, self.b_tab = tableau(setup.integrator)
        self.has_walls = setup.walls_1d.shape[0] > 0 or setup.walls_2d.shape[0] > 0
        self.drag = self.two and setup.drag_law != 0
        sources = self.drag or setup.solid_law != 0 or setup.fluid_law != 0
        self.explicit = setup.explicit_sources and sources  # drag and friction in every stage's right-hand side
        self.local = sources and not self.explicit  # else in one local implicit step per step
        self._g_t = {k: np.broadcast_to(setup.g_t, (p.n, 2)).copy() for k, p in setup.phases.items()}
        self._g_n = {k: np.full(p.n, setup.g_n) for k, p in setup.phases.items()}
        self.terrain = setup.terrain  # a TerrainWindow on a DTM bed, else None
        self.erosion = setup.erosion  # an ErosionGrid on the DTM window, or None (costs nothing)
        self._bed_applied = np.zeros(self.terrain.terrain.shape) if self.erosion is not None else None
        self.rasters = None  # a RasterAccumulator, set by _run when the case writes rasters
        self.removed: Dict[str, int] = {}
        self.removed_volume: Dict[str, float] = {}
        self.clock = StageClock()
        self.metric = self.terrain is not None
        # on a terrain: each particle's start head and path, the largest excess, the travel angles
        self.energy = (EnergyLine(setup.g, {k: p.z0 for k, p in setup.phases.items()}, self.pos, self.vel)
                       if self.metric and not setup.vertical else None)
        self.vertical = setup.vertical  # Saint-Venant on the map (well balanced); metric factors off
        self._no_metric = np.zeros((1, 3))
        self._flat_geo: Dict[str, Geometry] = {}
        # sleeping (numerics/sleep.py): only where the local step can stop particles exactly
        self.sleep_after = setup.sleep_after if self.local else 0
        self._reset_sleep()
        self.slept = 0  # particle-steps skipped asleep
        self.load: Dict[str, np.ndarray] = {}  # friction's load per particle at the last local step (local_step.py)
        self.woken = 0  # particles woken
        self.particle_steps = 0

    def _reset_sleep(self) -> None:
        """Everybody awake, no step at rest counted (after particles were added or removed)."""
        self._awake_version += 1  # the kept neighbour lists are void
        self.rest = {k: np.zeros(v.size, dtype=np.int64) for k, v in self.V.items()}
        self.asleep = {k: np.zeros(v.size, dtype=bool) for k, v in self.V.items()}
        self._awake: Dict[str, np.ndarray] = {}  # phase -> indices of its awake particles, while some sleep
        # phase -> (h, om, h_oth, grad h_oth, acc, l) of the last step-start evaluation
        self._cache: Dict[str, tuple] = {}

    def geometry(self, k: str, pos: np.ndarray, vel: np.ndarray) -> Geometry:
        """The bed under the particles of phase k at (pos, vel)."""
        n = pos.shape[0]
        if not self.metric:  # uniform: built once per phase (and particle count), shared by the evaluations
            geo = self._flat_geo.get(k)
            if geo is None or geo.cos.shape[0] != n or geo.gn is not self._g_n[k]:
                g = self._g_n[k]
                geo = self._flat_geo[k] = Geometry(g, g, self._g_t[k], self._no_metric, np.ones(n), np.zeros((n, 2)))
            return geo
        b = self.terrain.sample(pos[:, 0], pos[:, 1])
        if self.vertical:  # the bed enters through eta = h + Z (sph.surface_gradient_rhs)
            g = np.full(n, self.s.g)
            return Geometry(g, g, np.zeros((n, 2)), self._no_metric, np.ones(n), np.zeros((n, 2)), b["z"])
        # outside the DTM (a particle about to be removed): a flat bed there
        zx, zy, zxx, zxy, zyy = b["zx"], b["zy"], b["zxx"], b["zxy"], b["zyy"]
        zero_non_finite((zx, zy, zxx, zxy, zyy))
        cos, gn, gp = np.empty(n), np.empty(n), np.empty(n)
        gt, ginv = np.empty((n, 2)), np.empty((n, 3))
        surface_terms(zx, zy, zxx, zxy, zyy, vel, n, self.s.g, self.s.curvature, cos, gn, gp, gt, ginv)
        return Geometry(gn, gp, gt, ginv, cos, np.column_stack([zx, zy]), b["z"])

    # ------------------------------------------------------------ evaluation
    def evaluate(self, pos: Dict[str, np.ndarray], vel: Dict[str, np.ndarray],
                 step_start: bool = True) -> Dict[str, PhaseEval]:
        """The right-hand side at (pos, vel). ``step_start``: also interpolate
        the other phase's velocity, which only the local step at the start of
        a step uses (the later Runge-Kutta stages skip it)."""
        s = self.s
        clk = self.clock
        clk.start()
        if not step_start:  # a later stage sees the previous stage's state (a step's start was checked at its end)
            for k in self.names:
                self._check_finite(k, pos[k], vel[k], "in a stage of the step from")
        ev: Dict[str, PhaseEval] = {}
        margin = CELL_MARGIN
        moved = self._reusable(pos)  # the last lists still hold every pair within reach: their build moved this far
        for attempt in range(4):
            allpos, rads = {}, {}
            for k in self.names:
                if self.has_walls:
                    reach = SUPPORT * margin * float(self.l[k].max())
                    gp, gn, par = make_ghosts(pos[k], s.walls_1d, s.walls_2d, s.wall_corners, reach)
                    allpos[k] = (np.vstack([pos[k], gp]), gn, par)
                else:
                    allpos[k] = (pos[k], np.empty((0, 2, 2)), np.empty(0, dtype=np.int64))
                rads[k] = self._ext(self._search_radius(k, margin), allpos[k][2])
            ghosts = any(a[2].size for a in allpos.values())
            if ghosts:  # a wall within reach: lists are built with the ghosts of this evaluation
                moved = None
            if moved is None:
                x0, y0, cell, nx, ny = grid_frame([a[0] for a in allpos.values()], list(rads.values()))
                grids = {k: build_grid(allpos[k][0], rads[k], x0, y0, cell, nx, ny) for k in self.names}
            bad = 0
            for k in self.names:
                P, gn, par = allpos[k]
                n = pos[k].shape[0]
                V = self._ext(self.V[k], par)
                aw = self._awake.get(k)
                if moved is not None:  # covers l up to what the list's radius less twice the motion reaches
                    offs, nbr = self._lists["own"][k]
                    l_list = (self._lists["rads"][k][:n] - 2.0 * moved) / SUPPORT
                else:
                    offs, nbr = self._neighbours(("own", k), P, rads[k], n, P, grids[k], aw)
                    l_list = rads[k][:n] / SUPPORT
                clk.lap("neighbours")
                l = self.l[k]
                flags = np.zeros(n, dtype=np.int64)
                if aw is None:
                    h = np.empty(n)
                    om = np.empty(n)
                    nbad = sph.summation_heights(P, V, l, self.l_cap[k], l_list, n, offs, nbr,
                                                 s.kernel, s.dim, s.eta, NEWTON_TOL, NEWTON_MAXIT, s.grad_h, h, om,
                                                 flags)
                else:  # the sleepers keep their last heights
                    h = self._cache[k][0].copy()
                    om = self._cache[k][1].copy()
                    nbad = sph.summation_heights_rows(aw, P, V, l, self.l_cap[k], l_list, offs, nbr,
                                                      s.kernel, s.dim, s.eta, NEWTON_TOL, NEWTON_MAXIT, s.grad_h, h,
                                                      om, flags)
                clk.lap("heights")
                if nbad and moved is not None:  # an l outgrew the kept list: build afresh
                    bad += nbad
                    break
                if nbad and not self.has_walls and nbad <= EXTEND_FRACTION * n:
                    offs, nbr, nbad, grids[k] = self._extend_rows(k, P, V, rads[k], n, grids[k], offs, nbr, h, om,
                                                                  flags)
                bad += nbad
                v_all = np.vstack([vel[k], mirror_velocity(vel[k], gn, par)]) if par.size else vel[k]
                l_now = l.copy()  # self.l[k] is updated in place by the next evaluation's Newton
                ev[k] = PhaseEval(P, v_all, V, l_now, h, om, np.zeros(n), np.zeros((n, 2)), np.empty(n),
                                  np.empty((n, 2)), n, par, gn, (offs, nbr), None,
                                  self._ext(l_now, par), self._ext(h, par), self.geometry(k, pos[k], vel[k]))
                clk.lap("terrain" if self.metric else "heights")
            if bad == 0:
                break
            if moved is not None:
                moved = None
                continue
            margin *= 1.5
        # other-phase interpolation (needs both phases' l and h)
        grad = {k: np.zeros((ev[k].n, 2)) for k in self.names}
        if self.two:
            for k, o in (("solid", "fluid"), ("fluid", "solid")):
                a, b = ev[k], ev[o]
                clk.lap("interpolation")
                aw = self._awake.get(k)
                if moved is not None:
                    offs, nbr = self._lists["cross"][k]
                elif k == "fluid" and not ghosts and not self._awake:  # the solid's cross list, seen from the fluid
                    offs, nbr = transpose(*b.cross, a.n)
                else:
                    offs, nbr = self._neighbours(("cross", k), a.pos, rads[k], a.n, b.pos, grids[o], aw)
                clk.lap("neighbours")
                a.cross = (offs, nbr)
                sph.cross_interpolate(a.pos, a.l_all, a.n, b.pos, b.V, b.h_all, b.l_all, offs, nbr, s.kernel, s.dim,
                                      s.consistent_cross, a.h_oth, grad[k])
                if aw is not None:  # the sleepers' rows are empty: their last values
                    sl = self.asleep[k]
                    a.h_oth[sl] = self._cache[k][2][sl]
                    grad[k][sl] = self._cache[k][3][sl]
                if self.explicit:  # the sources of every stage (the local step interpolates its own)
                    sph.interp_velocity(a.pos, a.l_all, a.n, b.pos, b.V, b.h_all, b.l_all, b.vel, b.vel, offs, nbr,
                                        s.kernel, s.dim, a.v_oth, np.empty_like(a.v_oth))
                    if self.drag:
                        a.v_sm = self._own_smoothed(a, a.vel, a.vel)[0]
            clk.lap("interpolation")
        if moved is None and not ghosts:  # kept for the next evaluations while they move little
            self._lists = {"pos": {k: pos[k].copy() for k in self.names}, "rads": rads,
                           "own": {k: ev[k].own for k in self.names},
                           "cross": {k: ev[k].cross for k in self.names}, "version": self._awake_version}
        # pressures and accelerations
        for k in self.names:
            e = ev[k]
            g_n = e.geo.gp
            if k == "solid":
                hw = e.h_oth
                if self.two:
                    f = s.min_solid_fraction
                    hw = np.minimum(hw, e.h * (1.0 - f) / f)
                p = 0.5 * g_n * e.h * (e.h + (1.0 - self.r) * hw)
                kappa = self.r
            else:
                p = 0.5 * g_n * e.h * e.h
                kappa = 1.0
            e.c = np.sqrt(g_n * (e.h + e.h_oth))
            kappa_g = g_n * kappa if self.two else np.zeros(e.n)
            par = e.parent
            offs, nbr = e.own
            e.hdot = np.empty(e.n)
            if self.vertical:
                eta = e.h + np.nan_to_num(e.geo.z)
                sph.surface_gradient_rhs(e.pos, e.vel, e.V, e.h_all, e.l_all, self._ext(eta, par),
                                         self._ext(e.c, par), e.n, offs, nbr, s.kernel, s.dim, s.alpha, s.beta,
                                         s.g, e.acc, e.hdot)
                continue
            sph.momentum_rhs(e.pos, e.vel, e.V, e.h_all, e.l_all, self._ext(e.om, par),
                             self._ext(p, par), self._ext(e.c, par), e.n, offs, nbr, s.kernel, s.dim,
                             s.alpha, s.beta, kappa_g, grad[k], e.geo.gt, self.metric, e.geo.ginv, e.acc, e.hdot)
            if self.explicit:
                e.rate = np.empty(e.n)
                explicit_sources(k == "solid", e.n, e.h, e.h_oth, e.geo.gn, vel[k],
                                 vel[k] if e.v_sm is None else e.v_sm, e.v_oth,
                                 self.rho.get("solid", 1.0), self.rho.get("fluid", 0.0), s.drag_law, s.drag_p[0],
                                 s.drag_p[1], s.solid_law, s.tan_phi, s.xi, s.stress_mode, s.fluid_law,
                                 s.n_manning, self.metric and not self.vertical, e.geo.slope, e.geo.cos, e.acc,
                                 e.rate)
        for k in self._awake:  # a sleeper's explicit acceleration: its last one (the local step stops it)
            sl = self.asleep[k]
            ev[k].acc[sl] = self._cache[k][4][sl]
        if step_start and self.sleep_after:
            self._cache = {k: (ev[k].h, ev[k].om, ev[k].h_oth, grad[k], ev[k].acc, ev[k].l) for k in self.names}
        clk.lap("forces")
        return ev

    def _search_radius(self, k, margin=CELL_MARGIN):
        """Search radius of phase k's real particles: the support with a margin, within the cap."""
        return SUPPORT * np.minimum(self.l[k] * margin, self.l_cap[k])

    def _reusable(self, pos) -> Optional[float]:
        """How far the particles moved since the last lists were built, if
        those still hold every pair within the kernel supports: a pair closer
        than SUPPORT max(l_i, l_j) now was closer than that + 2 D then (D
        the largest motion since), so the lists serve while SUPPORT l + 2 D
        is within the radius they were built with, for every particle (the
        Newton solves then cover l up to (that radius - 2 D) / SUPPORT, and
        build afresh if one needs more). Not where a wall makes ghosts (they
        change), nor once the particles or the sleepers changed. In
        practice: the third stage of RK4 (at the time of the second), slow
        flows, a deposit creeping."""
        L = self._lists
        if L is None or L["version"] != self._awake_version:
            return None
        if any(pos[k].shape[0] != L["pos"][k].shape[0] for k in self.names):
            return None
        moved = max(max_distance(pos[k], L["pos"][k]) for k in self.names)
        for k in self.names:  # each support, with room for l to grow 2 % in the Newton solve
            if np.any(SUPPORT * REUSE_ROOM * self.l[k] + 2.0 * moved > L["rads"][k][: self.l[k].size]):
                return None
        return moved

    def _extend_rows(self, k, P, V, rad, n, grid, offs, nbr, h, om, flags):
        """The few particles whose l outgrew their neighbour list (an edge at
        the start, a thinning front): widen their search radius (in ``rad``,
        so that the cross-phase lists see it too) by 1.5 and redo only their
        Newton solves, up to three times; returns the spliced list, how many
        still need more (then the caller rebuilds all) and the grid.

        The lists must stay symmetric (j in i's row iff i in j's: the pair
        forces are antisymmetric only then, and the searches use
        max(rad_i, rad_j)), so the rows rebuilt are those of the widened
        particles and of every particle their new radius reaches; the grid
        is rebuilt because its levels are chosen by the radii."""
        s = self.s
        clk = self.clock
        for _ in range(3):
            rows = np.nonzero(flags)[0]
            if rows.size == 0:
                break
            rad[rows] = np.minimum(1.5 * rad[rows], SUPPORT * self.l_cap[k][rows])
            grid = build_grid(P, rad, *grid_frame([P], [rad]))
            _, reach = neighbour_list(P[rows], rad[rows], rows.size, P, grid)
            touched = np.union1d(rows, reach)
            sub_offs, sub_nbr = neighbour_list(P[touched], rad[touched], touched.size, P, grid)
            offs, nbr = splice_rows(offs, nbr, touched, sub_offs, sub_nbr)
            clk.lap("neighbours")
            flags[rows] = 0
            nbad = sph.summation_heights_rows(rows, P, V, self.l[k], self.l_cap[k], rad[:n] / SUPPORT, offs, nbr,
                                              s.kernel, s.dim, s.eta, NEWTON_TOL, NEWTON_MAXIT, s.grad_h, h, om,
                                              flags)
            clk.lap("heights")
            if nbad == 0:
                break
        return offs, nbr, int(flags.sum()), grid

    def _neighbours(self, key, qpos, qrad, nq, spos, grid, rows=None):
        """neighbour_list of the nq query points, or of ``rows`` of them only
        (the awake ones: a list over all nq rows in which the others are
        empty). One scan where the previous list of this kind gives each row
        its room (its last length plus 25 %; the rows of the sleepers keep
        theirs for when they wake), else a count and a fill (the first list,
        a changed number of particles)."""
        last = self._rows_est.get(key)
        if last is not None and last.shape[0] != nq:
            last = None
        if rows is None:
            offs, nbr = neighbour_list(qpos, qrad, nq, spos, grid, last, self._scan_buf)
            self._rows_est[key] = np.diff(offs)
            return offs, nbr
        sub, nbr = neighbour_list(qpos[rows], qrad[rows], rows.size, spos, grid,
                                  None if last is None else last[rows], self._scan_buf)
        cnt = np.zeros(nq, dtype=np.int64)
        cnt[rows] = np.diff(sub)
        offs = np.zeros(nq + 1, dtype=np.int64)
        np.cumsum(cnt, out=offs[1:])
        est = cnt.copy() if last is None else last.copy()
        est[rows] = cnt[rows]
        self._rows_est[key] = est
        return offs, nbr

    @staticmethod
    def _ext(a, parent):
        """Real-particle array extended to the ghosts (copies of their parents)."""
        return np.concatenate([a, a[parent]]) if parent.size else a

    # ------------------------------------------------------------------ step
    def dt_cfl(self, ev) -> float:
        """CFL step; with explicit drag also 0.9 of the scheme's real-axis
        stability limit over the largest drag relaxation rate; on a terrain
        also BED_STEP of the bed's feature length over the fastest map speed."""
        dt = min(sph.cfl_dt(self.l[k], ev[k].c, self.vel[k], ev[k].n, self.s.cfl) for k in self.names)
        if self.explicit:
            lam = max(float(ev[k].rate.max(initial=0.0)) for k in self.names)
            if lam > 0.0:
                dt = min(dt, EXPLICIT_SAFETY * REAL_AXIS_LIMIT[self.s.integrator] / lam)
        if self.metric and not self.vertical:
            t = self.terrain.terrain
            vmax = max(float(np.sqrt((self.vel[k] ** 2).sum(axis=1)).max(initial=0.0)) for k in self.names)
            if vmax > 0.0:
                dt = min(dt, BED_STEP * max(t.bed_sigma, t.dx) / vmax)
        return dt

    def advance(self, ev1: Dict[str, PhaseEval], dt: float) -> None:
        """One full step of size dt from the state evaluated in ev1."""
        self._dt_now = dt  # for the messages of _check_finite
        a, b = self.a_tab, self.b_tab
        ns = len(b)
        clk = self.clock
        clk.start()
        kx = {k: [self.vel[k]] for k in self.names}
        kv = {k: [ev1[k].acc] for k in self.names}  # each evaluation allocates its own acc
        kl = {k: [self._l_rate(ev1[k], k)] for k in self.names}
        for st in range(1, ns):
            ps, vs = {}, {}
            for k in self.names:
                ps[k] = self.pos[k] + dt * sum(a[st, j] * kx[k][j] for j in range(st) if a[st, j] != 0.0)
                vs[k] = self.vel[k] + dt * sum(a[st, j] * kv[k][j] for j in range(st) if a[st, j] != 0.0)
                self._guess_l(k, ev1[k].l, dt, [a[st, j] for j in range(st)], kl[k])
            clk.lap("integration")
            evs = self.evaluate(ps, vs, step_start=False)
            for k in self.names:
                kx[k].append(vs[k])
                kv[k].append(evs[k].acc)
                kl[k].append(self._l_rate(evs[k], k))
        pos_new, vel_new = {}, {}
        for k in self.names:
            pos_new[k] = self.pos[k] + dt * sum(b[j] * kx[k][j] for j in range(ns))
            vel_new[k] = self.vel[k] + dt * sum(b[j] * kv[k][j] for j in range(ns))
            self._guess_l(k, ev1[k].l, dt, b, kl[k])
        clk.lap("integration")
        if self.local:
            vel_star = vel_new
            vel_new = self._local_step(ev1, vel_star, dt)
            clk.lap("local_step")
            at_rest = {}
            for k in self.names:
                if k in self._awake:  # some sleep
                    vel_new[k][self.asleep[k]] = 0.0
                pos_new[k] += 0.5 * dt * (vel_new[k] - vel_star[k])
                rest = np.all(self.vel[k] == 0.0, axis=1) & np.all(vel_new[k] == 0.0, axis=1)
                pos_new[k][rest] = self.pos[k][rest]
                at_rest[k] = rest
        if self.has_walls:
            for k in self.names:
                self.wall_hits += enforce(pos_new[k], vel_new[k], self.pos[k], self.s.walls_1d, self.s.walls_2d)
                i, w = first_leak(pos_new[k], self.pos[k], self.s.walls_1d, self.s.walls_2d)
                if i >= 0:
                    where = (f"wall point {w} (x = {self.s.walls_1d[w]:g} m)" if self.s.walls_1d.shape[0]
                             else f"wall segment {w}")
                    raise RunFailed(f"{k} particle {i} left the domain through {where} at t = {self.t + dt:.6g} s "
                                    f"(dt = {dt:.3g} s), from x = {self.pos[k][i].tolist()} to "
                                    f"{pos_new[k][i].tolist()} m")
        for k in self.names:
            self._check_finite(k, pos_new[k], vel_new[k], "at the end of the step from")
        self.pos, self.vel = pos_new, vel_new
        self.t += dt
        self.step += 1
        n_all = sum(v.size for v in self.V.values())
        self.particle_steps += n_all
        if self.sleep_after:
            self.slept += sum(int(self.asleep[k].sum()) for k in self._awake)
            self._sleep_update(at_rest, dt)
        clk.lap("integration")

    def _l_rate(self, e, k):
        """dl/dt = -(l / (d h)) dh/dt of phase k's real particles at evaluation e
        (from l = eta (V/h)^(1/d)); 0 for sleepers (their l is kept)."""
        rate = -e.l / (self.s.dim * e.h) * e.hdot
        if k in self._awake:
            rate[self.asleep[k]] = 0.0
        return rate

    def _guess_l(self, k, l0, dt, coef, rates):
        """First guess of the next Newton solve of l: l0 + dt sum_j coef_j
        rate_j, as the Runge-Kutta stage (or the step, with the weights b)
        moves the positions. From the previous evaluation's l the solves of a
        disordered 2D flow took 1.3-2 sums, from this guess 1.0-1.1 with one
        phase and 1.0-1.3 with two, whose local step moves the particles
        after the guess (benchmarks/results/throughput.md). Kept within
        0.8-1.25 of l0 and the cap; only a guess (the Newton solve sets l)."""
        guess = l0 + dt * sum(c * r for c, r in zip(coef, rates) if c != 0.0)
        self.l[k] = np.minimum(np.clip(guess, 0.8 * l0, 1.25 * l0), self.l_cap[k])

    SLEEP_LOAD = 0.9  # a particle at rest counts towards sleeping only if friction holds it with this load at most
    SLEEP_REACH = 4.0  # wake/sleep distances add this times dt |v| of the moving particle (twice 2 steps' travel)

    def _sleep_update(self, at_rest, dt) -> None:
        """Count the steps at rest, then put to sleep and wake (numerics/sleep.py)."""
        for k in self.names:  # held firmly at rest: the step counts towards sleeping
            self.rest[k] = np.where(at_rest[k] & (self.load[k] <= self.SLEEP_LOAD), self.rest[k] + 1, 0)
        if not any(a.any() for a in self.asleep.values()) and not any(
                (r >= self.sleep_after).any() for r in self.rest.values()):
            return
        rad = [self._search_radius(k) for k in self.names]
        travel = [self.SLEEP_REACH * dt * np.sqrt((self.vel[k] ** 2).sum(axis=1)) for k in self.names]
        slept, woken = sleep.update([~at_rest[k] for k in self.names], [self.rest[k] for k in self.names],
                                    [self.asleep[k] for k in self.names], [self.pos[k] for k in self.names], rad,
                                    travel, self.sleep_after)
        self.woken += woken
        if slept:  # self.l holds the next step's guess: a sleeper keeps the l at its position, the step start's
            for k in self.names:
                sl = self.asleep[k]
                self.l[k][sl] = self._cache[k][5][sl]
        if slept or woken:
            self._awake = {k: np.nonzero(~a)[0] for k, a in self.asleep.items() if a.any()}
            self._awake_version += 1

    def _local_step(self, ev1, vel_star, dt):
        s = self.s
        out = {}
        for k in self.names:
            e = ev1[k]
            v_oth_n = v_oth_s = e.v_oth  # zeros with one phase
            sm_n = sm_s = self.vel[k]  # without drag the slip is not used
            if self.two:  # the other phase at n and after the explicit part, one pass with the weights of both
                o = "fluid" if k == "solid" else "solid"
                b = ev1[o]
                offs, nbr = e.cross[0], e.cross[1]
                v_oth_n, v_oth_s = np.empty_like(e.v_oth), np.empty_like(e.v_oth)
                sph.interp_velocity(e.pos, e.l_all, e.n, b.pos, b.V, b.h_all, b.l_all, b.vel,
                                    self._with_ghosts(b, vel_star[o]), offs, nbr, s.kernel, s.dim, v_oth_n, v_oth_s)
                if self.drag:
                    sm_n, sm_s = self._own_smoothed(e, e.vel, self._with_ghosts(e, vel_star[k]))
            res = np.empty_like(vel_star[k])
            self.load[k] = np.empty(e.n)
            local_update(k == "solid", e.n, e.h, e.h_oth, e.geo.gn, vel_star[k], sm_n, sm_s, v_oth_n, v_oth_s,
                         dt, self.rho.get("solid", 1.0), self.rho.get("fluid", 0.0), s.g, s.drag_law, s.drag_p[0],
                         s.drag_p[1], s.solid_law, s.tan_phi, s.xi, s.stress_mode, s.fluid_law, s.n_manning,
                         self.metric and not self.vertical, e.geo.slope, e.geo.cos, res, self.load[k])
            out[k] = res
        return out

    def _check_finite(self, k, pos, vel, when):
        """RunFailed naming the phase, the particles, the time and the step if
        a position or velocity is NaN or infinite."""
        if np.isfinite(pos).all() and np.isfinite(vel).all():
            return
        bad = np.nonzero(~(np.isfinite(pos).all(axis=1) & np.isfinite(vel).all(axis=1)))[0]
        raise RunFailed(f"non-finite position or velocity of {k} particle {int(bad[0])} {when} t = {self.t:.6g} s "
                        f"(dt = {self._dt_now:.3g} s); {bad.size} particle(s) affected: "
                        + ", ".join(str(int(i)) for i in bad[:8]) + (", ..." if bad.size > 8 else ""))

    @staticmethod
    def _with_ghosts(e, v):
        """Velocities of a phase's real particles extended to its ghost rows."""
        return np.vstack([v, mirror_velocity(v, e.vmap, e.parent)]) if e.parent.size else v

    def _own_smoothed(self, e, v_all, v_all2):
        """Two velocity fields of a phase (rows as e.pos) interpolated at its
        own particles by the linear fit that interpolates the other phase
        (sph.interp_velocity): the drag's slip is the difference of the two
        fits (numerics/local_step.py, local_update)."""
        out, out2 = np.empty((e.n, 2)), np.empty((e.n, 2))
        offs, nbr = e.own
        sph.interp_velocity(e.pos, e.l_all, e.n, e.pos, e.V, e.h_all, e.l_all, v_all, v_all2, offs, nbr,
                            self.s.kernel, self.s.dim, out, out2)
        return out, out2

    def split_stretched(self, ev) -> Dict[str, int]:
        """Split in two the leading particles stretched along their velocity
        beyond setup.split_area (numerics/splitting.py), within each phase's
        particle budget (the most stretched first); returns the number split
        per phase."""
        s = self.s
        done = {}
        for k in self.names:
            e = ev[k]
            room = int(s.split_max_factor * self.n_initial[k]) - self.V[k].size
            area = self.V[k] / e.h
            cand = np.nonzero((area > s.split_area) & (e.h > s.split_min_h))[0]
            if cand.size == 0 or room < 1:
                continue
            offs, nbr = e.own
            ok, s_par = stretched(cand, e.pos, self.vel[k], self.V[k], e.h, offs, nbr, s.dim)
            cand, s_par = cand[ok], s_par[ok]
            if self.metric and cand.size:  # both daughters on the DTM (not beyond its edge or on NODATA)
                d, p = offsets(self.vel[k], cand, s_par), self.pos[k][cand]
                ins = self.terrain.sample(np.r_[p[:, 0] - d[:, 0], p[:, 0] + d[:, 0]],
                                          np.r_[p[:, 1] - d[:, 1], p[:, 1] + d[:, 1]])["inside"]
                on = ins[: cand.size] & ins[cand.size:]
                cand, s_par = cand[on], s_par[on]
            if cand.size > room:
                first = np.argsort(-area[cand])[:room]
                cand, s_par = cand[first], s_par[first]
            if cand.size == 0:
                continue
            pos, vel, V, l, l0, parent = split(self.pos[k], self.vel[k], self.V[k], e.h, self.l[k], self.l0[k],
                                               cand, s_par, s.eta, s.dim)
            if self.has_walls:
                enforce(pos, vel, self.pos[k][parent], s.walls_1d, s.walls_2d)
            self.pos[k], self.vel[k], self.V[k], self.l[k], self.l0[k] = pos, vel, V, l, l0
            self.l_cap[k] = s.growth * l0
            self._g_t[k] = np.ascontiguousarray(self._g_t[k][parent])
            self._g_n[k] = np.ascontiguousarray(self._g_n[k][parent])
            if self.energy is not None:
                self.energy.take(k, parent, removal=False)
                if self.metric:  # each daughter starts from its parent's state moved to its own bed
                    pair = np.r_[cand, np.arange(e.n, V.size)]  # rear daughters in their parents' rows, front appended
                    dz = self.terrain.sample(pos[pair, 0], pos[pair, 1])["z"] - np.r_[e.geo.z[cand], e.geo.z[cand]]
                    dz[~np.isfinite(dz)] = 0.0
                    dz = dz.reshape(2, -1)
                    dz -= dz.mean(axis=0)  # what the pair gains on a curved bed still shows
                    shift = np.zeros(V.size)
                    shift[pair] = dz.ravel()
                    self.energy.shift(k, shift)
            done[k] = int(cand.size)
        if done:
            self._reset_sleep()
        return done

    # ---------------------------------------------- energy, initial heights
    def check_energy(self, ev) -> None:
        """Record the particles' paths and energy excess over their start
        heads at this step start (numerics/energy_line.py); on a terrain only."""
        if self.energy is None:
            return
        contacts = {}
        for k in self.names:
            e = ev[k]
            lists = [(k, *e.own, e.parent)]
            if e.cross is not None:
                o = next(m for m in self.names if m != k)
                lists.append((o, *e.cross, ev[o].parent))
            contacts[k] = lists
        self.energy.touch(contacts)
        self.energy.check(self.t, self.pos, {k: ev[k].geo.z for k in self.names},
                          {k: self.speed(k, ev[k].geo) for k in self.names}, self.V)

    def match_initial_heights(self, tol: float = 1e-13, maxit: int = 200) -> float:
        """Scale the volumes of the particles that have a target height (a
        region filled to a surface elevation) until their summation heights
        equal it: V <- V h_target / h, repeated (the smoothing lengths follow
        by Newton). Over a smooth bed this reaches ~1e-7 relative in 200
        iterations; a kink of the bed at the particle scale (a slope break)
        cannot be matched by a sum of smooth kernels and the iteration stalls:
        the best volumes found are kept. Returns the largest remaining
        |h / h_target - 1| (0 when no particle has a target)."""
        targets = {k: p.h_target for k, p in self.s.phases.items() if p.h_target is not None}
        if not targets:
            return 0.0
        best, best_V, since = math.inf, None, 0
        for _ in range(maxit):
            ev = self.evaluate(self.pos, self.vel, step_start=False)
            ratios = {}
            worst = 0.0
            for k, tgt in targets.items():
                m = np.isfinite(tgt)
                ratios[k] = (m, tgt[m] / ev[k].h[m])
                worst = max(worst, float(np.abs(ratios[k][1] - 1.0).max(initial=0.0)))
            if worst < best:
                best, best_V, since = worst, {k: self.V[k].copy() for k in targets}, 0
            else:
                since += 1
            if worst <= tol or since >= 10:
                break
            for k, (m, ratio) in ratios.items():
                self.V[k][m] *= ratio
        for k in targets:
            self.V[k] = best_V[k]
        return best

    # ------------------------------------------------------------ DTM bookkeeping
    BED_UPDATE = 0.01  # m: re-derive the bed's slopes once erosion has lowered it this much somewhere

    def erode(self, dt: float) -> None:
        """Entrain bed material over one step (numerics/erosion_step.py) and
        lower the bed (its derivatives recomputed once it changed by BED_UPDATE)."""
        from .numerics.erosion_step import erode

        ph = self.grid_phases(velocities=True)
        gained = erode(self.erosion, ph, dt)
        if not any(v > 0.0 for v in gained.values()):
            return
        for k in self.names:
            self.vel[k] = np.column_stack([ph[k]["vx"], ph[k]["vy"]])
        eroded = self.erosion.eroded
        if np.abs(eroded - self._bed_applied).max(initial=0.0) >= self.BED_UPDATE:
            self.terrain.lower_bed(eroded)
            self._bed_applied = eroded.copy()

    def regrid(self, shift) -> None:
        """The DTM window grew by ``shift`` (rows, cols): the grids follow."""
        t = self.terrain.terrain
        if self.erosion is not None:
            self.erosion.regrid(t, *shift)
            self._bed_applied = self.erosion.eroded.copy()
            if self._bed_applied.any():
                self.terrain.lower_bed(self._bed_applied)
        if self.rasters is not None:
            self.rasters.regrid(t, *shift)

    def follow_terrain(self) -> Optional[tuple]:
        """Grow the DTM window if the flow nears its edge, then remove the
        particles that left the DTM or reached NODATA (counted and their
        volume kept in ``removed`` / ``removed_volume``). Returns the window
        shift (rows, cols) if it grew, else None."""
        if not self.metric:
            return None
        allp = np.vstack([self.pos[k] for k in self.names])
        shift = self.terrain.ensure(allp[:, 0].min(), allp[:, 0].max(), allp[:, 1].min(), allp[:, 1].max())
        for k in self.names:
            inside = self.terrain.sample(self.pos[k][:, 0], self.pos[k][:, 1])["inside"]
            if inside.all():
                continue
            out = ~inside
            self.removed[k] = self.removed.get(k, 0) + int(out.sum())
            self.removed_volume[k] = self.removed_volume.get(k, 0.0) + float(self.V[k][out].sum())
            for name in ("pos", "vel", "V", "l", "l0", "l_cap", "_g_t", "_g_n"):
                d = getattr(self, name)
                d[k] = np.ascontiguousarray(d[k][inside])
            self.energy.take(k, inside)
            self._reset_sleep()
        if any(self.V[k].size == 0 for k in self.names):
            gone = [k for k in self.names if self.V[k].size == 0]
            raise LeftDTM(f"every {', '.join(gone)} particle left the DTM (or reached NODATA) by t = {self.t:.6g} s: "
                          "the flow runs out beyond the DTM")
        return shift
