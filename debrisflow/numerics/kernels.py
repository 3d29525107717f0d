"""SPH kernels W(r, l) with support 2 l, in d = 1 or 2 dimensions.

Each kernel is written as ``W = sigma_d / l^d * f(q)`` with ``q = r / l``:

- cubic spline (Monaghan & Lattanzio 1985):
  ``f = 1 - 3/2 q^2 + 3/4 q^3`` (q < 1), ``1/4 (2 - q)^3`` (1 <= q < 2);
  ``sigma_1 = 2/3``, ``sigma_2 = 10 / (7 pi)``.
- Wendland C2 (Wendland 1995, in the form of Dehnen & Aly 2012 on support 2 l):
  1D ``f = (1 - q/2)^3 (1.5 q + 1)``, ``sigma_1 = 5/8``;
  2D ``f = (1 - q/2)^4 (2 q + 1)``, ``sigma_2 = 7 / (4 pi)``.

Functions return ``W``, ``F = (dW/dr) / r`` (so that ``grad_I W = F * (x_I - x_J)``)
and ``dW/dl`` (for the grad-h correction). Kernel ids are integers so that
kernels never see a string.
"""

import math

import numpy as np
from numba import njit

CUBIC_SPLINE = 0
WENDLAND_C2 = 1
KERNEL_IDS = {"cubic_spline": CUBIC_SPLINE, "wendland_c2": WENDLAND_C2}
SUPPORT = 2.0  # support radius in units of l, for both kernels


@njit(cache=True, inline="always")
def _sigma(kernel, dim):
    if kernel == CUBIC_SPLINE:
        return 2.0 / 3.0 if dim == 1 else 10.0 / (7.0 * math.pi)
    return 5.0 / 8.0 if dim == 1 else 7.0 / (4.0 * math.pi)


@njit(cache=True, inline="always")
def kernel_w(kernel, dim, r, l):
    """W(r, l) (1/m^d)."""
    inv = 1.0 / l
    f, _g = sum_shapes(kernel, dim, r * inv)
    return _sigma(kernel, dim) * (inv if dim == 1 else inv * inv) * f


@njit(cache=True, inline="always")
def kernel_all(kernel, dim, r, l):
    """(W, F, dW/dl) with F = (dW/dr)/r; r may be 0 (then F = 0: a coincident
    pair exerts no force). One division: the shapes in closed form
    (sum_shapes, grad_shape)."""
    inv = 1.0 / l
    q = r * inv
    f, g = sum_shapes(kernel, dim, q)
    sig = _sigma(kernel, dim) * (inv if dim == 1 else inv * inv)
    F = sig * inv * inv * grad_shape(kernel, dim, q) if q > 1e-12 else 0.0
    return sig * f, F, -sig * inv * g


@njit(cache=True, inline="always")
def grad_scale_inv(kernel, dim, inv):
    """sigma_d / l^(d+2) from inv = 1/l, by multiplications only (in the force
    sum, per pair: cheaper than gathering it): F(r, l) = grad_scale_inv(1/l)
    * grad_shape(r / l) (see grad_shape)."""
    inv2 = inv * inv
    return _sigma(kernel, dim) * inv2 * (inv2 if dim == 2 else inv)


@njit(cache=True, inline="always")
def grad_shape(kernel, dim, q):
    """f'(q) / q, finite at q = 0 and 0 for q >= 2, in closed form (no division
    for Wendland C2): F = (dW/dr)/r = sigma_d / l^(d+2) * f'(q) / q, the same
    F as :func:`kernel_all` with the scale of :func:`grad_scale_inv`."""
    if kernel == CUBIC_SPLINE:
        if q >= 2.0:
            return 0.0
        if q < 1.0:
            return -3.0 + 2.25 * q
        t = 2.0 - q
        return -0.75 * t * t / q
    s = max(1.0 - 0.5 * q, 0.0)  # Wendland: zero beyond the support without a branch
    if dim == 1:
        return -3.0 * s * s
    return -5.0 * s * s * s


@njit(cache=True, inline="always")
def w_scale(kernel, dim, l):
    """sigma_d / l^d: W(r, l) = w_scale(l) f(r / l) (see sum_shapes)."""
    return _sigma(kernel, dim) / l**dim


