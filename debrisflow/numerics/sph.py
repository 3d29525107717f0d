"""SPH sums over neighbour lists: summation heights with variable smoothing
length, other-phase interpolation, and the momentum right-hand side.

Notation (MODEL.md): phase a in {s, w}; particle I of phase a carries a constant
volume V_I = Omega_I h_I (eq. 82, m^3 in 2D, m^2 in 1D), position x_I, velocity
v_I. All functions are gathers: iteration I writes only row I.

Heights (eq. 89 with eq. 96):
    h_I = sum_J V_J W(x_I - x_J, l_I),   l_I = eta (V_I / h_I)^(1/d)
solved per particle by Newton on l_I (Rodriguez-Paz & Bonet 2005), with the
grad-h factor  Omega_I = 1 + l_I / (d h_I) sum_J V_J dW/dl (r_IJ, l_I).

Momentum (MODEL.md section 2, rewritten in conservative partial-pressure form):
with  h^2 grad n = h_s grad h_w - h_w grad h_s  the paper's eqs. 53-54 become
    d v_s/dt = -(1/h_s) grad p_s - r g_n grad h_w,
        p_s = 1/2 g_n h_s (h_s + (1 - r) h_w),  r = rho_w / rho_s,
    d v_w/dt = -(1/h_w) grad p_w - g_n grad h_s,
        p_w = 1/2 g_n h_w^2,
which is algebraically identical (d v_w/dt = -g_n grad h; the solid gets
-g_n grad h + (1 - r) g_n h grad n / (2 (1 - n))), and the two pressures add
up to 1/2 rho_m g_n h^2. Discretised as
    own phase:  -sum_J V_J [p_I/(Om_I h_I^2) gradW(l_I) + p_J/(Om_J h_J^2) gradW(l_J) + Pi_IJ gradW_bar]
    cross:      -kappa g_n sum_K V_K gradW(r_IK, (l_I + l_K)/2),   kappa = r (solid), 1 (fluid)
the own-phase sum conserves each phase's momentum and the cross sums cancel
pair by pair (rho_s V_I r = rho_w V_I), so the pressure forces conserve the
mixture momentum exactly, as the mixture equation is conservative (the drag
step, done per particle with the other phase interpolated, keeps it only to
the interpolation error: tests/test_verification_two_phase.py, V4). Pi_IJ is Monaghan's
artificial viscosity (shock capturing) with h_bar the mean phase height.
The buoyancy part (1 - r) h_w / h_s of p_s / h_s^2 grows without bound as the
solid fraction goes to zero; h_w is capped at h_s (1 - f_min) / f_min there.
"""

import math

import numpy as np
from numba import njit, prange

from .kernels import WENDLAND_C2, grad_scale_inv, grad_shape, kernel_all, kernel_w, sum_shapes2, w_scale

# The neighbour sums may be reassociated (so LLVM vectorises them, with the
# gathers) and contracted to FMAs: 2.4-2.9 times faster height sums on this
# machine. No flag that assumes finite values (NaNs must still reach the
# engine's checks). A sum's order is then the compiler's, not the list's:
# results differ from the sequential order at round-off, and stay the same
# for any number of threads (each row is summed by one thread).
FAST = {"reassoc", "contract"}
# Each kernel below calls its row function twice: once with the 2D default
# kernel (Wendland C2, d = 2) as constants, once with the run's. With the
# constants LLVM drops the kernel's dispatch from the loop and vectorises it
# (the force sum: 10.9 -> 4.9 ns per pair); the other combinations take the
# general copy.

@njit(cache=True, inline="always")
def _own_sums(i, li, pos, V, offs, nbr, kernel, dim):
    """(h, dh/dl, d^2h/dl^2) of particle i at l_I = li, h = sum_J V_J W(r_IJ, l_I)
    (the kernel's shapes summed, its scales applied once: kernels.sum_shapes2)."""
    xi = pos[i, 0]
    yi = pos[i, 1]
    inv = 1.0 / li
    hs = 0.0
    d1 = 0.0
    d2 = 0.0
    for m in range(offs[i], offs[i + 1]):
        j = nbr[m]
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        f, g, g2 = sum_shapes2(kernel, dim, math.sqrt(dx * dx + dy * dy) * inv)
        hs += V[j] * f
        d1 += V[j] * g
        d2 += V[j] * g2
    sig = w_scale(kernel, dim, li)
    return sig * hs, -sig * inv * d1, sig * inv * inv * d2


