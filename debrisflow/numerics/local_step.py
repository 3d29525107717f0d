"""The local implicit step: interphase drag and basal friction together.

After the explicit (hyperbolic) part of a step has moved the velocities from
v^n to v^*, each particle solves, at its own location and with the other
phase's velocities interpolated there, the local two-body problem per unit area

    m_s dv_s/dt = m_s a_s + k (v_w - v_s) - F_c s - c_s |v_s|^2 s,   s = v_s/|v_s|
    m_w dv_w/dt = m_w a_w - k (v_w - v_s)                       (- c_w |v_w|^2 v_w/|v_w|)

with m_s = rho_s h_s, m_w = rho_w h_w, k = h C_d, a = (v^* - v^n)/dt the explicit
accelerations held constant over the step:

1. Drag, exactly (exponential integrator): the mixture velocity
   U = (m_s v_s^* + m_w v_w^*)/M is unchanged and the slip D = v_w - v_s obeys
   dD/dt = (D^* - D^n)/dt - lambda D, lambda = k (1/m_s + 1/m_w), so
   D' = D^n e^{-z} + (D^* - D^n)(1 - e^{-z})/z,  z = lambda dt.
   Any V_T: the step is set by the CFL condition alone; for z >> 1 the slip
   tends to its terminal value a/lambda.
2. Coulomb friction as a projection, with the inertia the solid has while drag
   couples it to the fluid over the step: an impulse J on the solid changes
   v_s by J/m_eff, 1/m_eff = (m_s + m_w phi_1)/(M m_s), phi_1 = (1 - e^{-z})/z,
   and v_w by J (1 - phi_1)/M. If m_eff |v_s_tr| <= dt F_c the solid stops
   (J = -m_eff v_s_tr, exactly zero, no sign chatter); otherwise |v_s| loses
   dt F_c/m_eff, with the |v|^2 part solved implicitly (a quadratic).
   Stopped and locked (z >> 1) the whole column decelerates by F_c/M, the
   mixture friction of MODEL.md section 2.
3. Manning on the fluid, implicitly.
"""

import math

from numba import njit, prange

from ..physics.drag import drag_coefficient
from ..physics.friction import fluid_basal, solid_basal, solid_normal_stress

TINY = 1e-12


@njit(cache=True, inline="always")
def basal_laws(s_law, tan_phi, xi, stress_mode, w_law, n_manning, rho_s, rho_w, g_n, h_s, h, metric, cos_t):
    """The basal resistance per unit area of both source-term treatments (the
    local step and ``numerics.source_terms: explicit``): (F_c, c_s, c_w) with
    the solid's force F_c + c_s |v|^2 and the fluid's c_w |v|^2. With
    ``metric`` (a DTM: heights are vertical thicknesses, areas map areas) the
    |v|^2 laws are divided by cos(theta) (``cos_t``) and Manning sees the
    bed-normal depth h cos; F_c per map area is tan(phi) rho g_n h as it
    stands (the deceleration stays tan(phi) g_n). |v| is then the speed along
    the surface, :func:`surface_speed`."""
    sig = solid_normal_stress(stress_mode, rho_s, rho_w, g_n, h_s)
    Fc, c_s = solid_basal(s_law, tan_phi, xi, sig, rho_s, g_n, h_s, h)
    if metric:
        return Fc, c_s / cos_t, fluid_basal(w_law, n_manning, rho_w, g_n, h * cos_t) / cos_t
    return Fc, c_s, fluid_basal(w_law, n_manning, rho_w, g_n, h)


@njit(cache=True, inline="always")
def surface_speed(vx, vy, sx, sy):
    """The speed along the bed surface of a map velocity (vx, vy) where the bed's
    gradient is (sx, sy): sqrt(|v|^2 + (grad Z . v)^2); |v| for (sx, sy) = 0."""
    return math.sqrt(vx * vx + vy * vy + (sx * vx + sy * vy) ** 2)


@njit(cache=True, inline="always")
def _implicit_speed(m, u, dtF, dtc):
    """Speed u' >= 0 solving m u' = m u - dtF - dtc u'^2 (0 if m u <= dtF)."""
    b = m * u - dtF
    if b <= 0.0:
        return 0.0
    if dtc <= 0.0:
        return b / m
    return 2.0 * b / (m + math.sqrt(m * m + 4.0 * dtc * b))


