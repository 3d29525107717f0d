"""Sleeping particles: the deposit at rest is skipped until something moves near it.

A particle of a Coulomb deposit that stays exactly at rest (the local step's
friction projection gives v = 0 exactly, and its position is then kept
exactly) has, while every particle it interacts with is at rest too, the
same neighbours, the same summation height and the same zero velocity at
every step. Recomputing it is wasted work. The engine (engine.py) keeps, per
particle, the number of consecutive steps it has been held firmly at rest
(exactly zero velocity, and the friction's load m_eff |v_tr| / (dt F_c) of
the local step at most engine.SLEEP_LOAD = 0.9: a pile's flanks at the angle
of repose stay awake), and after each step

* wakes the sleepers that have a moving particle j within
  ``max(rad_i, rad_j) + 2 D_j`` (rad the search radius of each, D_j = 2 dt
  |v_j|, twice the distance j travels in a step);
* puts to sleep the particles i held for ``after`` steps (quiet) that have
  no moving particle within ``max(2 rad_i, rad_j) + 2 D_j`` (at least two of
  i's neighbour rings) and no particle at rest but not quiet within
  ``max(rad_i, rad_j)``.

The two distances from a moving particle differ (hysteresis), so a sleeper
is never within reach of a particle in motion: a mover would have to cross a
ring of awake particles, waking the sleepers behind it as it goes; a particle
at rest that starts to move moves little in its first step. A sleeper's
neighbour search, Newton solve, cross-phase sums and forces are skipped; its
last height, grad-h factor, cross-phase values, l and explicit acceleration
are kept (its stage positions then move as an awake particle's at rest
would), and the local step's result for it is zero.
"""

import math

import numpy as np
from numba import njit, prange

from .neighbours import SUB, build_grid, grid_frame


@njit(cache=True, parallel=True)
def _near_any(qpos, qrad, spos, srad, ext, start, order, base, x0, y0, cell, nx, ny, out):
    """out[i] = 1 if some source j lies within max(qrad_i, srad_j) + ext_j of
    query i (the sources binned by srad_j + ext_j, so a level's cells hold ext)."""
    for i in prange(qpos.shape[0]):
        xi = qpos[i, 0]
        yi = qpos[i, 1]
        ri = qrad[i]
        hit = 0
        ck = cell
        for k in range(nx.shape[0]):
            if hit:
                break
            reach = int(math.ceil(ri / ck)) + SUB  # a source's radius plus ext is within SUB of its level's cells
            ix = min(max(int((xi - x0) / ck), 0), nx[k] - 1)
            iy = min(max(int((yi - y0) / ck), 0), ny[k] - 1)
            for cy in range(max(iy - reach, 0), min(iy + reach + 1, ny[k])):
                if hit:
                    break
                # the cells of a row are consecutive, and so are their sources: one range
                row = base[k] + nx[k] * cy
                for m in range(start[row + max(ix - reach, 0)], start[row + min(ix + reach + 1, nx[k])]):
                    j = order[m]
                    dx = xi - spos[j, 0]
                    dy = yi - spos[j, 1]
                    rr = max(ri, srad[j]) + ext[j]
                    if dx * dx + dy * dy < rr * rr:
                        hit = 1
                        break
            ck *= 2.0
        out[i] = hit


def near_any(qpos: np.ndarray, qrad: np.ndarray, spos: np.ndarray, srad: np.ndarray,
             ext: np.ndarray) -> np.ndarray:
    """Boolean per query point: is any source point within max(qrad_i, srad_j) + ext_j?"""
    out = np.zeros(qpos.shape[0], dtype=np.int64)
    if qpos.shape[0] == 0 or spos.shape[0] == 0:
        return out.astype(bool)
    reach = srad + ext
    g = build_grid(spos, reach, *grid_frame([spos, qpos], [reach, qrad]))
    _near_any(qpos, qrad, spos, srad, ext, g.start, g.order, g.base, g.x0, g.y0, g.cell, g.nx, g.ny, out)
    return out.astype(bool)


def update(moving: list, rest: list, asleep: list, pos: list, rad: list, travel: list, after: int) -> tuple:
    """One step's sleep bookkeeping over all phases (lists, one entry per
    phase): ``moving`` the particles not at rest over the step, ``rest``
    the steps each has been held firmly at rest (this one counted),
    ``asleep`` the flags (changed in place), ``pos`` the positions, ``rad``
    the search radii, ``travel`` 2 D per particle. Returns (fallen asleep, woken)."""
    quiet = [r >= after for r in rest]
    slept = woken = 0
    sleepers = [np.nonzero(a)[0] for a in asleep]
    if any(s.size for s in sleepers) and any(m.any() for m in moving):
        qp = np.vstack([p[s] for p, s in zip(pos, sleepers)])
        qr = np.concatenate([r[s] for r, s in zip(rad, sleepers)])
        sp = np.vstack([p[m] for p, m in zip(pos, moving)])
        sr = np.concatenate([r[m] for r, m in zip(rad, moving)])
        se = np.concatenate([t[m] for t, m in zip(travel, moving)])
        wake = near_any(qp, qr, sp, sr, se)
        start = 0
        for a, s in zip(asleep, sleepers):
            w = wake[start:start + s.size]
            a[s[w]] = False
            woken += int(w.sum())
            start += s.size
    cand = [np.nonzero(q & ~a)[0] for q, a in zip(quiet, asleep)]
    if any(c.size for c in cand):
        qp = np.vstack([p[c] for p, c in zip(pos, cand)])
        qr = np.concatenate([r[c] for r, c in zip(rad, cand)])
        near = np.zeros(qp.shape[0], dtype=bool)
        # two rings from a moving particle; one from one at rest but not held firmly (or not for long)
        for sel, f in ((moving, 2.0), ([~q & ~a & ~m for q, a, m in zip(quiet, asleep, moving)], 1.0)):
            if not any(x.any() for x in sel):
                continue
            sp = np.vstack([p[x] for p, x in zip(pos, sel)])
            sr = np.concatenate([r[x] for r, x in zip(rad, sel)])
            se = np.concatenate([t[x] for t, x in zip(travel, sel)])
            near |= near_any(qp, f * qr, sp, sr, se)
        start = 0
        for a, c in zip(asleep, cand):
            ok = ~near[start:start + c.size]
            a[c[ok]] = True
            slept += int(ok.sum())
            start += c.size
    return slept, woken