@njit(cache=True, inline="always")
def newton_l(li, hs, d1, Vi, target, eta, dim, cap):
    """One Newton step on l for f(l) = h(l) - target / l^d (target = V eta^d),
    from the sums hs = h(li), d1 = dh/dl(li); the fixed-point update
    eta (V/h)^(1/d) where Newton would leave [li/2, 2 li]; at most ``cap``."""
    f = hs - target / li**dim
    fp = d1 + dim * target / li ** (dim + 1)
    lnew = li - f / fp if fp > 0.0 else eta * (Vi / hs) ** (1.0 / dim)
    if lnew < 0.5 * li or lnew > 2.0 * li:
        lnew = eta * (Vi / hs) ** (1.0 / dim)
    return min(lnew, cap)


@njit(cache=True, inline="always")
def _height_row(i, pos, V, l, l_cap, l_list, offs, nbr, kernel, dim, eta, tol, maxit, grad_h, h_out, om_out, bad):
    """Newton on l for particle i (see summation_heights); writes l[i], h_out[i],
    om_out[i] and bad[i] (1 if it needed more than its list covers).

    A Newton step s small enough, |s| <= sqrt(tol) l, is taken without a
    new sum: h and dh/dl at l + s follow from the sums at l by Taylor (to
    s^3 and s^2, i.e. within tol^1.5 and tol relative), and l + s solves
    the height equation to the Newton error ~ s^2 ~ tol. Started from the
    engine's guess (l advanced along the stage by dh/dt,
    engine.Engine._guess_l), most solves take one sum instead of two."""
    li = l[i]
    target = V[i] * eta**dim
    cap = min(l_cap[i], l_list[i])
    taylor = math.sqrt(tol)
    converged = False
    hs = 0.0
    d1 = 0.0
    d2 = 0.0
    for it in range(maxit):
        hs, d1, d2 = _own_sums(i, li, pos, V, offs, nbr, kernel, dim)
        lnew = newton_l(li, hs, d1, V[i], target, eta, dim, cap)
        step = lnew - li
        if abs(step) <= taylor * li:
            hs += step * (d1 + 0.5 * step * d2)
            d1 += step * d2
            li = lnew
            converged = True
            break
        li = lnew
    if not converged:
        hs, d1, d2 = _own_sums(i, li, pos, V, offs, nbr, kernel, dim)
    l[i] = li
    h_out[i] = hs
    om = 1.0
    if grad_h and li < cap:
        om = max(1.0 + li / (dim * hs) * d1, 0.2)
    om_out[i] = om
    bad[i] = 1 if (li >= l_list[i] and l_cap[i] > l_list[i]) else 0


@njit(cache=True, parallel=True, fastmath=FAST)
def summation_heights(pos, V, l, l_cap, l_list, nreal, offs, nbr, kernel, dim, eta, tol, maxit, grad_h,
                      h_out, om_out, bad):
    """Newton solve of h_I = sum_J V_J W(r_IJ, l_I) with l_I = eta (V_I/h_I)^(1/d).

    Updates l (in place, rows < nreal), writes h_out and om_out (grad-h factor);
    h and l are returned consistent (h is the sum at the returned l, to tol^1.5
    relative where the last Newton step was carried by Taylor).
    ``l_cap`` is the largest l allowed (thin fronts), ``l_list`` the largest the
    neighbour list covers. ``bad`` (int64, nreal) flags the particles that
    needed more than ``l_list`` (the caller extends their lists and calls
    :func:`summation_heights_rows` for them); returns how many.
    """
    w2 = kernel == WENDLAND_C2 and dim == 2
    for i in prange(nreal):
        if w2:
            _height_row(i, pos, V, l, l_cap, l_list, offs, nbr, WENDLAND_C2, 2, eta, tol, maxit, grad_h, h_out,
                        om_out, bad)
        else:
            _height_row(i, pos, V, l, l_cap, l_list, offs, nbr, kernel, dim, eta, tol, maxit, grad_h, h_out,
                        om_out, bad)
    return bad.sum()