@njit(cache=True)
def local_solve(m_s, m_w, k, Fc, c_s, c_w, dt, vss_x, vss_y, vws_x, vws_y, dnx, dny, dsx, dsy, sx, sy):
    """One location: returns (v_s', v_w') as four floats and the friction's
    load, m_eff |v_s_tr| / (dt F_c): at most 1 where the solid stops (how firmly
    it is held: sleeping particles, engine.py), 0 without friction. See the module doc.
    v_s^*, v_w^*: the velocities after the explicit part; (dnx, dny), (dsx,
    dsy): the slip D = v_w - v_s at the start of the step and after the
    explicit part (see local_update for how it is formed). (sx, sy): the bed
    gradient grad Z where velocities are horizontal (map) components on a
    DTM, so that the speed along the surface is sqrt(|v|^2 + (grad Z . v)^2);
    0 in the bed's own frame."""
    vsx, vsy, vwx, vwy = vss_x, vss_y, vws_x, vws_y
    inv_meff = 1.0 / m_s if m_s > TINY else 0.0
    resp_w = 0.0
    load = 0.0
    M = m_s + m_w
    if m_s > TINY and m_w > TINY and k > 0.0:
        lam = k * (1.0 / m_s + 1.0 / m_w)
        z = lam * dt
        phi0 = math.exp(-z)
        phi1 = -math.expm1(-z) / z if z > 1e-10 else 1.0 - 0.5 * z
        # the slip relaxes exactly; its change moves each phase, the mixture velocity kept
        ddx = dsx - (dnx * phi0 + (dsx - dnx) * phi1)
        ddy = dsy - (dny * phi0 + (dsy - dny) * phi1)
        vsx = vss_x + m_w / M * ddx
        vsy = vss_y + m_w / M * ddy
        vwx = vws_x - m_s / M * ddx
        vwy = vws_y - m_s / M * ddy
        inv_meff = (m_s + m_w * phi1) / (M * m_s)
        resp_w = (1.0 - phi1) / M
    if m_s > TINY and (Fc > 0.0 or c_s > 0.0):
        meff = 1.0 / inv_meff
        u = surface_speed(vsx, vsy, sx, sy)
        un = _implicit_speed(meff, u, dt * Fc, dt * c_s)
        if Fc > 0.0:
            load = meff * u / (dt * Fc)
        elif u > 0.0:
            load = math.inf
        if u > 0.0:
            fac = un / u
        else:
            fac = 0.0
        jx = meff * (vsx * fac - vsx)
        jy = meff * (vsy * fac - vsy)
        vsx *= fac
        vsy *= fac
        vwx += resp_w * jx
        vwy += resp_w * jy
    if m_w > TINY and c_w > 0.0:
        u = surface_speed(vwx, vwy, sx, sy)
        if u > 0.0:
            fac = _implicit_speed(m_w, u, 0.0, dt * c_w) / u
            vwx *= fac
            vwy *= fac
    return vsx, vsy, vwx, vwy, load


@njit(cache=True, parallel=True)
def local_update(is_solid, n, h_own, h_oth, g_n, v_own_s, sm_own_n, sm_own_s, v_oth_n, v_oth_s, dt,
                 rho_s, rho_w, g, drag_law, drag_p0, drag_p1,
                 s_law, tan_phi, xi, stress_mode, w_law, n_manning, metric, slope, cos_t, out, load):
    """Apply :func:`local_solve` at each particle of one phase; writes ``out``
    (N x 2) and the friction's ``load`` (N).

    h_own/h_oth: this phase's / the other phase's height at the particle (m);
    v_own_s: the particle's velocity after the explicit part; v_oth_n/_s: the
    other phase's velocity interpolated at the particle at the start of the
    step / after the explicit part; sm_own_n/_s: this phase's own velocity
    interpolated at the particle by the same linear fit (SPH-smoothed).

    The slip is formed from the two interpolated fields, D = v_oth - sm_own
    (for the solid; the other way round for the fluid), not from the
    particle's own velocity: with phases locked by drag (v_s = v_w as
    fields) the particle's velocity differs from the other phase's
    interpolated one by the interpolation's smoothing error, O(l^2 v''), and a
    drag that removed that difference every step would smooth the velocity
    once per step, a diffusion that grows as dt shrinks (measured: the
    locked dam break's L1 error 3.8e-3 at CFL 0.4, 1.9e-2 at 0.05). The
    difference of two fits of the same kernel cancels that error, so the
    step is consistent: no slip, no change, at any dt.
    ``metric`` (a DTM, engine.py): heights are vertical thicknesses (volume per
    map area), velocities map components, g_n the bed-normal gravity; masses
    and forces are then per unit map area, so the Coulomb force per map area
    is tan(phi) sigma_n / cos = tan(phi) rho g_n H (the deceleration stays
    tan(phi) g_n), the |v|^2 laws are divided by cos(theta) (``cos_t``) and
    Manning sees the bed-normal depth H cos; ``slope`` (N x 2) is grad Z.
    """
    for i in prange(n):
        if is_solid:
            h_s = h_own[i]
            h_w = h_oth[i]
        else:
            h_s = h_oth[i]
            h_w = h_own[i]
        h = h_s + h_w
        m_s = rho_s * h_s
        m_w = rho_w * h_w
        k = 0.0
        if drag_law != 0 and h > 0.0:
            nn = h_w / h
            k = h * drag_coefficient(drag_law, drag_p0, drag_p1, nn, rho_s, rho_w, g_n[i])
        Fc, c_s, c_w = basal_laws(s_law, tan_phi, xi, stress_mode, w_law, n_manning, rho_s, rho_w, g_n[i], h_s, h,
                                  metric, cos_t[i] if metric else 1.0)
        sx = slope[i, 0] if metric else 0.0
        sy = slope[i, 1] if metric else 0.0
        sgn = 1.0 if is_solid else -1.0  # D = v_w - v_s
        dnx = sgn * (v_oth_n[i, 0] - sm_own_n[i, 0])
        dny = sgn * (v_oth_n[i, 1] - sm_own_n[i, 1])
        dsx = sgn * (v_oth_s[i, 0] - sm_own_s[i, 0])
        dsy = sgn * (v_oth_s[i, 1] - sm_own_s[i, 1])
        if is_solid:
            a, b, c_, d, ld = local_solve(m_s, m_w, k, Fc, c_s, c_w, dt, v_own_s[i, 0], v_own_s[i, 1],
                                          v_oth_s[i, 0], v_oth_s[i, 1], dnx, dny, dsx, dsy, sx, sy)
            out[i, 0] = a
            out[i, 1] = b
            load[i] = ld
        else:
            a, b, c_, d, ld = local_solve(m_s, m_w, k, Fc, c_s, c_w, dt, v_oth_s[i, 0], v_oth_s[i, 1],
                                          v_own_s[i, 0], v_own_s[i, 1], dnx, dny, dsx, dsy, sx, sy)
            out[i, 0] = c_
            out[i, 1] = d
            load[i] = ld


