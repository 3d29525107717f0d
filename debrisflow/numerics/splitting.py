"""Particle splitting at stretched 2D fronts (after Vacondio et al. 2013).

An SPH particle's kernel is isotropic, l = eta sqrt(V/h). Where a 2D flow
stretches its particles along one direction only (a dam break in a channel, a
front running down a slope or a gully), the spacing along the flow outgrows
the kernel: the particles lose their neighbours in that direction, sum only
their own column, coast, and the front stalls with no thin tip.

Rule. A particle of plan area A = V/h is split when A exceeds ``area_ratio
dx^2`` (dx the initial spacing) and it is stretched: its extent along its
velocity, s_par = A / s_perp, is at least ``STRETCH`` times its spacing across
the velocity, s_perp. s_perp is the distance to the nearest neighbour in the
cone within 45 deg of the normal to the velocity (the next row of particles;
``spacing_across``), and s_par is clipped to [sqrt(A), MAX_ASPECT sqrt(A)]
(isotropic at least, at most 4:1, which keeps the daughters within a
quarter of their parent's support and carries the channel's front as far as
16:1 does). A radially spreading sheet (V6) grows its
area isotropically and is not split.

Split. The particle becomes two of half its volume at +-s_par / 4 along the
velocity (the centroids of the two halves of a segment of length s_par), with
its velocity, so each phase's mass, momentum and centre of mass are exactly
kept; their smoothing lengths start at eta sqrt(V/2 / h) and Newton refines
them. On a DTM the pair's potential energy is its parent's (to second order in
the bed's curvature), one daughter's rise being the other's fall: the energy
check (numerics/energy_line.py, ``shift``) moves their source heads with them. Two daughters, not Vacondio's seven on a hexagon: the particle is short
of neighbours along one direction only, and refining across it adds particles
(and noise) where the kernel already resolves the flow
(benchmarks/results/channel_front_2d.md compares them).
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
    out = np.full(cand.size, np.nan)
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
        if best < np.inf:
            out[q] = best
    return out


def stretched(cand, pos, vel, V, h, offs, nbr):
    """(mask over ``cand``, s_par): which of the candidates are stretched along
    their velocity (s_par >= STRETCH s_perp) and their extent along it (m)."""
    A = V[cand] / h[cand]
    root = np.sqrt(A)
    perp = spacing_across(cand, pos, vel, offs, nbr)
    known = np.isfinite(perp)
    s_par = np.where(known, A / np.where(known, perp, 1.0), root)
    s_par = np.clip(s_par, root, MAX_ASPECT * root)
    return known & (s_par >= STRETCH * np.where(known, perp, np.inf)), s_par


def split(pos, vel, V, h, l, l0, idx, s_par, eta):
    """Split the particles ``idx`` (extent ``s_par`` along their velocity).

    Returns (pos, vel, V, l, l0, parent): the new arrays (kept particles first,
    in order, then the daughters, two per split particle) and, for every row,
    the index of the particle it came from (to carry other per-particle arrays
    along).
    """
    idx = np.asarray(idx, dtype=np.int64)
    if idx.size == 0:
        return pos, vel, V, l, l0, np.arange(V.size)
    keep = np.setdiff1d(np.arange(V.size), idx)
    sp = np.hypot(vel[idx, 0], vel[idx, 1])
    e = vel[idx, :2] / np.where(sp > 0.0, sp, 1.0)[:, None]
    e[sp == 0.0] = (1.0, 0.0)
    d = 0.25 * np.asarray(s_par, dtype=float)[:, None] * e
    dpos = np.stack([pos[idx] - d, pos[idx] + d], axis=1).reshape(-1, 2)
    parent = np.concatenate([keep, np.repeat(idx, N_DAUGHTERS)])
    Vd = np.repeat(V[idx] / N_DAUGHTERS, N_DAUGHTERS)
    ld = np.repeat(eta * np.sqrt(V[idx] / N_DAUGHTERS / h[idx]), N_DAUGHTERS)
    l0d = np.repeat(l0[idx] / math.sqrt(N_DAUGHTERS), N_DAUGHTERS)
    return (np.ascontiguousarray(np.vstack([pos[keep], dpos])),
            np.ascontiguousarray(vel[parent]),
            np.concatenate([V[keep], Vd]),
            np.concatenate([l[keep], ld]),
            np.concatenate([l0[keep], l0d]),
            parent)