@njit(cache=True, parallel=True, fastmath=FAST)
def summation_heights_rows(rows, pos, V, l, l_cap, l_list, offs, nbr, kernel, dim, eta, tol, maxit, grad_h,
                           h_out, om_out, bad):
    """:func:`summation_heights` for the listed particles only (their lists extended)."""
    w2 = kernel == WENDLAND_C2 and dim == 2
    for t in prange(rows.shape[0]):
        if w2:
            _height_row(rows[t], pos, V, l, l_cap, l_list, offs, nbr, WENDLAND_C2, 2, eta, tol, maxit, grad_h,
                        h_out, om_out, bad)
        else:
            _height_row(rows[t], pos, V, l, l_cap, l_list, offs, nbr, kernel, dim, eta, tol, maxit, grad_h,
                        h_out, om_out, bad)
    out = 0
    for t in range(rows.shape[0]):
        out += bad[rows[t]]
    return out


@njit(cache=True, inline="always")
def _cross_row(i, pos_a, l_a, pos_b, V_b, h_b, l_b, offs, nbr, kernel, dim):
    """cross_interpolate's sums for particle i of a: h_b, grad h_b, sum (V/h) gradW."""
    xi = pos_a[i, 0]
    yi = pos_a[i, 1]
    li = l_a[i]
    hs = 0.0
    gx = 0.0
    gy = 0.0
    ox = 0.0
    oy = 0.0
    for m in range(offs[i], offs[i + 1]):
        k = nbr[m]
        dx = xi - pos_b[k, 0]
        dy = yi - pos_b[k, 1]
        w, F, _dwdl = kernel_all(kernel, dim, math.sqrt(dx * dx + dy * dy), 0.5 * (li + l_b[k]))
        vk = V_b[k]
        vh = vk / h_b[k]
        hs += vk * w
        gx += vk * F * dx
        gy += vk * F * dy
        ox += vh * F * dx
        oy += vh * F * dy
    return hs, gx, gy, ox, oy


@njit(cache=True, parallel=True, fastmath=FAST)
def cross_interpolate(pos_a, l_a, nreal_a, pos_b, V_b, h_b, l_b, offs, nbr, kernel, dim, consistent, h_out, grad_out):
    """The other phase's height and its gradient at the particles of phase a:

    h_b(x_I)      = sum_K V_K W(r_IK, l_IK)          (m)
    grad h_b(x_I) = sum_K V_K gradW(r_IK, l_IK)      (-)
    with the symmetric l_IK = (l_I + l_K) / 2, so that the cross forces of
    the momentum equations cancel pair by pair. With ``consistent`` the
    gradient of a constant is subtracted, grad h_b - h_b(x_I) sum_K (V_K/h_K)
    gradW: exact for a uniform h_b, so a phase sliding through a still lattice
    of the other feels no ripple at the lattice period, but no longer pairwise
    antisymmetric (numerics.cross_gradient chooses).
    """
    w2 = kernel == WENDLAND_C2 and dim == 2
    for i in prange(nreal_a):
        if w2:
            hs, gx, gy, ox, oy = _cross_row(i, pos_a, l_a, pos_b, V_b, h_b, l_b, offs, nbr, WENDLAND_C2, 2)
        else:
            hs, gx, gy, ox, oy = _cross_row(i, pos_a, l_a, pos_b, V_b, h_b, l_b, offs, nbr, kernel, dim)
        h_out[i] = hs
        if consistent:
            gx -= hs * ox
            gy -= hs * oy
        grad_out[i, 0] = gx
        grad_out[i, 1] = gy


@njit(cache=True, inline="always")
def _field_sums(acc, w, dx, dy, vx, vy):
    """acc (sum w v_x, sum w v_y, sum w v_x dx, .. v_x dy, .. v_y dx, .. v_y dy)
    with one more neighbour of weight w at (dx, dy) with velocity (vx, vy)."""
    return (acc[0] + w * vx, acc[1] + w * vy, acc[2] + w * vx * dx, acc[3] + w * vx * dy,
            acc[4] + w * vy * dx, acc[5] + w * vy * dy)