V_EPS = 1e-6  # m/s: the explicit Coulomb term's direction v / sqrt(|v|^2 + V_EPS^2)


@njit(cache=True, parallel=True)
def explicit_sources(is_solid, n, h_own, h_oth, g_n, v_own, sm_own, v_oth, rho_s, rho_w, drag_law, drag_p0,
                     drag_p1, s_law, tan_phi, xi, stress_mode, w_law, n_manning, metric, slope, cos_t, acc, rate):
    """The paper's treatment (``numerics.source_terms: explicit``, the baseline
    of the work-precision benchmark): drag and basal friction as explicit
    accelerations added to the right-hand side of every Runge-Kutta stage,

        a_s += k (v_w - v_s) / m_s - (F_c + c_s |v_s|^2) v_s / sqrt(|v_s|^2 + eps^2) / m_s,
        a_w -= k (v_w - v_s) / m_w - c_w |v_w|^2 v_w / |v_w| / m_w,

    (k = h C_d, m = rho h per unit area), with the sign chatter of an explicit
    Coulomb term at rest. ``rate`` gets the drag relaxation rate
    lambda = k (1/m_s + 1/m_w) (1/s) per particle, which limits the time step.
    The slip is v_oth - sm_own, the difference of the two phases' interpolated
    velocities (sm_own: this phase's own, smoothed), as in local_update; the
    basal laws and, on a DTM (``metric``, ``slope``, ``cos_t``), the speed
    along the surface are local_update's (:func:`basal_laws`,
    :func:`surface_speed`)."""
    for i in prange(n):
        if is_solid:
            h_s = h_own[i]
            h_w = h_oth[i]
        else:
            h_s = h_oth[i]
            h_w = h_own[i]
        h = h_s + h_w
        m_s = rho_s * h_s
        m_w = rho_w * h_w
        k = 0.0
        if drag_law != 0 and h > 0.0 and m_s > TINY and m_w > TINY:
            k = h * drag_coefficient(drag_law, drag_p0, drag_p1, h_w / h, rho_s, rho_w, g_n[i])
            rate[i] = k * (1.0 / m_s + 1.0 / m_w)
        else:
            rate[i] = 0.0
        dvx = v_oth[i, 0] - sm_own[i, 0]
        dvy = v_oth[i, 1] - sm_own[i, 1]
        vx = v_own[i, 0]
        vy = v_own[i, 1]
        u = surface_speed(vx, vy, slope[i, 0], slope[i, 1]) if metric else math.sqrt(vx * vx + vy * vy)
        Fc, c_s, c_w = basal_laws(s_law, tan_phi, xi, stress_mode, w_law, n_manning, rho_s, rho_w, g_n[i], h_s, h,
                                  metric, cos_t[i] if metric else 1.0)
        if is_solid:
            if m_s <= TINY:
                continue
            ax = k * dvx / m_s
            ay = k * dvy / m_s
            f = (Fc + c_s * u * u) / (m_s * math.sqrt(u * u + V_EPS * V_EPS))
            acc[i, 0] += ax - f * vx
            acc[i, 1] += ay - f * vy
        else:
            if m_w <= TINY:
                continue
            ax = k * dvx / m_w
            ay = k * dvy / m_w
            f = c_w * u / m_w
            acc[i, 0] += ax - f * vx
            acc[i, 1] += ay - f * vy