@njit(cache=True, inline="always")
def sum_shapes(kernel, dim, q):
    """(f(q), d f(q) + q f'(q)) for the summation height and its l-derivative:
    W = sigma_d / l^d f and dW/dl = -sigma_d / l^(d+1) (d f + q f'), so a sum
    over neighbours at one l needs these shapes only (the scale once)."""
    if kernel == CUBIC_SPLINE:
        if q >= 2.0:
            return 0.0, 0.0
        if q < 1.0:
            f = 1.0 - 1.5 * q * q + 0.75 * q * q * q
            return f, dim * f + q * q * (-3.0 + 2.25 * q)
        t = 2.0 - q
        return 0.25 * t * t * t, dim * 0.25 * t * t * t - 0.75 * q * t * t
    s = max(1.0 - 0.5 * q, 0.0)  # Wendland: zero beyond the support without a branch
    if dim == 1:
        s2 = s * s
        return s2 * s * (1.5 * q + 1.0), s2 * (s * (1.5 * q + 1.0) - 3.0 * q * q)
    s3 = s * s * s
    return s3 * s * (2.0 * q + 1.0), s3 * (2.0 + 3.0 * q - 7.0 * q * q)


@njit(cache=True, inline="always")
def sum_shapes2(kernel, dim, q):
    """(f, d f + q f', d (d + 1) f + 2 (d + 1) q f' + q^2 f''): the shapes of
    :func:`sum_shapes` and of the second l-derivative,
    d^2W/dl^2 = sigma_d / l^(d+2) (d (d + 1) f + 2 (d + 1) q f' + q^2 f''),
    for a Newton step whose sums are carried to the new l by Taylor
    (sph._height_row)."""
    if kernel == CUBIC_SPLINE:
        if q >= 2.0:
            return 0.0, 0.0, 0.0
        if q < 1.0:
            f = 1.0 - 1.5 * q * q + 0.75 * q * q * q
            f1 = q * (-3.0 + 2.25 * q)
            f2 = -3.0 + 4.5 * q
        else:
            t = 2.0 - q
            f = 0.25 * t * t * t
            f1 = -0.75 * t * t
            f2 = 1.5 * t
    elif dim == 1:
        s = max(1.0 - 0.5 * q, 0.0)
        f = s * s * s * (1.5 * q + 1.0)
        f1 = -3.0 * q * s * s
        f2 = 3.0 * s * (1.5 * q - 1.0)
    else:  # expanded: f = s^4 (2 q + 1), f' = -5 q s^3, f'' = s^2 (10 q - 5)
        s = max(1.0 - 0.5 * q, 0.0)
        s2 = s * s
        return (s2 * s2 * (2.0 * q + 1.0), s2 * s * (2.0 + q * (3.0 - 7.0 * q)),
                s2 * (6.0 + q * (6.0 + q * (-45.5 + 28.0 * q))))
    qf1 = q * f1
    return f, dim * f + qf1, dim * (dim + 1) * f + 2 * (dim + 1) * qf1 + q * q * f2


def lattice_volume_factor(kernel_name: str, dim: int, eta: float) -> float:
    """Factor c such that particles of volume ``c h dx^d`` on a square lattice of
    spacing dx, with l = eta (V/h)^(1/d), sum to exactly h in the bulk.

    Solves ``c S(eta c^(1/d)) = 1`` where ``S(e) = dx^d sum_lattice W(r, e dx)``
    (dimensionless, about 1 to 0.2%). Without it the summed height is biased by
    that lattice error at any resolution (MODEL.md section 4).
    """
    k = KERNEL_IDS[kernel_name]
    n = int(math.ceil(SUPPORT * eta * 2.0)) + 2
    idx = np.arange(-n, n + 1, dtype=float)
    if dim == 1:
        r = np.abs(idx)
    else:
        gx, gy = np.meshgrid(idx, idx)
        r = np.hypot(gx, gy).ravel()
    c = 1.0
    for _ in range(50):
        e = eta * c ** (1.0 / dim)
        s = sum(kernel_w(k, dim, float(ri), e) for ri in r)
        c_new = 1.0 / s
        if abs(c_new - c) < 1e-15:
            break
        c = c_new
    return c
