"""Bed erosion as a grid-based source step, exact in mass.

The bed lives on the DTM grid: a remaining erodible depth d_c (m, vertical),
the eroded depth so far, the law's parameter (growth rate E_c, 1/m) and the
bed porosity n_b,c (-). One call ``erode(eg, phases, dt)`` (first-order split,
once per time step, after the transport step):

1. splat each phase a with the weights w_pc of ``numerics.gridding``:
   M_a,c = sum_p V_p w_pc (m^3), S_a,c = sum_p V_p w_pc s_p (m^4/s);
   H_c = sum_a M_a,c / dx^2 (vertical flow thickness, m),
   |v|_c = sum_a rho_a S_a,c / sum_a rho_a M_a,c (mass-weighted mean speed, m/s);
2. e_c = min(e_R(H_c, |v|_c) dt, d_c) (m), e_R from ``physics.erosion``
   (Hungr: E H |v|), so the bed never goes below its erodible depth;
3. d_c -= e_c, eroded_c += e_c; the cell's eroded volume is dV_c = e_c dx^2;
4. dV_c is split by the bed porosity (paper eq. 43, n_s = 1 - n, n_w = n, here
   with the bed's n_b): solid (1 - n_b) dV_c, fluid n_b dV_c. A phase with no
   particles in the cell (M_a,c = 0; always so for a phase the case lacks)
   hands its share to the phases present (shares renormalised over them; if
   their base shares are all 0, e.g. n_b = 0 with only fluid present, by
   volume M_a,c). Phase a's share E_a,c goes to its particles in proportion
   to their weight V_p w_pc / M_a,c in the cell:

       dV_p = V_p sum_c w_pc E_a,c / M_a,c,

   so sum_p dV_p = sum_c E_a,c: particle volume gained = bed volume lost, to
   round-off. Entrained material starts at rest (the -rho_a n_a v_a e_R terms
   of eqs. 53-54): a particle keeps its momentum, v <- v V / (V + dV).

On a uniform single-phase layer at speed s this gives dV_p = V_p E s dt
whatever H is, i.e. dV/ds = E V (Hungr et al. 2005).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from debrisflow.numerics.gridding import (MAX_RADIUS_CELLS, WENDLAND_C2, buffer_size, check_regrid, gather_into,
                                          grid_params, new_bbox, splat_into)
from debrisflow.physics.erosion import EROSION_HUNGR, erosion_rate

VELOCITY_KEYS = ("vx", "vy", "vz", "speed")  # scaled by V / (V + dV) when present
PHASE_ORDER = ("solid", "fluid")
KIND_SOLID = 0
KIND_FLUID = 1


@njit(cache=True)
def _erode_cells(S, rho, kind, law, E, nb, remaining, eroded, dt, area, bbox, R, vol):
    """Steps 2-4 on the cells of ``bbox``: R[a] = E_a,c / M_a,c (the relative
    volume gain per unit weight), vol[a] += sum_c E_a,c; zeroes S there."""
    na = S.shape[0]
    for i in range(bbox[0], bbox[1] + 1):
        for j in range(bbox[2], bbox[3] + 1):
            m = 0.0
            rm = 0.0
            rs = 0.0
            for a in range(na):
                m += S[a, 0, i, j]
                rm += rho[a] * S[a, 0, i, j]
                rs += rho[a] * S[a, 1, i, j]
            if m > 0.0 and rm > 0.0:
                e = erosion_rate(law, E[i, j], m / area, rs / rm) * dt
                if not (e > 0.0):  # also NaN
                    e = 0.0
                if e > remaining[i, j]:
                    e = remaining[i, j]
                if e > 0.0:
                    remaining[i, j] -= e
                    eroded[i, j] += e
                    dV = e * area
                    base = 0.0
                    for a in range(na):
                        if S[a, 0, i, j] > 0.0:
                            base += 1.0 - nb[i, j] if kind[a] == KIND_SOLID else nb[i, j]
                    for a in range(na):
                        Ma = S[a, 0, i, j]
                        if Ma > 0.0:
                            if base > 0.0:
                                share = (1.0 - nb[i, j] if kind[a] == KIND_SOLID else nb[i, j]) / base
                            else:
                                share = Ma / m
                            Ea = share * dV
                            R[a, i, j] = Ea / Ma
                            vol[a] += Ea
            for a in range(na):
                S[a, 0, i, j] = 0.0
                S[a, 1, i, j] = 0.0


def _field(value, shape, name, nan_to=0.0):
    a = np.broadcast_to(np.asarray(value, dtype=np.float64), shape).copy()
    if not np.all(np.isfinite(a) | np.isnan(a)) or np.any(a[np.isfinite(a)] < 0.0):
        raise ValueError(f"ErosionGrid: {name} must be finite and >= 0 (NaN = none)")
    return np.where(np.isnan(a), nan_to, a)


class ErosionGrid:
    """Erodible bed on ``grid`` (Terrain-like).

    depth: erodible depth (m, vertical), a number or an (ny, nx) array, NaN or
    0 = not erodible; growth_rate: E (1/m), number or array; porosity: n_b
    (-), number or array; densities: phase name ('solid', 'fluid') -> rho_a
    (kg/m^3), for the mass-weighted speed; law: ``physics.erosion`` law id."""

    def __init__(self, grid, depth, growth_rate, porosity, densities, law: int = EROSION_HUNGR,
                 kernel: int = WENDLAND_C2, max_radius_cells: float = MAX_RADIUS_CELLS):
        bad = [n for n in densities if n not in PHASE_ORDER]
        if bad or not densities:
            raise ValueError(f"ErosionGrid: phases {list(densities)}; allowed {list(PHASE_ORDER)}")
        self.names = [n for n in PHASE_ORDER if n in densities]
        self.rho = np.array([float(densities[n]) for n in self.names])
        self.kind = np.array([KIND_SOLID if n == "solid" else KIND_FLUID for n in self.names], dtype=np.int64)
        self.law = int(law)
        self.kernel = int(kernel)
        self.cap = float(max_radius_cells)
        self._fill = {k: (float(v) if np.ndim(v) == 0 else None)
                      for k, v in (("depth", depth), ("growth_rate", growth_rate), ("porosity", porosity))}
        self.eroded_volume = {n: 0.0 for n in self.names}  # cumulative, m^3
        self._buf = np.empty(buffer_size(self.cap))
        self._setup(grid, depth, growth_rate, porosity)

    def _setup(self, grid, depth, growth_rate, porosity):
        self.grid = grid
        shape = grid_params(grid)[3:]
        self.area = float(grid.dx) ** 2
        self.remaining = _field(depth, shape, "depth")
        self.erodible = self.remaining > 0.0
        self.eroded = np.zeros(shape)
        self.E = _field(growth_rate, shape, "growth_rate")
        self.n_b = _field(porosity, shape, "porosity")
        if np.any(self.n_b > 1.0):
            raise ValueError("ErosionGrid: porosity must lie in [0, 1]")
        self._S = np.zeros((len(self.names), 2) + shape)
        self._R = np.zeros((len(self.names),) + shape)

    def regrid(self, new_grid, row_offset: int, col_offset: int, depth=None, growth_rate=None, porosity=None):
        """The DTM window grew (old cell (0, 0) = new cell (row_offset, col_offset)).
        The old cells keep their state; the new ones get ``depth``,
        ``growth_rate``, ``porosity`` (numbers or arrays on the new grid), by
        default the constructor's numbers, or not erodible if those were arrays."""
        check_regrid(self.grid, new_grid, row_offset, col_offset)
        given = {"depth": depth, "growth_rate": growth_rate, "porosity": porosity}
        vals = {k: v if v is not None else (self._fill[k] if self._fill[k] is not None else 0.0)
                for k, v in given.items()}
        old = (self.remaining, self.erodible, self.eroded, self.E, self.n_b)
        self._setup(new_grid, vals["depth"], vals["growth_rate"], vals["porosity"])
        r0, c0 = row_offset, col_offset
        sl = (slice(r0, r0 + old[0].shape[0]), slice(c0, c0 + old[0].shape[1]))
        for new, o in zip((self.remaining, self.erodible, self.eroded, self.E, self.n_b), old):
            new[sl] = o

    @property
    def bed_volume_lost(self) -> float:
        """sum_c eroded_c dx^2 (m^3)."""
        return float(self.eroded.sum() * self.area)