@njit(cache=True, inline="always")
def _fit_sums(i, pos_a, l_a, pk, offs, nbr, kernel, dim):
    """interp_velocity's weighted sums for particle i of a (rows of pk as
    there): the geometry (sum w, sum w dx, sum w dy, sum w dx^2, sum w dx dy,
    sum w dy^2) and, per velocity field, the sums of :func:`_field_sums`.
    No branch (the loop vectorises): w = 0 beyond the support."""
    xi = pos_a[i, 0]
    yi = pos_a[i, 1]
    li = l_a[i]
    s0 = s1x = s1y = sxx = sxy = syy = 0.0
    f = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    u = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for m in range(offs[i], offs[i + 1]):
        k = nbr[m]
        dx = pk[k, 0] - xi
        dy = pk[k, 1] - yi
        w = pk[k, 3] * kernel_w(kernel, dim, math.sqrt(dx * dx + dy * dy), 0.5 * (li + pk[k, 2]))
        s0 += w
        s1x += w * dx
        s1y += w * dy
        sxx += w * dx * dx
        sxy += w * dx * dy
        syy += w * dy * dy
        f = _field_sums(f, w, dx, dy, pk[k, 4], pk[k, 5])
        u = _field_sums(u, w, dx, dy, pk[k, 6], pk[k, 7])
    return (s0, s1x, s1y, sxx, sxy, syy) + f + u


@njit(cache=True, inline="always")
def _fit_range(i, pos_a, l_a, pk, offs, nbr):
    """The range (min, max of v_x, of v_y, for both fields) of the neighbours
    of particle i within the support, r < 2 l_IK = l_I + l_K: a loop of its
    own, as min and max would keep the sums' loop from vectorising (23.5 ->
    13.9 ns per pair with both). Without a branch on the support (in a
    disordered flow it is unpredictable): a neighbour outside it enters as
    v + 1e300 in the minima and v - 1e300 in the maxima, which leave them
    unchanged, and one inside as v + 0 = v; the loop then vectorises (39.6 ->
    16.9 ms at 100,000 particles, one core)."""
    xi = pos_a[i, 0]
    yi = pos_a[i, 1]
    li = l_a[i]
    a0 = a2 = b0 = b2 = 1e300
    a1 = a3 = b1 = b3 = -1e300
    for m in range(offs[i], offs[i + 1]):
        k = nbr[m]
        dx = pk[k, 0] - xi
        dy = pk[k, 1] - yi
        reach = li + pk[k, 2]
        out = 0.0 if dx * dx + dy * dy < reach * reach else 1e300
        a0 = min(a0, pk[k, 4] + out)
        a1 = max(a1, pk[k, 4] - out)
        a2 = min(a2, pk[k, 5] + out)
        a3 = max(a3, pk[k, 5] - out)
        b0 = min(b0, pk[k, 6] + out)
        b1 = max(b1, pk[k, 6] - out)
        b2 = min(b2, pk[k, 7] + out)
        b3 = max(b3, pk[k, 7] - out)
    return a0, a1, a2, a3, b0, b1, b2, b3


@njit(cache=True, inline="always")
def _fit_value(ok, s0, den, qx, qy, f0, gdx, gdy, vmin, vmax):
    """The fit's value at x_I (see interp_velocity), clipped to [vmin, vmax]."""
    a = (f0 - (gdx * qx + gdy * qy)) / den if ok else f0 / s0
    return min(max(a, vmin), vmax)


