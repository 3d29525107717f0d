"""Bed entrainment laws: the erosion rate e_R (m/s), the vertical depth of bed
entrained per unit time (paper eqs. 43-44, d_a h_a/dt + h_a div v_a = n_a e_R).

One function per law, one dispatcher (``erosion_rate``) per slot; the law id
and its parameters come from the lowering step as an int and floats.
"""

from numba import njit

EROSION_NONE = 0
EROSION_HUNGR = 1
EROSION_LAWS = {"none": EROSION_NONE, "hungr": EROSION_HUNGR}


@njit(cache=True, inline="always")
def hungr(E, H, v):
    """Growth-rate law (Hungr, McDougall & Bovis 2005): e_R = E H |v| (m/s),
    E the growth rate (1/m), H the vertical flow thickness (m), |v| the
    mass-weighted mean speed (m/s). A flow of volume V travelling a distance s
    then grows as dV/ds = E V."""
    return E * H * v


@njit(cache=True, inline="always")
def erosion_rate(law, p0, H, v):
    """Dispatch on the law id: e_R (m/s). Parameters: hungr (E, 1/m)."""
    if law == EROSION_HUNGR:
        return hungr(p0, H, v)
    return 0.0
