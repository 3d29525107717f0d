"""Particle splitting at stretched fronts (after Vacondio et al. 2013).

In 1D a particle's length V/h grows freely with its kernel, but its mass
does not shrink: a thin front is a few heavy particles (the dry column's
leading one holds a 200th of the 10 m column), so a leading particle longer
than ``length_ratio dx`` (32) is split in two along the flow, as in 2D.

An SPH particle's kernel is isotropic, l = eta sqrt(V/h). Where a 2D flow
stretches its particles along one direction only (a dam break in a channel, a
front running down a slope or a gully), the spacing along the flow outgrows
the kernel: the particles lose their neighbours in that direction, sum only
their own column, coast, and the front stalls with no thin tip.

Rule. A particle of plan area A = V/h is split when A exceeds ``area_ratio
dx^2`` (dx the initial spacing), it leads (no neighbour of its support lies
ahead of it within 45 deg of its velocity) and it is stretched: its extent
along its velocity, s_par = A / s_perp, is at least ``STRETCH`` times its
spacing across the velocity, s_perp, the distance to the nearest neighbour
in the cone within 45 deg of the normal to the velocity (the next row of
particles; ``spacing_across``). s_par is clipped to [sqrt(A), MAX_ASPECT
sqrt(A)] (isotropic at least, at most 4:1, which keeps the daughters within
a quarter of their parent's support and carries the channel's front as far
as 16:1 does). Only the leading particles: one with a neighbour ahead is not
starved along the flow, and splitting the whole stretched body of a
spreading fan multiplied the particles 2-3x on the real DTMs for the same
travel angle, where the leading edge alone adds 0.2-17 %. A radially
spreading sheet (V6) grows its area isotropically and is not split. Nor are
particles thinner than ``min_height`` (1 cm) or whose daughters would land
off the DTM.

Split. The particle becomes two of half its volume at +-s_par / 4 along the
velocity (the centroids of the two halves of a segment of length s_par), with
its velocity, so each phase's mass, momentum, kinetic energy and centre of
mass are exactly kept (the pressure's energy changes with the summation
heights around the pair: +1.8e-4 of E(0) over 188 splits in a collapsing
column, tests/test_stability.py); their smoothing lengths start at
eta sqrt(V/2 / h) and Newton refines them. The rear daughter keeps its
parent's row, the front one is appended, so every particle keeps its index.
On a DTM the pair's potential energy is its parent's (to second order in the
bed's curvature), one daughter's rise being the other's fall: the energy
check (numerics/energy_line.py, ``shift``) moves their source heads with
them. Two daughters, not Vacondio's seven on a hexagon: the particle is short
of neighbours along one direction only, and refining across it adds particles
(and noise) where the kernel already resolves the flow
(benchmarks/results/channel_front_2d.md).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

N_DAUGHTERS = 2
STRETCH = 2.0  # s_par / s_perp at and above which a particle counts as stretched (-)
MAX_ASPECT = 2.0  # s_par <= MAX_ASPECT sqrt(A): at most 4:1 (-)


@nb.njit(cache=True)
def spacing_across(cand, pos, vel, offs, nbr):
    """For each particle index in ``cand``: the distance (m) to its nearest
    own-phase neighbour (CSR lists offs, nbr) within 45 deg of the normal to
    its velocity, measured along that normal; NaN where it has none or no
    velocity."""
    return _across_and_ahead(cand, pos, vel, offs, nbr)[0]


@nb.njit(cache=True)
def _across_and_ahead(cand, pos, vel, offs, nbr):
    """spacing_across, and whether a neighbour lies ahead within 45 deg of the velocity."""
    out = np.full(cand.size, np.nan)
    ahead = np.zeros(cand.size, dtype=np.bool_)
    for q in range(cand.size):
        i = cand[q]
        sp = math.hypot(vel[i, 0], vel[i, 1])
        if sp == 0.0:
            continue
        ex, ey = vel[i, 0] / sp, vel[i, 1] / sp
        best = np.inf
        for p in range(offs[i], offs[i + 1]):
            j = nbr[p]
            if j == i:
                continue
            rx, ry = pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]
            a = abs(rx * ex + ry * ey)
            b = abs(ry * ex - rx * ey)
            if b > a and 0.0 < b < best:
                best = b
            if a >= b and rx * ex + ry * ey > 0.0:
                ahead[q] = True
        if best < np.inf:
            out[q] = best
    return out, ahead


def stretched(cand, pos, vel, V, h, offs, nbr, dim=2):
    """(mask over ``cand``, s_par): which of the candidates lead and are
    stretched along their velocity (s_par >= STRETCH s_perp), and their
    extent along it (m). In 1D every moving leading candidate, its extent
    its length V/h."""
    A = V[cand] / h[cand]
    perp, ahead = _across_and_ahead(cand, pos, vel, offs, nbr)
    if dim == 1:
        return ~ahead & (vel[cand, 0] != 0.0), A
    root = np.sqrt(A)
    known = np.isfinite(perp) & ~ahead
    s_par = np.where(known, A / np.where(known, perp, 1.0), root)
    s_par = np.clip(s_par, root, MAX_ASPECT * root)
    return known & (s_par >= STRETCH * np.where(known, perp, np.inf)), s_par


def offsets(vel, idx, s_par):
    """The front daughters' offsets from their parents (N x 2, m): s_par / 4
    along the velocity (along x where it is zero); the rear ones' are minus."""
    sp = np.hypot(vel[idx, 0], vel[idx, 1])
    e = vel[idx, :2] / np.where(sp > 0.0, sp, 1.0)[:, None]
    e[sp == 0.0] = (1.0, 0.0)
    return 0.25 * np.asarray(s_par, dtype=float)[:, None] * e


def split(pos, vel, V, h, l, l0, idx, s_par, eta, dim=2):
    """Split the particles ``idx`` (extent ``s_par`` along their velocity).

    Returns (pos, vel, V, l, l0, parent): the new arrays and, for every row,
    the index of the particle it came from (to carry other per-particle
    arrays along). Every particle keeps its row: a split one's rear daughter
    takes it, its front daughter is appended (in the order of ``idx``).
    """
    idx = np.asarray(idx, dtype=np.int64)
    n = V.size
    if idx.size == 0:
        return pos, vel, V, l, l0, np.arange(n)
    d = offsets(vel, idx, s_par)
    parent = np.concatenate([np.arange(n), idx])
    P = np.ascontiguousarray(pos[parent])
    P[idx] -= d
    P[n:] += d
    Vn = V[parent]
    Vn[idx] = Vn[n:] = V[idx] / N_DAUGHTERS
    ln = l[parent]
    ln[idx] = ln[n:] = eta * (V[idx] / N_DAUGHTERS / h[idx]) ** (1.0 / dim)
    l0n = l0[parent]
    l0n[idx] = l0n[n:] = l0[idx] / N_DAUGHTERS ** (1.0 / dim)
    return P, np.ascontiguousarray(vel[parent]), Vn, ln, l0n, parent