@njit(cache=True, parallel=True, fastmath=FAST)
def interp_velocity(pos_a, l_a, nreal_a, pos_b, V_b, h_b, l_b, vel_b, vel_b2, offs, nbr, kernel, dim, vel_out,
                    vel_out2):
    """Set b's velocity at the particles of set a, linearly consistent (m/s),
    for two velocity fields of b at once (``vel_b``, ``vel_b2``: the local
    step's v^n and v^*, whose weights are the same; pass one twice for one).

    A weighted least-squares linear fit v(x) = a + B (x - x_I) with weights
    w_K = (V_K / h_K) W(r_IK, l_IK); its value a at x_I is exact for linear
    fields, so at a front, where all neighbours lie behind, it is not dragged
    towards the slower particles as a Shepard average would be. Clipped to the
    neighbours' range (no new extrema); Shepard where the fit is ill-posed.
    """
    nb = pos_b.shape[0]
    pk = np.empty((nb, 8))  # b's x, y, l, V/h and both velocities, one row (one gather per neighbour)
    for k in prange(nb):
        pk[k, 0] = pos_b[k, 0]
        pk[k, 1] = pos_b[k, 1]
        pk[k, 2] = l_b[k]
        pk[k, 3] = V_b[k] / h_b[k]
        pk[k, 4] = vel_b[k, 0]
        pk[k, 5] = vel_b[k, 1]
        pk[k, 6] = vel_b2[k, 0]
        pk[k, 7] = vel_b2[k, 1]
    w2 = kernel == WENDLAND_C2 and dim == 2
    for i in prange(nreal_a):
        if w2:
            (s0, s1x, s1y, sxx, sxy, syy, f0x, f0y, gxx, gxy, gyx, gyy,
             h0x, h0y, hxx, hxy, hyx, hyy) = _fit_sums(i, pos_a, l_a, pk, offs, nbr, WENDLAND_C2, 2)
        else:
            (s0, s1x, s1y, sxx, sxy, syy, f0x, f0y, gxx, gxy, gyx, gyy,
             h0x, h0y, hxx, hxy, hyx, hyy) = _fit_sums(i, pos_a, l_a, pk, offs, nbr, kernel, dim)
        vminx, vmaxx, vminy, vmaxy, umin_x, umax_x, umin_y, umax_y = _fit_range(i, pos_a, l_a, pk, offs, nbr)
        if s0 <= 0.0:
            vel_out[i, 0] = vel_out[i, 1] = vel_out2[i, 0] = vel_out2[i, 1] = 0.0
            continue
        # the fit's value is (f0 - g . q) / den with q = S2^-1 S1, den = s0 - S1 . q
        qx = 0.0
        qy = 0.0
        den = 0.0
        if dim == 1:
            if sxx > 0.0:
                qx = s1x / sxx
                den = s0 - s1x * qx
        else:
            det = sxx * syy - sxy * sxy
            if det > 1e-9 * (sxx + syy) ** 2 and det > 0.0:
                qx = (syy * s1x - sxy * s1y) / det
                qy = (-sxy * s1x + sxx * s1y) / det
                den = s0 - (s1x * qx + s1y * qy)
        ok = den > 1e-3 * s0
        vel_out[i, 0] = _fit_value(ok, s0, den, qx, qy, f0x, gxx, gxy, vminx, vmaxx)
        vel_out[i, 1] = _fit_value(ok, s0, den, qx, qy, f0y, gyx, gyy, vminy, vmaxy)
        vel_out2[i, 0] = _fit_value(ok, s0, den, qx, qy, h0x, hxx, hxy, umin_x, umax_x)
        vel_out2[i, 1] = _fit_value(ok, s0, den, qx, qy, h0y, hyx, hyy, umin_y, umax_y)


