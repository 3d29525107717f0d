"""Particles -> grid: deposit particle quantities on the cells of a north-up
raster (a :class:`~debrisflow.terrain.Terrain` or anything with x0, y0, dx and
a shape), and the matching gather grid -> particles.

Cell (i, j) has its centre at x_c = x0 + j dx, y_c = y0 - i dx (m).

Weights. Particle p (position x_p, smoothing length l_p) reaches the cells
whose centres lie within the radius

    R_p = min(max(2 l_p, dx), R_cap dx),   R_cap = MAX_RADIUS_CELLS = 20,

(the cap keeps a stray, enormously smoothed particle from costing (2 R_cap)^2
cells; beyond it the footprint is truncated at 20 cells, i.e. spread less
than its kernel says, never lost). Its weight on cell c is the 2D kernel on
that support (Wendland C2 by default, ``numerics.kernels``), normalised per
particle over *all* reached centres, on the grid or not:

    w_pc = W(|x_c - x_p|, R_p / 2) / sum_c' W(|x_c' - x_p|, R_p / 2),
    sum_c w_pc = 1 (-).

As R_p >= dx, at least the nearest centre (at most dx / sqrt(2) away) is
always reached; only if the kernel sum still comes out 0 (a non-finite or
degenerate l) the particle falls back to bilinear (cloud-in-cell) weights on
its 4 nearest centres. Weights of cells off the grid are dropped and their
share of q_p reported as the off-grid sum, so

    sum_c Q_c + off = sum_p q_p          (to round-off),

with Q_c = sum_p q_p w_pc the deposited grid sum. The weights do not depend on
the extent of the grid, so a grown window gives the same values on the old
cells. A particle with a non-finite position goes entirely to the off-grid sum.

A vertical thickness is the deposited volume over the cell area,
h_c = sum_p V_p w_pc / dx^2 (m).

Cost: O(N x cells reached). The scatter (``splat_into``) is serial, so it is
race-free and bit-reproducible; the gather (``gather_into``) writes only its
own particle and runs in parallel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from debrisflow.numerics.kernels import WENDLAND_C2, kernel_w

MAX_RADIUS_CELLS = 20.0  # cap of the splat radius R_p, in cells (-)
DIM = 2  # the kernel is the 2D one (map plane)


def grid_params(grid):
    """(x0, y0, dx, ny, nx) of a Terrain-like grid (needs x0, y0, dx and
    ``shape`` or ``ny``/``nx``)."""
    if hasattr(grid, "shape"):
        ny, nx = grid.shape
    else:
        ny, nx = grid.ny, grid.nx
    return float(grid.x0), float(grid.y0), float(grid.dx), int(ny), int(nx)


def pad_grid(a, shape, r0, c0, fill):
    """``a`` (..., ny, nx) placed at (r0, c0) of a larger (..., shape) array filled with ``fill``."""
    out = np.full(a.shape[:-2] + tuple(shape), fill, dtype=a.dtype)
    out[..., r0:r0 + a.shape[-2], c0:c0 + a.shape[-1]] = a
    return out


def check_regrid(old, new, row_offset: int, col_offset: int):
    """Raise ValueError unless ``new`` contains ``old`` with old cell (0, 0) at
    new cell (row_offset, col_offset), same cell size."""
    ox0, oy0, odx, ony, onx = grid_params(old)
    nx0, ny0, ndx, nny, nnx = grid_params(new)
    tol = 1e-6 * odx
    if (abs(ndx - odx) > tol or row_offset < 0 or col_offset < 0 or row_offset + ony > nny
            or col_offset + onx > nnx or abs(nx0 + col_offset * ndx - ox0) > tol
            or abs(ny0 - row_offset * ndx - oy0) > tol):
        raise ValueError(f"regrid: the new grid ({nny} x {nnx} cells of {ndx} m at x0={nx0}, y0={ny0}) does not "
                         f"contain the old one ({ony} x {onx} cells of {odx} m at x0={ox0}, y0={oy0}) at offset "
                         f"(row {row_offset}, col {col_offset})")


def buffer_size(max_radius_cells=MAX_RADIUS_CELLS) -> int:
    """Length of the per-particle weight buffer ``splat_into`` needs."""
    side = 2 * int(math.ceil(max_radius_cells)) + 3
    return side * side


@njit(cache=True, inline="always")
def _radius(l, dx, cap):
    """R_p = min(max(2 l, dx), cap dx) (m); dx for a non-finite or non-positive l."""
    r = 2.0 * l
    if not (r > dx):  # also catches NaN
        r = dx
    if r > cap * dx:
        r = cap * dx
    return r


@njit(cache=True, inline="always")
def _box(xp, yp, R, x0, y0, dx, ny, nx):
    """Index box (i_lo, i_hi, j_lo, j_hi) of the centres within R, unclamped;
    ok = False when the box misses the grid entirely (or x_p is not finite)."""
    fx = (xp - x0) / dx
    fy = (y0 - yp) / dx
    rc = R / dx
    if not (fx + rc >= 0.0 and fx - rc <= nx - 1.0 and fy + rc >= 0.0 and fy - rc <= ny - 1.0):
        return False, 0, -1, 0, -1
    return True, int(math.ceil(fy - rc)), int(math.floor(fy + rc)), int(math.ceil(fx - rc)), int(math.floor(fx + rc))


@njit(cache=True, inline="always")
def _bilinear(xp, yp, x0, y0, dx):
    """(i, j, t_y, t_x) of the cloud-in-cell weights on cells (i..i+1, j..j+1)."""
    fx = (xp - x0) / dx
    fy = (y0 - yp) / dx
    j = int(math.floor(fx))
    i = int(math.floor(fy))
    return i, j, fy - i, fx - j


@njit(cache=True, fastmath={"reassoc", "contract"})
def splat_into(x, y, l, q, x0, y0, dx, kernel, cap, out, off, bbox, buf):
    """Add Q_kc = sum_p q_kp w_pc to ``out`` (nq, ny, nx) and the off-grid
    shares sum_p q_kp (1 - sum_{c on grid} w_pc) to ``off`` (nq).

    ``q`` is (nq, N); ``bbox`` (4 ints: i_min, i_max, j_min, j_max) is widened
    to hold every cell written; ``buf`` has ``buffer_size(cap)`` floats.
    Serial: the scatter never races. The weights are summed with
    reassociation (the loop vectorises) and scattered over the box's cells on
    the grid with one reciprocal: 1.37 -> 0.74 ms for 2,000 particles on a
    5 m grid (the max-value rasters splat every step: 6 % of a Ryggfonn
    step); the sums differ from the sequential order at round-off."""
    nq, ny, nx = out.shape
    side = 2 * int(math.ceil(cap)) + 3
    if buf.size < side * side:
        raise ValueError("splat_into: buf is smaller than buffer_size(cap)")
    for p in range(x.size):
        xp = x[p]
        yp = y[p]
        R = _radius(l[p], dx, cap)
        ok, ilo, ihi, jlo, jhi = _box(xp, yp, R, x0, y0, dx, ny, nx)
        if not ok:
            for k in range(nq):
                off[k] += q[k, p]
            continue
        hl = 0.5 * R
        nj = jhi - jlo + 1
        wsum = 0.0
        for i in range(ilo, ihi + 1):
            dy = y0 - i * dx - yp
            row = (i - ilo) * nj - jlo
            for j in range(jlo, jhi + 1):
                ddx = x0 + j * dx - xp
                # no test on the support: both kernels are exactly 0 from r = 2 hl = R on (the loop vectorises)
                w = kernel_w(kernel, DIM, math.sqrt(ddx * ddx + dy * dy), hl)
                buf[row + j] = w
                wsum += w
        woff = 0.0
        if wsum > 0.0:
            inv = 1.0 / wsum
            for i in range(max(ilo, 0), min(ihi, ny - 1) + 1):  # the box's cells on the grid
                row = (i - ilo) * nj - jlo
                for j in range(max(jlo, 0), min(jhi, nx - 1) + 1):
                    w = buf[row + j] * inv
                    for k in range(nq):
                        out[k, i, j] += q[k, p] * w
            if ilo < 0 or ihi >= ny or jlo < 0 or jhi >= nx:  # the box's cells off the grid
                for i in range(ilo, ihi + 1):
                    row = (i - ilo) * nj - jlo
                    for j in range(jlo, jhi + 1):
                        if not (0 <= i < ny and 0 <= j < nx):
                            woff += buf[row + j] * inv
        else:  # cloud-in-cell fallback
            i, j, ty, tx = _bilinear(xp, yp, x0, y0, dx)
            for di in range(2):
                for dj in range(2):
                    w = (ty if di else 1.0 - ty) * (tx if dj else 1.0 - tx)
                    ii = i + di
                    jj = j + dj
                    if 0 <= ii < ny and 0 <= jj < nx:
                        for k in range(nq):
                            out[k, ii, jj] += q[k, p] * w
                    else:
                        woff += w
            ilo, ihi, jlo, jhi = i, i + 1, j, j + 1
        if woff > 0.0:
            for k in range(nq):
                off[k] += q[k, p] * woff
        bbox[0] = min(bbox[0], max(ilo, 0))
        bbox[1] = max(bbox[1], min(ihi, ny - 1))
        bbox[2] = min(bbox[2], max(jlo, 0))
        bbox[3] = max(bbox[3], min(jhi, nx - 1))


@njit(cache=True, parallel=True)
def gather_into(x, y, l, field, x0, y0, dx, kernel, cap, out):
    """out[k, p] = sum_{c on grid} w_pc F_kc for ``field`` (nf, ny, nx), with
    the same weights as ``splat_into`` (off-grid cells contribute 0).
    Parallel over particles, each iteration writing only its own entries."""
    nf, ny, nx = field.shape
    for p in prange(x.size):
        xp = x[p]
        yp = y[p]
        R = _radius(l[p], dx, cap)
        for k in range(nf):
            out[k, p] = 0.0
        ok, ilo, ihi, jlo, jhi = _box(xp, yp, R, x0, y0, dx, ny, nx)
        if not ok:
            continue
        hl = 0.5 * R
        R2 = R * R
        wsum = 0.0
        for i in range(ilo, ihi + 1):
            dy = y0 - i * dx - yp
            for j in range(jlo, jhi + 1):
                ddx = x0 + j * dx - xp
                r2 = ddx * ddx + dy * dy
                if r2 < R2:
                    w = kernel_w(kernel, DIM, math.sqrt(r2), hl)
                    wsum += w
                    if w > 0.0 and 0 <= i < ny and 0 <= j < nx:
                        for k in range(nf):
                            out[k, p] += w * field[k, i, j]
        if wsum > 0.0:
            for k in range(nf):
                out[k, p] /= wsum
        else:
            i, j, ty, tx = _bilinear(xp, yp, x0, y0, dx)
            for di in range(2):
                for dj in range(2):
                    w = (ty if di else 1.0 - ty) * (tx if dj else 1.0 - tx)
                    ii = i + di
                    jj = j + dj
                    if 0 <= ii < ny and 0 <= jj < nx:
                        for k in range(nf):
                            out[k, p] += w * field[k, ii, jj]


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def new_bbox(ny, nx):
    """An empty bounding box (i_min, i_max, j_min, j_max) for ``splat_into``."""
    return np.array([ny, -1, nx, -1], dtype=np.int64)


def splat(grid, x, y, l, q, out=None, kernel=WENDLAND_C2, max_radius_cells=MAX_RADIUS_CELLS):
    """Deposit q_p (shape (N,) or (nq, N)) on the grid: returns (Q, off) with
    Q = sum_p q_p w_pc of shape (ny, nx) or (nq, ny, nx) (added to ``out`` if
    given) and off the part that fell off the grid (float or (nq,))."""
    x0, y0, dx, ny, nx = grid_params(grid)
    q = _f64(q)
    one = q.ndim == 1
    q2 = q.reshape(1, -1) if one else q
    if out is None:
        out = np.zeros((q2.shape[0], ny, nx))
    out3 = out.reshape(q2.shape[0], ny, nx)
    off = np.zeros(q2.shape[0])
    splat_into(_f64(x), _f64(y), _f64(l), q2, x0, y0, dx, kernel, float(max_radius_cells), out3, off,
               new_bbox(ny, nx), np.empty(buffer_size(max_radius_cells)))
    return (out3[0], float(off[0])) if one else (out3, off)


def gather(grid, x, y, l, field, kernel=WENDLAND_C2, max_radius_cells=MAX_RADIUS_CELLS):
    """f_p = sum_c w_pc F_c at the particles, for F of shape (ny, nx) or (nf, ny, nx)."""
    x0, y0, dx, ny, nx = grid_params(grid)
    field = _f64(field)
    one = field.ndim == 2
    f3 = field.reshape(1, ny, nx) if one else field
    x = _f64(x)
    out = np.empty((f3.shape[0], x.size))
    gather_into(x, _f64(y), _f64(l), f3, x0, y0, dx, kernel, float(max_radius_cells), out)
    return out[0] if one else out
