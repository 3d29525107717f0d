"""Exact solutions (MODEL.md section 5), vectorised over x (m); g in m/s^2.

Each returns the flow depth h (m) and, where useful, the velocity u (m/s).
"""

from __future__ import annotations

import math

import numpy as np

G = 9.81


def ritter(x, t, h0=1.0, x0=0.0, g=G):
    """V1: dam break on a dry frictionless bed (Ritter 1892). Returns (h, u)."""
    x = np.asarray(x, dtype=float)
    c0 = math.sqrt(g * h0)
    xi = (x - x0) / t
    h = np.where(xi <= -c0, h0, np.where(xi <= 2 * c0, (2 * c0 - xi) ** 2 / (9 * g), 0.0))
    u = np.where(xi <= -c0, 0.0, np.where(xi <= 2 * c0, 2.0 / 3.0 * (xi + c0), 0.0))
    return h, u


def stoker_cm(h0, hr, g=G):
    """Root c_m in (sqrt(g hr), c0) of -8 g hr cm^2 (c0 - cm)^2 + (cm^2 - g hr)^2 (cm^2 + g hr) = 0."""
    c0 = math.sqrt(g * h0)
    f = lambda c: -8 * g * hr * c * c * (c0 - c) ** 2 + (c * c - g * hr) ** 2 * (c * c + g * hr)
    a, b = math.sqrt(g * hr), c0
    fa = f(a)
    for _ in range(200):
        m = 0.5 * (a + b)
        fm = f(m)
        if (fm < 0) == (fa < 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def stoker(x, t, h0=1.0, hr=0.1, x0=0.0, g=G):
    """V2: dam break on a wet bed (Stoker 1957). Returns (h, u)."""
    x = np.asarray(x, dtype=float)
    c0 = math.sqrt(g * h0)
    cm = stoker_cm(h0, hr, g)
    hm, um = cm * cm / g, 2 * (c0 - cm)
    s = 2 * cm * cm * (c0 - cm) / (cm * cm - g * hr)
    xi = (x - x0) / t
    h = np.where(xi <= -c0, h0,
        np.where(xi <= um - cm, (2 * c0 - xi) ** 2 / (9 * g),
        np.where(xi <= s, hm, hr)))
    u = np.where(xi <= -c0, 0.0, np.where(xi <= um - cm, 2.0 / 3.0 * (xi + c0), np.where(xi <= s, um, 0.0)))
    return h, u


def mangeney(x, t, theta_deg=22.0, delta_deg=21.0, h0=1.0, x0=0.0, g=G):
    """V3: granular dam break on an incline (Mangeney et al. 2000), x along the
    slope, h normal to it. Returns (h, u)."""
    x = np.asarray(x, dtype=float)
    th = math.radians(theta_deg)
    m = g * math.sin(th) - g * math.cos(th) * math.tan(math.radians(delta_deg))
    c0 = math.sqrt(g * h0 * math.cos(th))
    xi = (x - x0 - 0.5 * m * t * t) / t
    h = np.where(xi <= -c0, h0, np.where(xi <= 2 * c0, (2 * c0 - xi) ** 2 / (9 * g * math.cos(th)), 0.0))
    u = np.where(xi <= -c0, m * t, np.where(xi <= 2 * c0, 2.0 / 3.0 * (xi + c0 + 1.5 * m * t), 0.0))
    return h, u


# V5: the paper's case 4.1, drag-locked: variable-density shallow-water Riemann problem
RIEMANN_41 = dict(h_L=1.04, hs_L=0.32, hw_L=0.72, h_R=1.38, hs_R=0.84, hw_R=0.54,
                  shock=-3.71224, h_star_L=1.26670, contact=-0.66438, h_star_R=1.14206,
                  raref_tail=2.68280, raref_head=3.67937)


def riemann_41(x, t, g=G):
    """V5 (MODEL.md): flow depth h and porosity n (-) at time t < 2.69 s.

    The porosities are the initial ratios h_w / h of each side (0.6923 and
    0.3913; the paper rounds them to 0.69 and 0.39)."""
    p = RIEMANN_41
    x = np.asarray(x, dtype=float)
    xi = x / t
    cR = math.sqrt(g * p["h_R"])
    h = np.where(xi < p["shock"], p["h_L"],
        np.where(xi < p["contact"], p["h_star_L"],
        np.where(xi < p["raref_tail"], p["h_star_R"],
        np.where(xi < p["raref_head"], ((xi + 2 * cR) / 3) ** 2 / g, p["h_R"]))))
    n = np.where(xi < p["contact"], p["hw_L"] / p["h_L"], p["hw_R"] / p["h_R"])
    return h, n


def paraboloid(r, t, h0=1.0, R0=1.0, g=G):
    """V6: radial paraboloid on a flat frictionless bed. Returns (h, u_r, R(t))."""
    r = np.asarray(r, dtype=float)
    R = math.sqrt(R0 * R0 + 2 * g * h0 * t * t)
    Rdot = 2 * g * h0 * t / R
    h = np.clip(h0 * (R0 / R) ** 2 * (1 - r * r / (R * R)), 0.0, None)
    u = np.where(r < R, r * Rdot / R, 0.0)
    return h, u, R


def relative_l1(h, h_exact, volume, mask=None):
    """sum |h - h_exact| dx / sum h_exact dx over particles, dx = volume / h."""
    h = np.asarray(h, dtype=float)
    dx = np.asarray(volume, dtype=float) / h
    e = np.abs(h - h_exact) * dx
    ref = np.asarray(h_exact) * dx
    if mask is not None:
        e, ref = e[mask], ref[mask]
    return float(e.sum() / ref.sum())
