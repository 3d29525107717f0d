"""Explicit Runge-Kutta schemes as data (Butcher tableaux), run by one driver
in ``engine``. ``a[k]`` holds the weights of the earlier stage derivatives in
stage k; ``b`` the final weights. All are for the hyperbolic part; drag and
friction are done in the local implicit step after each full step.
"""

import numpy as np

TABLEAUX = {
    # forward Euler: 1 stage, first order
    "euler": (np.array([[0.0]]), np.array([1.0])),
    # Heun / SSP-RK2 (Shu & Osher): 2 stages, second order
    "ssprk2": (np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.5, 0.5])),
    # SSP-RK3 (Shu & Osher): 3 stages, third order
    "ssprk3": (
        np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.25, 0.25, 0.0]]),
        np.array([1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0]),
    ),
    # classical RK4, the paper's scheme: 4 stages, fourth order
    "rk4": (
        np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]], dtype=float),
        np.array([1.0, 2.0, 2.0, 1.0]) / 6.0,
    ),
}


#: Where each scheme's stability region meets the negative real axis: a decay
#: rate lambda is stable for lambda dt <= this (euler 2, Heun 2, SSP-RK3 2.51,
#: RK4 2.785). Used when drag is explicit (numerics.source_terms: explicit).
REAL_AXIS_LIMIT = {"euler": 2.0, "ssprk2": 2.0, "ssprk3": 2.5127, "rk4": 2.7853}


def tableau(name: str):
    """(a, b) of the named scheme; KeyError lists the known ones."""
    try:
        return TABLEAUX[name]
    except KeyError:
        raise KeyError(f"unknown integrator {name!r}; known: {', '.join(TABLEAUX)}") from None
