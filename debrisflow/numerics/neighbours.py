"""Multi-level cell-list neighbour search, linear in the number of particles.

Smoothing lengths vary strongly (a thin front has l many times its initial
value), so one cell size fitted to the largest support would make every
particle of the bulk scan far too many candidates. Instead each source
particle j, with search radius rad_j (its kernel support with a margin), goes
to the level k whose cells (side c 2^k) are the smallest that hold rad_j / SUB;
a counting sort bins all levels at once. A query point i with radius rad_i
scans, on every level, the cells within max(SUB, ceil(rad_i / c_k)) of its
own (SUB = 2: 25 cells of half the radius cover 6.25 rad^2 where 9 cells of
the radius cover 9 rad^2, for a disc of pi rad^2; 15 % faster on a lattice), and
keeps j when |x_i - x_j| < max(rad_i, rad_j): the pair interacts if either
support reaches the other, which is what the symmetric SPH sums need.

Each j lives on exactly one level, so the result has no duplicates. The result
is a compressed neighbour list (CSR): for query i its neighbours are
``nbr[offs[i]:offs[i+1]]`` (the query point itself included when both sets are
the same). Positions are N x 2 arrays; a 1D case has y = 0 and one row of cells.
"""

import math

import numba
import numpy as np
from numba import njit, prange

MAX_LEVELS = 12
SUB = 2  # cells per search radius: a source j sits on the level whose cells hold rad_j / SUB


class Grid:
    """Binning of one source set on a level hierarchy sharing one origin."""

    __slots__ = ("x0", "y0", "cell", "nx", "ny", "base", "start", "order", "rad", "xyr")

    def __init__(self, x0, y0, cell, nx, ny, base, start, order, rad, xyr):
        self.x0, self.y0, self.cell = x0, y0, cell
        self.nx, self.ny, self.base = nx, ny, base
        self.start, self.order, self.rad = start, order, rad
        self.xyr = xyr  # x, y, rad of the sources in cell order (the scans read them contiguously)


BASE_QUANTILES = np.array([0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0])
COST_SAMPLE = 1024


