"""Flow on a terrain surface z = Z(x, y): horizontal coordinates with metric factors.

The formulation (MODEL.md section 3). Particles move in map coordinates X
(horizontal, the DTM's CRS) with the horizontal components U = dX/dt of
their velocity; the velocity along the surface is v = (U, grad Z . U), its
speed sqrt(U^T G U) with the metric G = I + s s^T, s = grad Z, |s| = tan(theta),
cos(theta) = 1 / sqrt(1 + |s|^2). The SPH sums run in map coordinates, so the
summation height is the vertical thickness H = volume per unit map area; the
depth normal to the bed is h = H cos(theta).

Taking the depth-averaged equations along the surface (the bed-normal
pressure 1/2 g_n h^2, Coulomb friction against the surface velocity), and
writing the particle's acceleration along the surface through the
constraint that it stays on it (z = Z(X) at all times), the horizontal
acceleration is

    dU/dt = G^-1 [ -(1/H) grad(1/2 g_n cos H^2) - ... ] - cos^2 (g + q) s + friction
    G^-1  = I - cos^2 s s^T,          q = U^T Hess(Z) U,
    g_n   = g cos + [curvature] cos q     (bed-normal gravity, >= 0),

with the cross-phase terms of sph.py scaled the same way (p = 1/2 g_n cos
H (...)), and friction opposing the surface velocity with the deceleration
tan(phi) g_n (numerics/local_step.py, ``metric``). The term -cos^2 q s keeps
the particle on the surface: with it, d/dt (1/2 U^T G U + g Z) equals the
work of the pressure and friction forces exactly (a frictionless point mass
keeps its energy over any terrain). ``bed.curvature`` switches only the
centripetal part cos q of g_n, which loads the bed (pressure and friction)
in hollows and unloads it over crests.

The pressure's share of that load is bounded: g_p = min(g_n, (1 +
PRESSURE_CENTRIPETAL_MAX) g cos) cos. The centripetal part makes the pressure
depend on the particles' own speeds, so it has no potential: a faster
particle pressed into a hollow pushes its neighbours harder and they speed
up in turn. Within the thin-layer ordering (q of the order of g) that stays
small; a flow meeting a gully wall at 45 m/s (kot at 2.5 m spacing:
g_n = 24 g) fed it into a runaway to 3,900 m/s. Beyond one g the
depth-averaged pressure is not the model's any more (the flow runs up or
separates), so the pressure keeps at most g cos of centripetal gravity while
friction takes the whole of g_n (it can only take energy away).

On a plane (s constant, Hess Z = 0) this is exactly the slope-aligned
Savage-Hutter system written in map coordinates (x_map = x_slope cos along
the slope): g cos(theta) in the pressure and friction, g sin(theta) driving.
The derivatives of cos across a particle's neighbourhood (of the order of the
curvature times the depth) are neglected in the pressure gradient, as in
all depth-averaged terrain models.
"""

import math

from numba import njit, prange


@njit(cache=True)
def zero_non_finite(arrays):
    """In place: the non-finite entries of a tuple of 1D arrays (the bed's
    derivatives where the DTM has none: outside it, next to NODATA) set to 0,
    a flat bed there. Compiled: numpy.nan_to_num on each took 5 % of a step
    of a 4,000-particle terrain run."""
    for x in arrays:
        for i in range(x.shape[0]):
            if not math.isfinite(x[i]):
                x[i] = 0.0


PRESSURE_CENTRIPETAL_MAX = 1.0  # the centripetal gravity the pressure takes, at most this times g cos (-)


@njit(cache=True, parallel=True)
def surface_terms(zx, zy, zxx, zxy, zyy, vel, n, g, curvature, cos_out, gn_out, gp_out, gt_out, ginv_out):
    """Per particle: cos(theta), the bed-normal gravity g_n (m/s^2, >= 0),
    the pressure gravity g_n cos (m/s^2, multiplies H; its centripetal part
    bounded, module docstring), the driving gravity
    -cos^2 (g + q) grad Z (m/s^2, N x 2) and G^-1 (N x 3: xx, xy, yy)."""
    for i in prange(n):
        sx = zx[i]
        sy = zy[i]
        c2 = 1.0 / (1.0 + sx * sx + sy * sy)
        c = math.sqrt(c2)
        ux = vel[i, 0]
        uy = vel[i, 1]
        q = zxx[i] * ux * ux + 2.0 * zxy[i] * ux * uy + zyy[i] * uy * uy
        gn = g * c
        if curvature:
            gn += c * q
        if gn < 0.0:  # flow leaving the bed over a crest: no normal load
            gn = 0.0
        cos_out[i] = c
        gn_out[i] = gn
        gp_out[i] = min(gn, (1.0 + PRESSURE_CENTRIPETAL_MAX) * g * c) * c
        gt_out[i, 0] = -c2 * (g + q) * sx
        gt_out[i, 1] = -c2 * (g + q) * sy
        ginv_out[i, 0] = 1.0 - c2 * sx * sx
        ginv_out[i, 1] = -c2 * sx * sy
        ginv_out[i, 2] = 1.0 - c2 * sy * sy


@njit(cache=True, parallel=True)
def surface_speed(vel, zx, zy, n, out):
    """Speed along the surface sqrt(|U|^2 + (grad Z . U)^2) (m/s)."""
    for i in prange(n):
        ux = vel[i, 0]
        uy = vel[i, 1]
        w = zx[i] * ux + zy[i] * uy
        out[i] = math.sqrt(ux * ux + uy * uy + w * w)
