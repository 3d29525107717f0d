"""The bed surface as one twice continuously differentiable function: a
uniform cubic B-spline on the DTM's cell centres.

Why one function: the flow's energy balance on a terrain (numerics/surface.py)
holds only if the slope the particle is driven by is the gradient of the
elevation it climbs, and the curvature that keeps it on the surface is the
derivative of that slope along its path. Interpolating Z, grad Z and Hess Z
separately (bilinear values of finite differences) breaks both identities
by the DTM's cell noise: a frictionless point mass on a real 5 m DTM then
gained hundreds of metres of head in 20 s at any time step. Evaluating Z
and its first and second derivatives from the same spline makes them exact
derivatives of one C2 surface, so the continuous equations conserve energy
exactly and the time integration converges to that.

Spline: Z(x, y) = sum_ij c_ij B((x - x_j)/dx) B((y_i - y)/dx) with the cubic
B-spline B and coefficients c from the interpolation condition on the
(padded) grid (scipy.ndimage.spline_filter). Per point: 16 coefficients.
"""

import math

from numba import njit, prange


@njit(cache=True)
def _basis(t):
    """Cubic B-spline weights of the 4 nodes around a point at fraction t in
    [0, 1) of its cell, and their first and second derivatives (per cell)."""
    s = 1.0 - t
    t2 = t * t
    w = (s * s * s / 6.0, (3.0 * t2 * t - 6.0 * t2 + 4.0) / 6.0, (-3.0 * t2 * t + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
         t2 * t / 6.0)
    d1 = (-0.5 * s * s, 1.5 * t2 - 2.0 * t, -1.5 * t2 + t + 0.5, 0.5 * t2)
    d2 = (s, 3.0 * t - 2.0, 1.0 - 3.0 * t, t)
    return w, d1, d2


@njit(cache=True, parallel=True)
def sample_spline(coef, pad, valid, x0, y0, dx, x, y, out, inside):
    """Z, Z_x, Z_y, Z_xx, Z_xy, Z_yy (out: 6 x N) at the points (x, y) (m).

    coef: spline coefficients on the grid padded by ``pad`` cells on every
    side; the unpadded grid has cell (i, j) centred at x0 + j dx, y0 - i dx
    (rows southwards). ``valid``: (ny, nx) uint8, 1 where the DTM has data.
    A point is inside where the four cells around it are valid (as bilinear
    interpolation needs); outside, out is NaN and inside False."""
    ny, nx = valid.shape
    inv = 1.0 / dx
    inv2 = inv * inv
    for p in prange(x.size):
        fx = (x[p] - x0) * inv
        fy = (y0 - y[p]) * inv
        ok = math.isfinite(fx) and math.isfinite(fy)
        j = 0
        i = 0
        if ok:
            j = int(math.floor(fx))
            i = int(math.floor(fy))
            ok = 0 <= j < nx - 1 and 0 <= i < ny - 1
        if ok:
            ok = valid[i, j] != 0 and valid[i, j + 1] != 0 and valid[i + 1, j] != 0 and valid[i + 1, j + 1] != 0
        if not ok:
            for f in range(6):
                out[f, p] = math.nan
            inside[p] = False
            continue
        wx, ax, bx = _basis(fx - j)
        wy, ay, by = _basis(fy - i)
        z = zx = zy = zxx = zxy = zyy = 0.0
        for a in range(4):
            row = i - 1 + a + pad
            c0 = 0.0  # sum_b c w_b, with the x-derivative weights
            c1 = 0.0
            c2 = 0.0
            for b in range(4):
                c = coef[row, j - 1 + b + pad]
                c0 += c * wx[b]
                c1 += c * ax[b]
                c2 += c * bx[b]
            z += wy[a] * c0
            zx += wy[a] * c1
            zxx += wy[a] * c2
            zy += ay[a] * c0
            zxy += ay[a] * c1
            zyy += by[a] * c0
        out[0, p] = z
        out[1, p] = zx * inv
        out[2, p] = -zy * inv  # rows run southwards
        out[3, p] = zxx * inv2
        out[4, p] = -zxy * inv2
        out[5, p] = zyy * inv2
        inside[p] = True
