"""Basal shear laws, split as tau = F_c + c_t |v|^2 (per unit bed area, Pa),
opposing the velocity. The Coulomb part F_c is applied as a bounded
(projection) update and the velocity-squared part implicitly, in
``numerics.local_step``.
"""

from numba import njit

BASAL_NONE = 0
BASAL_COULOMB = 1
BASAL_VOELLMY = 2
BASAL_MANNING = 3

STRESS_EFFECTIVE = 0
STRESS_TOTAL = 1


@njit(cache=True, inline="always")
def solid_normal_stress(mode, rho_s, rho_w, g_n, h_s):
    """sigma_n (Pa): effective (rho_s - rho_w) g_n h_s, or total rho_s g_n h_s."""
    if mode == STRESS_EFFECTIVE:
        return (rho_s - rho_w) * g_n * h_s
    return rho_s * g_n * h_s


@njit(cache=True, inline="always")
def solid_basal(law, tan_phi, xi, sigma_n, rho_s, g_n, h_s, h):
    """(F_c, c_t) of the solid. Coulomb: F_c = tan(phi_b) sigma_n.
    Voellmy adds c_t = rho_s g (h_s/h) / xi (the solid's share of rho g |v|^2 / xi)."""
    if law == BASAL_COULOMB:
        return tan_phi * sigma_n, 0.0
    if law == BASAL_VOELLMY:
        share = h_s / h if h > 0.0 else 1.0
        return tan_phi * sigma_n, rho_s * g_n * share / xi
    return 0.0, 0.0


@njit(cache=True, inline="always")
def fluid_basal(law, n_manning, rho_w, g_n, h):
    """c_t of the fluid. Manning: tau = rho_w g n_M^2 |v|^2 / h^(1/3)."""
    if law == BASAL_MANNING and h > 0.0:
        return rho_w * g_n * n_manning * n_manning / h ** (1.0 / 3.0)
    return 0.0