@njit(cache=True, inline="always")
def _momentum_row(i, pk, offs, nbr, kernel, dim, alpha, beta):
    """momentum_rhs's pair sum for particle i (rows of pk as there): the
    pressure and viscous acceleration, and the sum of dh/dt."""
    eps2 = 0.01
    xi = pk[i, 0]
    yi = pk[i, 1]
    vxi = pk[i, 2]
    vyi = pk[i, 3]
    li = pk[i, 4]
    inv_li = pk[i, 5]
    scale_i = grad_scale_inv(kernel, dim, inv_li)
    pi_ = pk[i, 6]
    hi = pk[i, 8]
    ci = pk[i, 9]
    ax = 0.0
    ay = 0.0
    hd = 0.0
    for m in range(offs[i], offs[i + 1]):
        j = nbr[m]
        dx = xi - pk[j, 0]
        dy = yi - pk[j, 1]
        r2 = dx * dx + dy * dy
        r = math.sqrt(r2)
        # no branch (so that the loop vectorises; the ones on the support or on
        # approach would also be unpredictable in a disordered flow): F = 0
        # beyond the support, Pi = 0 for receding pairs, and the self pair
        # (dx = dy = 0, F finite) adds exactly 0
        Fi = scale_i * grad_shape(kernel, dim, r * inv_li)
        inv_lj = pk[j, 5]
        Fj = grad_scale_inv(kernel, dim, inv_lj) * grad_shape(kernel, dim, r * inv_lj)
        coef = pi_ * Fi + pk[j, 6] * Fj
        vr_all = (vxi - pk[j, 2]) * dx + (vyi - pk[j, 3]) * dy
        vj = pk[j, 7]
        hd += vj * Fi * vr_all
        # Monaghan's Pi = (-alpha cb mu + beta mu^2) / hb with mu = lb vr / den, one
        # division (0 without viscosity, alpha = beta = 0: no branch)
        vr = min(vr_all, 0.0)
        lb = 0.5 * (li + pk[j, 4])
        den = r2 + eps2 * lb * lb
        hb = 0.5 * (hi + pk[j, 8])
        cb = 0.5 * (ci + pk[j, 9])
        Pi = lb * vr * (beta * lb * vr - alpha * cb * den) / (den * den * hb)
        coef += Pi * 0.5 * (Fi + Fj)
        ax -= vj * coef * dx
        ay -= vj * coef * dy
    return ax, ay, hd


@njit(cache=True, parallel=True, fastmath=FAST)
def momentum_rhs(pos, vel, V, h, l, om, p, c, nreal, offs, nbr, kernel, dim,
                 alpha, beta, kappa_g, grad_other, g_t, metric, ginv, acc, hdot):
    """Acceleration of the real particles of one phase (m/s^2), see the module doc.

    p: partial pressure per unit phase density (m^3/s^2), c: wave speed (m/s),
    kappa_g: kappa * g_n per particle (m/s^2, 0 where there is no other phase),
    grad_other: grad h of the other phase at the particle (-), g_t: driving
    (tangential) gravity per particle (m/s^2). With ``metric`` (a DTM), the
    pressure and cross-phase forces, computed in map coordinates, are mapped
    to horizontal accelerations by the inverse metric G^-1 = I - cos^2 grad Z
    grad Z^T (``ginv`` N x 3: the xx, xy, yy entries) before g_t is added
    (engine.py, "Terrain").

    Also writes ``hdot``, the rate of the summation height along the motion,
    dh_I/dt = (1/Omega_I) sum_J V_J (v_I - v_J) . gradW(r_IJ, l_I) (m/s): the
    engine's first guess of l at the next stage (engine.Engine.advance).
    """
    nall = pos.shape[0]
    # per particle, once and packed in one row (one gather per neighbour): x, y, vx, vy, l, 1/l,
    # p/(Omega h^2), V, h, c; the gradient's scale sigma/l^(d+2) is recomputed from 1/l per pair
    # (multiplications are cheaper than an eleventh gather)
    pk = np.empty((nall, 10))
    for j in prange(nall):
        pk[j, 0] = pos[j, 0]
        pk[j, 1] = pos[j, 1]
        pk[j, 2] = vel[j, 0]
        pk[j, 3] = vel[j, 1]
        pk[j, 4] = l[j]
        pk[j, 5] = 1.0 / l[j]
        pk[j, 6] = p[j] / (om[j] * h[j] * h[j])
        pk[j, 7] = V[j]
        pk[j, 8] = h[j]
        pk[j, 9] = c[j]
    w2 = kernel == WENDLAND_C2 and dim == 2
    for i in prange(nreal):
        if w2:
            ax, ay, hd = _momentum_row(i, pk, offs, nbr, WENDLAND_C2, 2, alpha, beta)
        else:
            ax, ay, hd = _momentum_row(i, pk, offs, nbr, kernel, dim, alpha, beta)
        hdot[i] = hd / om[i]
        ax -= kappa_g[i] * grad_other[i, 0]
        ay -= kappa_g[i] * grad_other[i, 1]
        if metric:
            bx = ginv[i, 0] * ax + ginv[i, 1] * ay
            ay = ginv[i, 1] * ax + ginv[i, 2] * ay
            ax = bx
        acc[i, 0] = ax + g_t[i, 0]
        acc[i, 1] = ay + g_t[i, 1]


