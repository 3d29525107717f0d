"""Particle splitting at stretched 2D fronts (after Vacondio et al. 2013).

An SPH particle's kernel is isotropic, l = eta sqrt(V/h). Where a 2D flow
stretches its particles along one direction only (a dam break in a channel, a
front running down a gully), the spacing along the flow outgrows the kernel and
the particles lose their neighbours there: the front stalls. A particle whose
plan area V/h exceeds ``area_ratio dx^2`` is therefore split into seven of a
seventh of its volume: one at its place and six on a hexagon of radius
a = sqrt(2 A / (7 sqrt 3)) (the hexagonal lattice of the daughters' area
A / 7), turned so that two daughters lie along the velocity. Daughters inherit
the velocity, so each phase's mass and momentum are exactly kept; their
smoothing lengths start at eta sqrt(V/7 / h) and Newton refines them.
"""

from __future__ import annotations

import math

import numpy as np

N_DAUGHTERS = 7
HEX = 2.0 / (7.0 * math.sqrt(3.0))  # a^2 / A


def split(pos, vel, V, h, l, l0, mask, eta):
    """Split the particles selected by ``mask``.

    Returns (pos, vel, V, l, l0, parent): the new arrays (kept particles first,
    in order, then the daughters) and, for every row, the index of the
    particle it came from (to carry other per-particle arrays along).
    """
    idx = np.nonzero(mask)[0]
    keep = np.nonzero(~mask)[0]
    if idx.size == 0:
        return pos, vel, V, l, l0, np.arange(V.size)
    A = V[idx] / h[idx]
    a = np.sqrt(HEX * A)
    th0 = np.arctan2(vel[idx, 1], vel[idx, 0])
    k = np.arange(6)
    th = th0[:, None] + k[None, :] * (math.pi / 3.0)
    ring = np.stack([pos[idx, 0, None] + a[:, None] * np.cos(th), pos[idx, 1, None] + a[:, None] * np.sin(th)], axis=-1)
    dpos = np.concatenate([pos[idx][:, None, :], ring], axis=1).reshape(-1, 2)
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
