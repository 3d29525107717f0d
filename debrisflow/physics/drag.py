"""Interphase drag laws: R = C_d (v_w - v_s) per unit mixture volume (N/m^3).

One function per law, one dispatcher (``drag_coefficient``) per slot; the law id
and its parameters come from the lowering step as an int and a float tuple.
"""

from numba import njit

DRAG_NONE = 0
DRAG_DARCY = 1
DRAG_ANDERSON = 2


@njit(cache=True, inline="always")
def darcy(n, mu_over_k):
    """Darcy: C_d = n^2 / k_w with k_w = k / mu_w, i.e. C_d = n^2 mu_w / k (Pa s/m^2)."""
    return n * n * mu_over_k


@njit(cache=True, inline="always")
def anderson(n, rho_s, rho_w, g, v_t, m):
    """Anderson & Jackson / Pitman & Le: C_d = n (1-n) (rho_s - rho_w) g / (V_T n^m) (Pa s/m^2)."""
    if n <= 0.0:
        return (rho_s - rho_w) * g / v_t if m == 1.0 else 0.0
    return n * (1.0 - n) * (rho_s - rho_w) * g / (v_t * n**m)


@njit(cache=True, inline="always")
def drag_coefficient(law, p0, p1, n, rho_s, rho_w, g):
    """Dispatch on the law id. Parameters: darcy (mu_w/k, -), anderson (V_T, m)."""
    if law == DRAG_DARCY:
        return darcy(n, p0)
    if law == DRAG_ANDERSON:
        return anderson(n, rho_s, rho_w, g, p0, p1)
    return 0.0