@njit(cache=True)
def cfl_dt(l, c, vel, nreal, cfl):
    """dt = cfl * min_I l_I / (c_I + |v_I|)  (paper eq. 95 with l the smoothing length)."""
    dt = 1e300
    for i in range(nreal):
        s = c[i] + math.sqrt(vel[i, 0] ** 2 + vel[i, 1] ** 2)
        if s > 0.0:
            d = l[i] / s
            if d < dt:
                dt = d
    return cfl * dt


@njit(cache=True, parallel=True)
def surface_gradient_rhs(pos, vel, V, h, l, eta, c, nreal, offs, nbr, kernel, dim, alpha, beta, g, acc, hdot):
    """Acceleration of a fluid alone under the vertical (Saint-Venant) pressure,
    in a well-balanced difference form (m/s^2):

        d v_I/dt = -g B_I^-1 sum_J (V_J / h_J) (eta_J - eta_I) gradW(r_IJ, (l_I + l_J)/2) + viscosity,
        B_I = -sum_J (V_J / h_J) F_IJ r_IJ r_IJ^T   (F = W'/r, r_IJ = x_I - x_J),

    eta = h + Z the free-surface elevation (m) at the particles (ghosts: their
    parent's). The sum is the SPH gradient of eta made exact for a constant,
    and B^-1 (the renormalisation of Randles & Libersky) makes it exact for a
    linear eta too, also at a front where the kernel is cut off. A lake at rest
    over any bed (eta uniform) feels no force at all, whatever the particle
    arrangement. Not pairwise antisymmetric, so momentum is kept only to the
    discretisation error (bed_normal, the default, is conservative).
    Monaghan's viscosity as in :func:`momentum_rhs`; ``hdot`` as there, with
    the kernel at the mean l (a first guess only).
    """
    eps2 = 0.01
    for i in prange(nreal):
        xi = pos[i, 0]
        yi = pos[i, 1]
        vxi = vel[i, 0]
        vyi = vel[i, 1]
        li = l[i]
        gx = 0.0
        gy = 0.0
        bxx = 0.0
        bxy = 0.0
        byy = 0.0
        vx_ = 0.0
        vy_ = 0.0
        hd = 0.0
        for m in range(offs[i], offs[i + 1]):
            j = nbr[m]
            if j == i:
                continue
            dx = xi - pos[j, 0]
            dy = yi - pos[j, 1]
            r = math.sqrt(dx * dx + dy * dy)
            lb = 0.5 * (li + l[j])
            w, F, _d = kernel_all(kernel, dim, r, lb)
            if F == 0.0:
                continue
            vh = V[j] / h[j]
            de = eta[j] - eta[i]
            gx += vh * de * F * dx
            gy += vh * de * F * dy
            bxx -= vh * F * dx * dx
            bxy -= vh * F * dx * dy
            byy -= vh * F * dy * dy
            vr = (vxi - vel[j, 0]) * dx + (vyi - vel[j, 1]) * dy
            hd += V[j] * F * vr
            if alpha > 0.0 or beta > 0.0:
                if vr < 0.0:
                    mu = lb * vr / (r * r + eps2 * lb * lb)
                    hb = 0.5 * (h[i] + h[j])
                    cb = 0.5 * (c[i] + c[j])
                    Pi = (-alpha * cb * mu + beta * mu * mu) / hb
                    vx_ -= V[j] * Pi * F * dx
                    vy_ -= V[j] * Pi * F * dy
        if dim == 1:
            if bxx > 1e-3:
                gx /= bxx
        else:
            det = bxx * byy - bxy * bxy
            if det > 1e-3 * (bxx + byy) ** 2 and det > 0.0:
                ex = (byy * gx - bxy * gy) / det
                gy = (-bxy * gx + bxx * gy) / det
                gx = ex
        acc[i, 0] = -g * gx + vx_
        acc[i, 1] = -g * gy + vy_
        hdot[i] = hd
