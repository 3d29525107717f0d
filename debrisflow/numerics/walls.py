"""Reflecting walls by mirror (ghost) particles.

Each real particle within ``reach`` of a wall gets a ghost mirrored across it,
with the same volume, height and smoothing length and the velocity's normal
component reversed. Ghosts take part in the height sums (so heights need no
boundary normalisation) and in the pressure forces (so the wall pushes back
with the hydrostatic force of the mirrored column). A particle that crosses a
wall during a step is put back at its mirror image with its normal velocity
zeroed (``enforce``), and counted.

1D walls are points x_w; 2D walls are segments (x0, y0, x1, y1), mirrored
across the segment's line for particles whose foot lies on the segment
(extended by ``reach``). With no walls nothing here runs.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _ghosts_1d(pos, n, walls, reach):
    cnt = 0
    for w in range(walls.shape[0]):
        for i in range(n):
            if abs(pos[i, 0] - walls[w]) < reach:
                cnt += 1
    gp = np.empty((cnt, 2))
    gn = np.zeros((cnt, 2))
    parent = np.empty(cnt, dtype=np.int64)
    k = 0
    for w in range(walls.shape[0]):
        xw = walls[w]
        for i in range(n):
            if abs(pos[i, 0] - xw) < reach:
                gp[k, 0] = 2.0 * xw - pos[i, 0]
                gp[k, 1] = pos[i, 1]
                gn[k, 0] = 1.0
                parent[k] = i
                k += 1
    return gp, gn, parent


@njit(cache=True)
def _seg_frame(seg):
    ax, ay, bx, by = seg[0], seg[1], seg[2], seg[3]
    tx, ty = bx - ax, by - ay
    L = math.sqrt(tx * tx + ty * ty)
    tx /= L
    ty /= L
    return ax, ay, tx, ty, L


@njit(cache=True)
def _ghosts_2d(pos, n, segs, reach):
    cnt = 0
    for s in range(segs.shape[0]):
        ax, ay, tx, ty, L = _seg_frame(segs[s])
        for i in range(n):
            rx, ry = pos[i, 0] - ax, pos[i, 1] - ay
            t = rx * tx + ry * ty
            dn = -rx * ty + ry * tx
            if abs(dn) < reach and t > -reach and t < L + reach:
                cnt += 1
    gp = np.empty((cnt, 2))
    gn = np.empty((cnt, 2))
    parent = np.empty(cnt, dtype=np.int64)
    k = 0
    for s in range(segs.shape[0]):
        ax, ay, tx, ty, L = _seg_frame(segs[s])
        nx, ny = -ty, tx
        for i in range(n):
            rx, ry = pos[i, 0] - ax, pos[i, 1] - ay
            t = rx * tx + ry * ty
            dn = rx * nx + ry * ny
            if abs(dn) < reach and t > -reach and t < L + reach:
                gp[k, 0] = pos[i, 0] - 2.0 * dn * nx
                gp[k, 1] = pos[i, 1] - 2.0 * dn * ny
                gn[k, 0] = nx
                gn[k, 1] = ny
                parent[k] = i
                k += 1
    return gp, gn, parent


def make_ghosts(pos, walls_1d, walls_2d, reach):
    """Ghost positions, wall normals and parent indices for the real particles."""
    n = pos.shape[0]
    if walls_1d.shape[0]:
        return _ghosts_1d(pos, n, walls_1d, reach)
    if walls_2d.shape[0]:
        return _ghosts_2d(pos, n, walls_2d, reach)
    return np.empty((0, 2)), np.empty((0, 2)), np.empty(0, dtype=np.int64)


def mirror_velocity(vel, normal, parent):
    """Ghost velocities: the parents' with the normal component reversed."""
    v = vel[parent]
    vn = (v * normal).sum(axis=1)
    return v - 2.0 * vn[:, None] * normal


@njit(cache=True)
def _enforce_1d(pos, vel, pos_old, walls):
    hits = 0
    for i in range(pos.shape[0]):
        for w in range(walls.shape[0]):
            xw = walls[w]
            if (pos_old[i, 0] - xw) * (pos[i, 0] - xw) < 0.0:
                pos[i, 0] = 2.0 * xw - pos[i, 0]
                vel[i, 0] = 0.0
                hits += 1
    return hits


@njit(cache=True)
def _enforce_2d(pos, vel, pos_old, segs):
    hits = 0
    for i in range(pos.shape[0]):
        for s in range(segs.shape[0]):
            ax, ay, tx, ty, L = _seg_frame(segs[s])
            nx, ny = -ty, tx
            d0 = (pos_old[i, 0] - ax) * nx + (pos_old[i, 1] - ay) * ny
            d1 = (pos[i, 0] - ax) * nx + (pos[i, 1] - ay) * ny
            if d0 * d1 < 0.0:
                f = d0 / (d0 - d1)
                cx = pos_old[i, 0] + f * (pos[i, 0] - pos_old[i, 0])
                cy = pos_old[i, 1] + f * (pos[i, 1] - pos_old[i, 1])
                t = (cx - ax) * tx + (cy - ay) * ty
                if 0.0 <= t <= L:
                    pos[i, 0] -= 2.0 * d1 * nx
                    pos[i, 1] -= 2.0 * d1 * ny
                    vn = vel[i, 0] * nx + vel[i, 1] * ny
                    vel[i, 0] -= vn * nx
                    vel[i, 1] -= vn * ny
                    hits += 1
    return hits


def enforce(pos, vel, pos_old, walls_1d, walls_2d):
    """Put back particles that crossed a wall this step; returns how many did."""
    if walls_1d.shape[0]:
        return _enforce_1d(pos, vel, pos_old, walls_1d)
    if walls_2d.shape[0]:
        return _enforce_2d(pos, vel, pos_old, walls_2d)
    return 0