def _base_cell(rad, dim):
    """Base cell side: rad_q (1 + 1e-6) / SUB for the quantile q of the radii
    that minimises the candidates a scan visits. A query i visits, on each
    level k, (2 max(SUB, ceil(rad_i / c_k)) + 1)^d cells of side c_k holding
    that level's share of the sources. With the median radius as the base
    (the rule until 2026-12-16) every particle a hair above the median went
    to level 1, and in a bulk of nearly equal radii that is half of them:
    2.5 times the candidates of one level. Evaluated on a strided sample of
    at most COST_SAMPLE radii (compiled: it runs at every list build)."""
    return _base_cell_jit(np.ascontiguousarray(rad[:: max(1, rad.size // COST_SAMPLE)]), dim, BASE_QUANTILES)


@njit(cache=True)
def _base_cell_jit(sample, dim, quantiles):
    r = np.sort(sample)
    n = r.size
    best = np.inf
    cell = 0.0
    share = np.zeros(MAX_LEVELS)
    for q in quantiles:
        c0 = r[min(int(q * (n - 1) + 0.5), n - 1)] * (1.0 + 1e-6) / SUB
        share[:] = 0.0
        for t in range(n):  # the binning of _bin: the smallest level whose cells hold rad / SUB
            k = 0
            ck = c0
            while r[t] > SUB * ck and k < MAX_LEVELS - 1:
                k += 1
                ck *= 2.0
            share[k] += 1.0 / n
        cost = 0.0
        for k in range(MAX_LEVELS):
            if share[k] == 0.0:
                continue
            ck = c0 * 2.0**k
            area = 0.0
            for t in range(n):
                side = (2.0 * max(SUB, math.ceil(r[t] / ck)) + 1.0) * ck
                area += side if dim == 1 else side * side
            cost += share[k] * area / n
        if cost < best:
            best = cost
            cell = c0
    return cell


def grid_frame(pos_list, rad_list, max_cells=4_000_000):
    """Common origin, base cell and level sizes for several point sets.

    The base cell is chosen by :func:`_base_cell` so that the bulk sits on
    level 0. Where the points spread over so large an area that level 0
    would need more than ``max_cells`` cells (a few particles far from the
    rest), the base cell grows until it fits: the search stays exact (a scan
    covers max(SUB, ceil(rad / cell)) cells, so larger cells only bring more
    candidates), it is slower, and it never fails or exhausts memory."""
    allr = np.concatenate([r for r in rad_list if r.size]) if any(r.size for r in rad_list) else np.ones(1)
    flat = all(p.shape[0] == 0 or not p[:, 1].any() for p in pos_list)  # 1D: y = 0, one row of cells
    xs = [p[:, 0] for p in pos_list if p.shape[0]]
    ys = [p[:, 1] for p in pos_list if p.shape[0]]
    cell = _base_cell(allr, 1 if flat else 2)
    if not xs:
        return 0.0, 0.0, cell, np.ones(1, np.int64), np.ones(1, np.int64)
    span_x = max(float(x.max()) for x in xs) - min(float(x.min()) for x in xs)
    span_y = max(float(y.max()) for y in ys) - min(float(y.min()) for y in ys)

    def level0_cells(c):  # nx * ny of level 0 below (the frame reaches one cell beyond the points)
        return (math.floor((span_x + c) / c) + 2) * (math.floor((span_y + c) / c) + 2)

    if level0_cells(cell) > max_cells:
        cell = max(cell, math.sqrt((span_x + cell) * (span_y + cell) / max_cells), 3.0 * (span_x + cell) / max_cells)
        while level0_cells(cell) > max_cells:
            cell *= 1.25
    rmax = float(allr.max()) / SUB
    nlev = 1
    while cell * 2 ** (nlev - 1) < rmax and nlev < MAX_LEVELS:
        nlev += 1
    if cell * 2 ** (nlev - 1) < rmax:
        cell = rmax / 2 ** (nlev - 1)
    x0 = min(float(x.min()) for x in xs) - cell
    y0 = min(float(y.min()) for y in ys) - cell
    wx = max(float(x.max()) for x in xs) - x0
    wy = max(float(y.max()) for y in ys) - y0
    nx = np.empty(nlev, np.int64)
    ny = np.empty(nlev, np.int64)
    for k in range(nlev):
        ck = cell * 2**k
        nx[k] = int(math.floor(wx / ck)) + 2
        ny[k] = int(math.floor(wy / ck)) + 2
    return x0, y0, cell, nx, ny


@njit(cache=True)
def _bin(pos, rad, x0, y0, cell, nx, ny):
    n = pos.shape[0]
    nlev = nx.shape[0]
    base = np.zeros(nlev + 1, dtype=np.int64)
    for k in range(nlev):
        base[k + 1] = base[k] + nx[k] * ny[k]
    ncell = base[nlev]
    cid = np.empty(n, dtype=np.int64)
    count = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(n):
        k = 0
        ck = cell
        while rad[i] > SUB * ck and k < nlev - 1:
            k += 1
            ck *= 2.0
        ix = min(max(int((pos[i, 0] - x0) / ck), 0), nx[k] - 1)
        iy = min(max(int((pos[i, 1] - y0) / ck), 0), ny[k] - 1)
        c = base[k] + ix + nx[k] * iy
        cid[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    xyr = np.empty((n, 3))
    for i in range(n):
        c = cid[i]
        m = fill[c]
        order[m] = i
        xyr[m, 0] = pos[i, 0]
        xyr[m, 1] = pos[i, 1]
        xyr[m, 2] = rad[i]
        fill[c] += 1
    return base, count, order, xyr


def build_grid(pos, rad, x0, y0, cell, nx, ny):
    """Bin the source points ``pos`` with search radii ``rad`` (m)."""
    base, start, order, xyr = _bin(pos, rad, x0, y0, cell, nx, ny)
    return Grid(x0, y0, cell, nx, ny, base, start, order, rad, xyr)


@njit(cache=True, inline="always")
def _scan(xi, yi, ri, xyr, start, base, x0, y0, cell, nx, ny, out, p, limit):
    """Count the neighbours of (xi, yi) with radius ri; write the first
    ``limit`` of them to out[p:], as their places m in cell order (the
    callers map the kept ones to particles, order[m]: a load per neighbour
    instead of one per candidate, 11 % of the scan). Returns the count.
    ``xyr``: the sources' x, y and radius in cell order (Grid.xyr).

    Without a branch on the distance test (in a disordered flow it is
    unpredictable, half the candidates fail it): every candidate is written
    at the row's next free slot, which only a neighbour advances, or, once
    the row is full, to the last element of ``out``, a slot no row owns
    (the callers allocate it) and nothing reads."""
    trash = out.shape[0] - 1
    cnt = 0
    ck = cell
    for k in range(nx.shape[0]):
        reach = max(SUB, int(math.ceil(ri / ck)))
        ix = min(max(int((xi - x0) / ck), 0), nx[k] - 1)
        iy = min(max(int((yi - y0) / ck), 0), ny[k] - 1)
        for cy in range(max(iy - reach, 0), min(iy + reach + 1, ny[k])):
            # the cells of a row are consecutive, and so are their sources in xyr: one range
            row = base[k] + nx[k] * cy
            for m in range(start[row + max(ix - reach, 0)], start[row + min(ix + reach + 1, nx[k])]):
                dx = xi - xyr[m, 0]
                dy = yi - xyr[m, 1]
                rr = max(ri, xyr[m, 2])
                out[p + cnt if cnt < limit else trash] = m
                cnt += dx * dx + dy * dy < rr * rr
        ck *= 2.0
    return cnt


@njit(cache=True, parallel=True)
def _count(qpos, qrad, nq, xyr, start, order, base, x0, y0, cell, nx, ny):
    cnt = np.zeros(nq + 1, dtype=np.int64)
    dummy = np.empty(1, dtype=np.int64)  # _scan's trash slot
    for i in prange(nq):
        cnt[i + 1] = _scan(qpos[i, 0], qpos[i, 1], qrad[i], xyr, start, base,
                           x0, y0, cell, nx, ny, dummy, 0, 0)
    return cnt


@njit(cache=True, parallel=True)
def _fill(qpos, qrad, nq, xyr, start, order, base, x0, y0, cell, nx, ny, offs, nbr):
    for i in prange(nq):
        _scan(qpos[i, 0], qpos[i, 1], qrad[i], xyr, start, base,
              x0, y0, cell, nx, ny, nbr, offs[i], offs[i + 1] - offs[i])
    for m in prange(offs[nq]):  # cell places to particles
        nbr[m] = order[nbr[m]]


@njit(cache=True, parallel=True)
def _fill_rows(qpos, qrad, nq, xyr, start, order, base, x0, y0, cell, nx, ny, boffs, buf, cnt):
    """One scan into rows of their own capacity (row i: buf[boffs[i]:boffs[i+1]])."""
    for i in prange(nq):
        cnt[i] = _scan(qpos[i, 0], qpos[i, 1], qrad[i], xyr, start, base,
                       x0, y0, cell, nx, ny, buf, boffs[i], boffs[i + 1] - boffs[i])


@njit(cache=True, parallel=True)
def _compact(buf, boffs, cnt, offs, nbr, order):
    """Rows of their own capacity (_fill_rows) to the CSR list, cell places to particles."""
    for i in prange(cnt.shape[0]):
        p = offs[i]
        q = boffs[i]
        for k in range(cnt[i]):
            nbr[p + k] = order[buf[q + k]]


class ScanBuffer:
    """The single scan's buffer, kept between list builds (its content is dead
    once the list is compacted). A fresh one per build (about 1.3 times the
    list, 65 MB at 100,000 particles) cost the kernel's zeroing of its pages:
    10 % of a build (benchmarks/results/throughput.md, 2026-12-16)."""

    __slots__ = ("a",)

    def __init__(self):
        self.a = np.empty(0, dtype=np.int64)

    def get(self, size):
        if self.a.shape[0] < size:
            self.a = np.empty(size + (size >> 3), dtype=np.int64)
        return self.a[:size]


def neighbour_list(qpos, qrad, nq, spos, grid, est=None, work=None):
    """CSR neighbours, in the set binned by ``grid`` (positions ``spos``, which
    the grid holds a copy of in cell order), of the first ``nq`` query points
    ``qpos`` with radii ``qrad``: (offsets of length nq + 1, indices).

    With ``est`` (nq row lengths, e.g. the previous list's) each row gets
    room for 1.25 est + 4 and a single scan fills them (the buffer is about
    the list's size however unequal the rows: a thin front's large l next to
    the bulk's); without it, or if a row overflows, it counts and fills.
    ``work``: a ScanBuffer for that scan (else a fresh array)."""
    g = grid
    args = (qpos, qrad, nq, g.xyr, g.start, g.order, g.base, g.x0, g.y0, g.cell, g.nx, g.ny)
    if est is not None and nq > 0 and est.shape[0] == nq:
        boffs = np.zeros(nq + 1, dtype=np.int64)
        np.cumsum(est + (est >> 2) + 4, out=boffs[1:])
        size = boffs[-1] + 1  # + _scan's trash slot
        buf = np.empty(size, dtype=np.int64) if work is None else work.get(size)
        cnt = np.empty(nq, dtype=np.int64)
        _fill_rows(*args, boffs, buf, cnt)
        if (cnt <= np.diff(boffs)).all():
            offs = np.zeros(nq + 1, dtype=np.int64)
            np.cumsum(cnt, out=offs[1:])
            nbr = np.empty(offs[-1], dtype=np.int64)
            _compact(buf, boffs, cnt, offs, nbr, g.order)
            return offs, nbr
    cnt = _count(*args)
    offs = np.cumsum(cnt)
    nbr = np.empty(offs[-1] + 1, dtype=np.int64)  # + _scan's trash slot
    _fill(*args, offs, nbr)
    return offs, nbr[:-1]


@njit(cache=True)
def splice_rows(offs, nbr, rows, sub_offs, sub_nbr):
    """The CSR list (offs, nbr) with the rows listed in ``rows`` (ascending)
    replaced by those of (sub_offs, sub_nbr), row t of which is rows[t]."""
    n = offs.shape[0] - 1
    new_offs = np.empty(n + 1, dtype=np.int64)
    new_offs[0] = 0
    t = 0
    for i in range(n):
        if t < rows.shape[0] and rows[t] == i:
            new_offs[i + 1] = new_offs[i] + sub_offs[t + 1] - sub_offs[t]
            t += 1
        else:
            new_offs[i + 1] = new_offs[i] + offs[i + 1] - offs[i]
    out = np.empty(new_offs[n], dtype=np.int64)
    t = 0
    for i in range(n):
        p = new_offs[i]
        if t < rows.shape[0] and rows[t] == i:
            for m in range(sub_offs[t], sub_offs[t + 1]):
                out[p] = sub_nbr[m]
                p += 1
            t += 1
        else:
            for m in range(offs[i], offs[i + 1]):
                out[p] = nbr[m]
                p += 1
    return new_offs, out


def transpose(offs, nbr, ncols):
    """The CSR list of the sources' view: row j of the result lists the query
    points i with j in row i of (offs, nbr), in ascending i. Since the search
    keeps a pair by max(rad_i, rad_j), symmetric in the two sets, the other
    phase's cross list is the transpose of this phase's (engine.py), a
    counting sort instead of a second scan. In parallel: each thread counts
    and then places the entries of its own block of rows, after those of the
    blocks before it, so the result is the same for any number of threads."""
    return _transpose(offs, nbr, ncols, max(1, min(numba.get_num_threads(), 8, offs.shape[0] - 1)))


@njit(cache=True, parallel=True)
def _transpose(offs, nbr, ncols, nt):
    nrows = offs.shape[0] - 1
    cnt = np.zeros((nt, ncols), dtype=np.int64)
    for t in prange(nt):
        for i in range(nrows * t // nt, nrows * (t + 1) // nt):
            for m in range(offs[i], offs[i + 1]):
                cnt[t, nbr[m]] += 1
    out_offs = np.zeros(ncols + 1, dtype=np.int64)
    for j in range(ncols):
        c = 0
        for t in range(nt):
            c += cnt[t, j]
        out_offs[j + 1] = out_offs[j] + c
    for j in prange(ncols):  # each block's first slot in column j
        p = out_offs[j]
        for t in range(nt):
            c = cnt[t, j]
            cnt[t, j] = p
            p += c
    out = np.empty(nbr.shape[0], dtype=np.int64)
    for t in prange(nt):
        for i in range(nrows * t // nt, nrows * (t + 1) // nt):
            for m in range(offs[i], offs[i + 1]):
                j = nbr[m]
                out[cnt[t, j]] = i
                cnt[t, j] += 1
    return out_offs, out


@njit(cache=True, parallel=True)
def max_distance(a, b):
    """max_i |a_i - b_i| (m) of two N x 2 position arrays (0 if empty): how
    far the particles moved since a list was built (engine._reusable)."""
    m = 0.0
    for i in prange(a.shape[0]):
        dx = a[i, 0] - b[i, 0]
        dy = a[i, 1] - b[i, 1]
        m = max(m, dx * dx + dy * dy)
    return math.sqrt(m)
