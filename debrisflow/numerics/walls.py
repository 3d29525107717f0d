"""Reflecting walls by mirror (ghost) particles.

Each real particle within ``reach`` of a wall gets a ghost mirrored across it,
with the same volume, height and smoothing length and the velocity's normal
component reversed. Ghosts take part in the height sums (so heights need no
boundary normalisation) and in the pressure forces (so the wall pushes back
with the hydrostatic force of the mirrored column). A particle that crosses a
wall during a step is put back at its mirror image with its normal velocity
zeroed (``enforce``), and counted; the path is reflected across every wall it
meets in turn (corners), so a particle never ends a step outside.

1D walls are points x_w; 2D walls are segments (x0, y0, x1, y1), mirrored
across the segment's line for particles whose foot lies on the segment
(half-open, so a straight wall split into collinear segments mirrors each
particle once), with double mirrors at right-angled (or sharper) corners
(``corners``: pairs of segments sharing a vertex). Known limits: a wall is
two-sided and not a line of sight, so a thin wall with flow on both sides
couples the two sides through it; non-right corners are approximate. With no
walls nothing here runs.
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
    """(near, signed normal distance, nx, ny) of a point and a segment.

    Near: within ``reach`` of the segment's line with the foot on the segment,
    half-open (0 <= t < L), so that at a vertex joining two collinear (or
    nearly collinear) segments a particle gets one mirror image, not two."""
    ax, ay, tx, ty, L = _seg_frame(seg)
    nx, ny = -ty, tx
    rx, ry = x - ax, y - ay
    t = rx * tx + ry * ty
    dn = rx * nx + ry * ny
    return abs(dn) < reach and t >= 0.0 and t < L, dn, nx, ny


@njit(cache=True, inline="always")
def _joint(sa, sb):
    """Shared vertex (vx, vy) of two segments (their closest pair of ends) and
    the unit directions (ux, uy), (wx, wy) from it along a and along b."""
    best = 1e300
    ia = 0
    ib = 0
    for p in range(2):
        for q in range(2):
            d = (sa[2 * p] - sb[2 * q]) ** 2 + (sa[2 * p + 1] - sb[2 * q + 1]) ** 2
            if d < best:
                best = d
                ia = p
                ib = q
    vx, vy = sa[2 * ia], sa[2 * ia + 1]
    ux, uy = sa[2 - 2 * ia] - vx, sa[3 - 2 * ia] - vy
    wx, wy = sb[2 - 2 * ib] - vx, sb[3 - 2 * ib] - vy
    lu = math.sqrt(ux * ux + uy * uy)
    lw = math.sqrt(wx * wx + wy * wy)
    return vx, vy, ux / lu, uy / lu, wx / lw, wy / lw


RIGHT_ANGLE_TOL = 1e-9  # cos of the largest corner angle that gets a double mirror (90 deg, with round-off)


@njit(cache=True, inline="always")
def _corner_image(sa, sb, x, y, reach):
    """Double mirror of (x, y), across segment a's line and then b's: (ok, gx,
    gy, m00, m01, m10, m11) with m the velocity map (reflection b times a).

    ok only if the point is near both segments and lies strictly inside the
    wedge they form, and that wedge is at most a right angle: then the image
    (a rotation by twice the angle) falls outside the flow and overlaps
    neither single mirror, exact at 90 deg. Obtuse and collinear joints get
    none (there the image would fall back into the flow, for collinear
    segments onto the particle itself)."""
    na, da, ax_, ay_ = _near(sa, x, y, reach)
    nb, db, bx_, by_ = _near(sb, x, y, reach)
    if not (na and nb):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    vx, vy, ux, uy, wx, wy = _joint(sa, sb)
    if ux * wx + uy * wy < -RIGHT_ANGLE_TOL:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    px, py = x - vx, y - vy
    cuw = ux * wy - uy * wx
    if not ((ux * py - uy * px) * cuw > 0.0 and (wx * py - wy * px) * cuw < 0.0):
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    x1 = x - 2.0 * da * ax_
    y1 = y - 2.0 * da * ay_
    d2 = _near(sb, x1, y1, 1e300)[1]
    gx = x1 - 2.0 * d2 * bx_
    gy = y1 - 2.0 * d2 * by_
    m00 = 1.0 - 2.0 * ax_ * ax_
    m01 = -2.0 * ax_ * ay_
    m11 = 1.0 - 2.0 * ay_ * ay_
    r00 = 1.0 - 2.0 * bx_ * bx_
    r01 = -2.0 * bx_ * by_
    r11 = 1.0 - 2.0 * by_ * by_
    return (True, gx, gy, r00 * m00 + r01 * m01, r00 * m01 + r01 * m11,
            r01 * m00 + r11 * m01, r01 * m01 + r11 * m11)


@njit(cache=True)
def _live_segments(segs, pos_a, pos_b, n, reach):
    """Which segments, their bounding boxes widened by ``reach``, meet the
    bounding box of the first n points of pos_a and pos_b: no point (nor
    path from a point of pos_a to one of pos_b) comes within reach of the
    others."""
    live = np.zeros(segs.shape[0], dtype=np.bool_)
    if n == 0:
        return live
    px0 = min(pos_a[:n, 0].min(), pos_b[:n, 0].min())
    px1 = max(pos_a[:n, 0].max(), pos_b[:n, 0].max())
    py0 = min(pos_a[:n, 1].min(), pos_b[:n, 1].min())
    py1 = max(pos_a[:n, 1].max(), pos_b[:n, 1].max())
    for s in range(segs.shape[0]):
        sx0, sx1 = min(segs[s, 0], segs[s, 2]) - reach, max(segs[s, 0], segs[s, 2]) + reach
        sy0, sy1 = min(segs[s, 1], segs[s, 3]) - reach, max(segs[s, 1], segs[s, 3]) + reach
        live[s] = sx0 <= px1 and px0 <= sx1 and sy0 <= py1 and py0 <= sy1
    return live


@njit(cache=True)
def _ghosts_2d(pos, n, segs, corners, reach):
    """Mirror ghosts across each segment, and at each corner (two consecutive
    segments of a polyline) the double mirror, so that a particle in a corner
    sees its full neighbourhood (exact for right angles).

    A segment whose bounding box, widened by ``reach``, misses the particles'
    bounding box has no particle near it and is not scanned (nor are its
    corners): walls the flow has not reached cost O(segments), not
    O(particles x segments), per evaluation."""
    live = _live_segments(segs, pos, pos, n, reach)
    cnt = 0
    for s in range(segs.shape[0]):
        if not live[s]:
            continue
        for i in range(n):
            if _near(segs[s], pos[i, 0], pos[i, 1], reach)[0]:
                cnt += 1
    for c in range(corners.shape[0]):
        if not (live[corners[c, 0]] and live[corners[c, 1]]):
            continue
        for i in range(n):
            if _corner_image(segs[corners[c, 0]], segs[corners[c, 1]], pos[i, 0], pos[i, 1], reach)[0]:
                cnt += 1
    gp = np.empty((cnt, 2))
    gm = np.empty((cnt, 2, 2))
    parent = np.empty(cnt, dtype=np.int64)
    k = 0
    for s in range(segs.shape[0]):
        if not live[s]:
            continue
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
        if not (live[corners[c, 0]] and live[corners[c, 1]]):
            continue
        sa = segs[corners[c, 0]]
        sb = segs[corners[c, 1]]
        for i in range(n):
            ok, gx, gy, m00, m01, m10, m11 = _corner_image(sa, sb, pos[i, 0], pos[i, 1], reach)
            if ok:
                gp[k, 0] = gx
                gp[k, 1] = gy
                gm[k, 0, 0] = m00
                gm[k, 0, 1] = m01
                gm[k, 1, 0] = m10
                gm[k, 1, 1] = m11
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


MAX_BOUNCES = 16  # reflections of one particle's path in one step before it is simply put back
FOOT_TOL = 1e-9  # relative tolerance of the foot test (fraction of the segment length)
PUSH_IN = 1e-12  # relative distance (of the wall's size) by which a particle landing on a wall is kept inside


@njit(cache=True)
def _enforce_1d(pos, vel, pos_old, walls):
    """Reflect the path x_old -> x across every wall point it crosses, nearest first.

    A path ending exactly on a wall counts as crossing and is kept a hair on its
    own side, so that no particle starts a step on a wall (where its side would
    be unknown). After MAX_BOUNCES reflections the particle is put back at x_old."""
    hits = 0
    for i in range(pos.shape[0]):
        sx = pos_old[i, 0]
        ex = pos[i, 0]
        last = -1
        done = False
        for _b in range(MAX_BOUNCES):
            best = -1
            bestf = 2.0
            for w in range(walls.shape[0]):
                if w == last:
                    continue
                d0 = sx - walls[w]
                d1 = ex - walls[w]
                if d0 != 0.0 and d0 * d1 <= 0.0:
                    f = d0 / (d0 - d1)
                    if f < bestf:
                        bestf = f
                        best = w
            if best < 0:
                done = True
                break
            xw = walls[best]
            side = 1.0 if sx > xw else -1.0
            ex = 2.0 * xw - ex
            if (ex - xw) * side <= 0.0:
                ex = xw + side * PUSH_IN * max(1.0, abs(xw))
            vel[i, 0] = 0.0
            hits += 1
            sx = xw
            last = best
        if not done:
            ex = pos_old[i, 0]
            vel[i, 0] = 0.0
        pos[i, 0] = ex
    return hits


@njit(cache=True)
def _first_crossing(segs, sx, sy, ex, ey, skip):
    """(segment, f) of the earliest crossing of the path (sx, sy) -> (ex, ey),
    f in [0, 1] along it, or (-1, 2) if none; segment ``skip`` is ignored.

    A crossing is a change of side (or an end exactly on the line) whose point
    lies on the segment, up to FOOT_TOL of its length beyond either end."""
    best = -1
    bestf = 2.0
    for s in range(segs.shape[0]):
        if s == skip:
            continue
        ax, ay, tx, ty, L = _seg_frame(segs[s])
        nx, ny = -ty, tx
        d0 = (sx - ax) * nx + (sy - ay) * ny
        d1 = (ex - ax) * nx + (ey - ay) * ny
        if d0 != 0.0 and d0 * d1 <= 0.0:
            f = d0 / (d0 - d1)
            if f < bestf:
                cx = sx + f * (ex - sx)
                cy = sy + f * (ey - sy)
                t = (cx - ax) * tx + (cy - ay) * ty
                if -FOOT_TOL * L <= t <= L * (1.0 + FOOT_TOL):
                    bestf = f
                    best = s
    return best, bestf


@njit(cache=True)
def _enforce_2d(pos, vel, pos_old, segs):
    """Reflect the path x_old -> x across the segments it crosses, in the order it
    meets them (a ray bouncing off mirrors), zeroing the normal velocity at each.

    The earliest crossing along the path is taken first and the rest of the
    path, reflected, is tested again (the segment just hit excluded), so a
    particle that leaves a corner through the quadrant outside both walls
    (where the later line crossing lies beyond its segment's end) is reflected
    across both. A path ending exactly on a wall is kept a hair on its own
    side. Finally the chord x_old -> x must cross no segment; if it does (a
    path through a vertex lost to rounding, or more than MAX_BOUNCES
    reflections) the particle is put back at x_old with zero velocity. So a
    particle that starts a step inside never ends it outside."""
    hits = 0
    for i in range(pos.shape[0]):
        sx = pos_old[i, 0]
        sy = pos_old[i, 1]
        ex = pos[i, 0]
        ey = pos[i, 1]
        last = -1
        for _b in range(MAX_BOUNCES):
            best, f = _first_crossing(segs, sx, sy, ex, ey, last)
            if best < 0:
                break
            ax, ay, tx, ty, L = _seg_frame(segs[best])
            nx, ny = -ty, tx
            d0 = (sx - ax) * nx + (sy - ay) * ny
            d1 = (ex - ax) * nx + (ey - ay) * ny
            side = 1.0 if d0 > 0.0 else -1.0
            cx = sx + f * (ex - sx)
            cy = sy + f * (ey - sy)
            ex -= 2.0 * d1 * nx
            ey -= 2.0 * d1 * ny
            dn = (ex - ax) * nx + (ey - ay) * ny
            if dn * side <= 0.0:
                eps = PUSH_IN * max(L, abs(ax), abs(ay))
                ex += (side * eps - dn) * nx
                ey += (side * eps - dn) * ny
            vn = vel[i, 0] * nx + vel[i, 1] * ny
            vel[i, 0] -= vn * nx
            vel[i, 1] -= vn * ny
            hits += 1
            sx = cx
            sy = cy
            last = best
        if last >= 0:
            if _first_crossing(segs, pos_old[i, 0], pos_old[i, 1], ex, ey, -1)[0] >= 0:
                ex = pos_old[i, 0]
                ey = pos_old[i, 1]
                vel[i, 0] = 0.0
                vel[i, 1] = 0.0
            pos[i, 0] = ex
            pos[i, 1] = ey
    return hits


@njit(cache=True)
def first_leak(pos, pos_old, walls_1d, walls_2d):
    """(particle, wall) of the first particle whose step x_old -> x crosses a
    wall (a point in 1D, a segment in 2D), or (-1, -1): the run-time check,
    after :func:`enforce`, that no particle left through a wall. In 2D only
    the segments the particles' paths can reach are tested (_live_segments)."""
    n = pos.shape[0]
    for i in range(n):
        for w in range(walls_1d.shape[0]):
            if (pos_old[i, 0] - walls_1d[w]) * (pos[i, 0] - walls_1d[w]) < 0.0:
                return i, w
    if walls_2d.shape[0] == 0:
        return -1, -1
    lmax = 0.0  # a crossing's foot may lie FOOT_TOL * L beyond a segment's end
    for w in range(walls_2d.shape[0]):
        lmax = max(lmax, math.hypot(walls_2d[w, 2] - walls_2d[w, 0], walls_2d[w, 3] - walls_2d[w, 1]))
    idx = np.nonzero(_live_segments(walls_2d, pos, pos_old, n, 2.0 * FOOT_TOL * lmax))[0]
    if idx.size == 0:
        return -1, -1
    near = np.empty((idx.size, 4))
    for t in range(idx.size):
        near[t, :] = walls_2d[idx[t], :]
    for i in range(n):
        s, _f = _first_crossing(near, pos_old[i, 0], pos_old[i, 1], pos[i, 0], pos[i, 1], -1)
        if s >= 0:
            return i, idx[s]
    return -1, -1


def enforce(pos, vel, pos_old, walls_1d, walls_2d):
    """Put back particles that crossed a wall this step; returns how many did."""
    if walls_1d.shape[0]:
        return _enforce_1d(pos, vel, pos_old, walls_1d)
    if walls_2d.shape[0]:
        return _enforce_2d(pos, vel, pos_old, walls_2d)
    return 0