def _arrays(ph, name):
    for k in ("V",) + tuple(k for k in VELOCITY_KEYS if k in ph):
        a = ph[k]
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64):
            raise TypeError(f"erode: phase {name!r} array {k!r} must be a float64 numpy array (updated in place)")
    return [np.ascontiguousarray(ph[k], dtype=np.float64) for k in ("x", "y", "l", "V", "speed")]


def erode(eg: ErosionGrid, phases: dict, dt: float) -> dict:
    """One erosion step of dt (s): updates each phase's ``V`` and velocity
    arrays (``vx``, ``vy``, and ``vz``, ``speed`` if present) in place and
    the bed state; returns the volume (m^3) entrained into each phase."""
    x0, y0, dx, ny, nx = grid_params(eg.grid)
    bbox = new_bbox(ny, nx)
    data = {}
    for a, name in enumerate(eg.names):
        ph = phases.get(name)
        if ph is None or len(ph["V"]) == 0:
            continue
        x, y, l, V, s = _arrays(ph, name)
        data[name] = (a, x, y, l)
        q = np.stack([V, V * s])
        off = np.zeros(2)
        splat_into(x, y, l, q, x0, y0, dx, eg.kernel, eg.cap, eg._S[a], off, bbox, eg._buf)
    extra = [n for n in phases if n not in eg.names and len(phases[n]["V"])]
    if extra:
        raise ValueError(f"erode: phases {extra} have no density in the ErosionGrid")
    vol = np.zeros(len(eg.names))
    if bbox[1] < bbox[0]:
        return {n: 0.0 for n in eg.names}
    _erode_cells(eg._S, eg.rho, eg.kind, eg.law, eg.E, eg.n_b, eg.remaining, eg.eroded, float(dt), eg.area,
                 bbox, eg._R, vol)
    for name, (a, x, y, l) in data.items():
        if vol[a] == 0.0:
            continue
        g = np.empty((1, x.size))
        gather_into(x, y, l, eg._R[a:a + 1], x0, y0, dx, eg.kernel, eg.cap, g)
        ph = phases[name]
        V_old = ph["V"].copy()
        ph["V"] += V_old * g[0]  # V + dV, dV = V sum_c w E_a / M_a
        ratio = V_old / ph["V"]
        for k in VELOCITY_KEYS:
            if k in ph:
                ph[k] *= ratio
    eg._R[:, bbox[0]:bbox[1] + 1, bbox[2]:bbox[3] + 1] = 0.0
    out = {n: float(vol[a]) for a, n in enumerate(eg.names)}
    for n, v in out.items():
        eg.eroded_volume[n] += v
    return out
