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
    gm = np.zeros((cnt, 2, 2))
    parent = np.empty(cnt, dtype=np.int64)
    k = 0
    for w in range(walls.shape[0]):
        xw = walls[w]
        for i in range(n):
            if abs(pos[i, 0] - xw) < reach:
                gp[k, 0] = 2.0 * xw - pos[i, 0]
                gp[k, 1] = pos[i, 1]
                gm[k, 0, 0] = -1.0
                gm[k, 1, 1] = 1.0
                parent[k] = i
                k += 1
    return gp, gm, parent


@njit(cache=True)
def _seg_frame(seg):
    ax, ay, bx, by = seg[0], seg[1], seg[2], seg[3]
    tx, ty = bx - ax, by - ay
    L = math.sqrt(tx * tx + ty * ty)
    tx /= L
    ty /= L
    return ax, ay, tx, ty, L


@njit(cache=True, inline="always")
def _near(seg, x, y, reach):
    """(near, signed normal distance, nx, ny) of a point and a segment's line."""
    ax, ay, tx, ty, L = _seg_frame(seg)
    nx, ny = -ty, tx
    rx, ry = x - ax, y - ay
    t = rx * tx + ry * ty
    dn = rx * nx + ry * ny
    return abs(dn) < reach and t > -reach and t < L + reach, dn, nx, ny


@njit(cache=True)
def _ghosts_2d(pos, n, segs, corners, reach):
    """Mirror ghosts across each segment, and at each corner (two consecutive
    segments of a polyline) the double mirror, so that a particle in a corner
    sees its full neighbourhood (exact for right angles)."""
    cnt = 0
    for s in range(segs.shape[0]):
        for i in range(n):
            if _near(segs[s], pos[i, 0], pos[i, 1], reach)[0]:
                cnt += 1
    for c in range(corners.shape[0]):
        for i in range(n):
            if _near(segs[corners[c, 0]], pos[i, 0], pos[i, 1], reach)[0] and \
                    _near(segs[corners[c, 1]], pos[i, 0], pos[i, 1], reach)[0]:
                cnt += 1
    gp = np.empty((cnt, 2))
    gm = np.empty((cnt, 2, 2))
    parent = np.empty(cnt, dtype=np.int64)
    k = 0
    for s in range(segs.shape[0]):
        for i in range(n):
            near, dn, nx, ny = _near(segs[s], pos[i, 0], pos[i, 1], reach)
            if near:
                gp[k, 0] = pos[i, 0] - 2.0 * dn * nx
                gp[k, 1] = pos[i, 1] - 2.0 * dn * ny
                gm[k, 0, 0] = 1.0 - 2.0 * nx * nx
                gm[k, 0, 1] = -2.0 * nx * ny
                gm[k, 1, 0] = -2.0 * nx * ny
                gm[k, 1, 1] = 1.0 - 2.0 * ny * ny
                parent[k] = i
                k += 1
    for c in range(corners.shape[0]):
        sa = segs[corners[c, 0]]
        sb = segs[corners[c, 1]]
        for i in range(n):
            na, da, ax_, ay_ = _near(sa, pos[i, 0], pos[i, 1], reach)
            nb, db, bx_, by_ = _near(sb, pos[i, 0], pos[i, 1], reach)
            if na and nb:
                # reflect across a, then the image across b
                x1 = pos[i, 0] - 2.0 * da * ax_
                y1 = pos[i, 1] - 2.0 * da * ay_
                ok, d2, bx2, by2 = _near(sb, x1, y1, 1e300)
                gp[k, 0] = x1 - 2.0 * d2 * bx2
                gp[k, 1] = y1 - 2.0 * d2 * by2
                m00 = 1.0 - 2.0 * ax_ * ax_
                m01 = -2.0 * ax_ * ay_
                m11 = 1.0 - 2.0 * ay_ * ay_
                r00 = 1.0 - 2.0 * bx_ * bx_
                r01 = -2.0 * bx_ * by_
                r11 = 1.0 - 2.0 * by_ * by_
                gm[k, 0, 0] = r00 * m00 + r01 * m01
                gm[k, 0, 1] = r00 * m01 + r01 * m11
                gm[k, 1, 0] = r01 * m00 + r11 * m01
                gm[k, 1, 1] = r01 * m01 + r11 * m11
                parent[k] = i
                k += 1
    return gp, gm, parent


def make_ghosts(pos, walls_1d, walls_2d, corners, reach):
    """Ghost positions, velocity maps (K x 2 x 2) and parent indices."""
    n = pos.shape[0]
    if walls_1d.shape[0]:
        return _ghosts_1d(pos, n, walls_1d, reach)
    if walls_2d.shape[0]:
        return _ghosts_2d(pos, n, walls_2d, corners, reach)
    return np.empty((0, 2)), np.empty((0, 2, 2)), np.empty(0, dtype=np.int64)


def mirror_velocity(vel, maps, parent):
    """Ghost velocities: each parent's velocity mapped by its ghost's reflection."""
    return np.einsum("kij,kj->ki", maps, vel[parent])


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
