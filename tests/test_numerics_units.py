"""Unit checks of the numerical building blocks: kernels, neighbour lists,
summation heights, the local implicit step, and Numba threading.

Each test states what it measures; tolerances are set from measured values
with margin (the measured value is given in the docstring).
"""

import math

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from debrisflow.config.schema import Case
from debrisflow.engine import Engine
from debrisflow.numerics import sph
from debrisflow.numerics.kernels import (CUBIC_SPLINE, SUPPORT, WENDLAND_C2, kernel_all, kernel_w,
                                         lattice_volume_factor, sum_shapes, sum_shapes2)
from debrisflow.numerics.local_step import local_solve
from debrisflow.numerics.neighbours import SUB, build_grid, grid_frame, neighbour_list
from debrisflow.setup import lower

KERNELS = [("cubic_spline", CUBIC_SPLINE), ("wendland_c2", WENDLAND_C2)]


def _solve(m_s, m_w, k, Fc, c_s, c_w, dt, vsn_x, vsn_y, vss_x, vss_y, vwn_x, vwn_y, vws_x, vws_y, sx, sy):
    """local_solve at a location where the two phases' interpolated velocities
    are the particles' own (so the slip is v_w - v_s at n and after the
    explicit part); the velocities only (not the friction's load)."""
    return local_solve(m_s, m_w, k, Fc, c_s, c_w, dt, vss_x, vss_y, vws_x, vws_y, vwn_x - vsn_x, vwn_y - vsn_y,
                       vws_x - vss_x, vws_y - vss_y, sx, sy)[:4]


# ---------------------------------------------------------------- kernels
@pytest.mark.parametrize("name, k", KERNELS)
@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("l", [0.37, 2.0])
def test_kernel_normalised(name, k, dim, l):
    """int W dV = 1 over the support 2 l (1D: int over x; 2D: int 2 pi r W dr),
    by adaptive quadrature split at the cubic spline's joint q = 1.
    Measured: |int - 1| <= 2.2e-16; asserted 1e-12."""
    if dim == 1:
        val = 2.0 * quad(lambda r: kernel_w(k, 1, r, l), 0.0, SUPPORT * l, points=[l], epsabs=1e-14, epsrel=1e-13)[0]
    else:
        val = quad(lambda r: 2.0 * math.pi * r * kernel_w(k, 2, r, l), 0.0, SUPPORT * l, points=[l],
                   epsabs=1e-14, epsrel=1e-13)[0]
    assert abs(val - 1.0) < 1e-12, val


@pytest.mark.parametrize("name, k", KERNELS)
@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_derivatives_match_finite_differences(name, k, dim):
    """F = (dW/dr)/r and dW/dl against central differences (step 1e-6 l) at
    q = 0.05 ... 1.95 avoiding the joint q = 1: error measured <= 5e-10 (F)
    and <= 2e-10 (dW/dl) of the largest |value|; asserted 1e-6.
    Also W(r >= 2 l) = 0 and F(0) = 0 (finite, used for the self term)."""
    l = 0.8
    e = 1e-6 * l
    qs = np.concatenate([np.linspace(0.05, 0.95, 10), np.linspace(1.05, 1.95, 10)])
    F_num, F_an, L_num, L_an = [], [], [], []
    for q in qs:
        r = q * l
        w, F, dwdl = kernel_all(k, dim, r, l)
        assert w == pytest.approx(kernel_w(k, dim, r, l), rel=1e-14)
        F_an.append(F)
        F_num.append((kernel_w(k, dim, r + e, l) - kernel_w(k, dim, r - e, l)) / (2 * e) / r)
        L_an.append(dwdl)
        L_num.append((kernel_w(k, dim, r, l + e) - kernel_w(k, dim, r, l - e)) / (2 * e))
    F_num, F_an, L_num, L_an = map(np.array, (F_num, F_an, L_num, L_an))
    assert np.abs(F_an - F_num).max() <= 1e-6 * np.abs(F_an).max()
    assert np.abs(L_an - L_num).max() <= 1e-6 * np.abs(L_an).max()
    assert kernel_w(k, dim, SUPPORT * l, l) == 0.0
    assert kernel_all(k, dim, 3.0 * l, l) == (0.0, 0.0, 0.0)
    assert kernel_all(k, dim, 0.0, l)[1] == 0.0


@pytest.mark.parametrize("name, k", KERNELS)
@pytest.mark.parametrize("dim", [1, 2])
def test_second_l_derivative_matches_finite_differences(name, k, dim):
    """sum_shapes2's third shape gives d^2W/dl^2 = sigma_d / l^(d+2) g2: against
    central differences of dW/dl (step 1e-6 l) at q = 0.05 ... 1.95 off the
    joint, within 1e-6 of the largest |value| (measured <= 1.8e-10); its first
    two shapes equal sum_shapes' to round-off; all three are 0 from q = 2 on."""
    l = 0.8
    e = 1e-6 * l
    sig = (2.0 / 3.0 if dim == 1 else 10.0 / (7.0 * math.pi)) if k == CUBIC_SPLINE else (
        5.0 / 8.0 if dim == 1 else 7.0 / (4.0 * math.pi))
    qs = np.concatenate([np.linspace(0.05, 0.95, 10), np.linspace(1.05, 1.95, 10)])
    an, num = [], []
    for q in qs:
        f, g, g2 = sum_shapes2(k, dim, q)
        f0, g0 = sum_shapes(k, dim, q)
        assert f == pytest.approx(f0, rel=1e-13, abs=1e-15) and g == pytest.approx(g0, rel=1e-12, abs=1e-14)
        an.append(sig / l ** (dim + 2) * g2)
        num.append((kernel_all(k, dim, q * l, l + e)[2] - kernel_all(k, dim, q * l, l - e)[2]) / (2 * e))
    an, num = np.array(an), np.array(num)
    assert np.abs(an - num).max() <= 1e-6 * np.abs(an).max()
    assert sum_shapes2(k, dim, 2.0) == (0.0, 0.0, 0.0) and sum_shapes2(k, dim, 3.5) == (0.0, 0.0, 0.0)


def _lattice_sum(k, dim, l, n):
    idx = np.arange(-n, n + 1, dtype=float)
    if dim == 1:
        r = np.abs(idx)
    else:
        gx, gy = np.meshgrid(idx, idx)
        r = np.hypot(gx, gy).ravel()
    return math.fsum(kernel_w(k, dim, float(ri), l) for ri in r)


@pytest.mark.parametrize("name, k", KERNELS)
@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("eta", [1.0, 1.2, 1.5])
def test_lattice_volume_factor_makes_lattice_sum_one(name, k, dim, eta):
    """With V = c h dx^d and l = eta (V/h)^(1/d) = eta c^(1/d) dx, the lattice
    sum c dx^d sum W(r, l) is 1 (dx = 1 here; the sum is scale free), computed
    independently over a lattice wider than the support. Measured |sum - 1|
    <= 7e-16; asserted 1e-13. The correction itself, |c - 1|, is 0 to 3.9%
    (0.02% to 0.4% for the cubic spline)."""
    c = lattice_volume_factor(name, dim, eta)
    l = eta * c ** (1.0 / dim)
    s = c * _lattice_sum(k, dim, l, int(math.ceil(SUPPORT * l)) + 2)
    assert abs(s - 1.0) < 1e-13, (c, s)
    assert abs(c - 1.0) < 0.05


# ------------------------------------------------------------- neighbours
def _brute(qpos, qrad, nq, spos, srad):
    out = []
    for i in range(nq):
        d = np.hypot(spos[:, 0] - qpos[i, 0], spos[:, 1] - qpos[i, 1])
        out.append(set(np.nonzero(d < np.maximum(qrad[i], srad))[0].tolist()))
    return out


def _listed(offs, nbr, nq):
    sets = [nbr[offs[i]:offs[i + 1]] for i in range(nq)]
    for s in sets:  # no duplicates
        assert len(np.unique(s)) == len(s)
    return [set(s.tolist()) for s in sets]


def _random_set(rng, n, dim, spread=10.0):
    pos = np.zeros((n, 2))
    pos[:, 0] = rng.uniform(-spread, spread, n)
    if dim == 2:
        pos[:, 1] = rng.uniform(-0.5 * spread, 0.5 * spread, n)
    rad = 0.02 * 50.0 ** rng.uniform(0.0, 1.0, n)  # radii from 0.02 to 1 m: factor 50
    # a few clustered points at one place (many per cell)
    pos[: n // 20] = pos[0] + rng.normal(0.0, 0.01, (n // 20, 2)) * (1 if dim == 2 else np.array([1.0, 0.0]))
    return pos, rad


@pytest.mark.parametrize("dim", [1, 2])
def test_neighbour_list_equals_brute_force_same_set(dim):
    """Same query and source set (1,500 random points, radii varying by a
    factor 50, a cluster): the CSR list equals the brute-force pairs
    |x_i - x_j| < max(rad_i, rad_j), without duplicates, self included."""
    rng = np.random.default_rng(1 + dim)
    pos, rad = _random_set(rng, 1500, dim)
    x0, y0, cell, nx, ny = grid_frame([pos], [rad])
    g = build_grid(pos, rad, x0, y0, cell, nx, ny)
    offs, nbr = neighbour_list(pos, rad, pos.shape[0], pos, g)
    got = _listed(offs, nbr, pos.shape[0])
    assert got == _brute(pos, rad, pos.shape[0], pos, rad)
    assert all(i in s for i, s in enumerate(got))
    # the one-scan fill with row estimates (the engine's, from the last list): the same list,
    # with exact estimates and with rows that overflow theirs (count and fill then)
    rows = np.diff(offs)
    for est in (rows, rows // 3):
        o2, n2 = neighbour_list(pos, rad, pos.shape[0], pos, g, est)
        assert np.array_equal(o2, offs) and np.array_equal(n2, nbr)


@pytest.mark.parametrize("dim", [1, 2])
def test_neighbour_list_equals_brute_force_other_set(dim):
    """Query set different from the source set (as for the other phase), and
    only its first nq rows queried (the real particles before the ghosts):
    equals brute force with the query's own radius and the source's radius."""
    rng = np.random.default_rng(10 + dim)
    spos, srad = _random_set(rng, 1200, dim)
    qpos, qrad = _random_set(rng, 900, dim, spread=12.0)
    x0, y0, cell, nx, ny = grid_frame([qpos, spos], [qrad, srad])
    g = build_grid(spos, srad, x0, y0, cell, nx, ny)
    nq = 700
    offs, nbr = neighbour_list(qpos, qrad, nq, spos, g)
    assert offs.size == nq + 1
    assert _listed(offs, nbr, nq) == _brute(qpos, qrad, nq, spos, srad)


@pytest.mark.parametrize("dim", [1, 2])
def test_far_runaway_coarsens_the_grid_instead_of_failing(dim):
    """1,500 points of radius ~0.1 m in a few metres plus three 1e7 m away
    (a runaway): level 0 at the bulk's cell would need ~1e16 cells. The
    frame grows its cell to stay within max_cells (here 10,000) and the list
    still equals brute force (where the old frame raised 'neighbour grid ...
    too large')."""
    rng = np.random.default_rng(20 + dim)
    pos, rad = _random_set(rng, 1500, dim)
    far = np.array([[1e7, 3e6], [-2e6, 8e6], [1e7 + 0.05, 3e6]])
    if dim == 1:
        far[:, 1] = 0.0
    pos = np.vstack([pos, far])
    rad = np.concatenate([rad, [0.1, 0.1, 0.1]])
    x0, y0, cell, nx, ny = grid_frame([pos], [rad], max_cells=10_000)
    assert nx[0] * ny[0] <= 10_000
    g = build_grid(pos, rad, x0, y0, cell, nx, ny)
    offs, nbr = neighbour_list(pos, rad, pos.shape[0], pos, g)
    got = _listed(offs, nbr, pos.shape[0])
    assert got == _brute(pos, rad, pos.shape[0], pos, rad)
    assert got[-1] == {pos.shape[0] - 3, pos.shape[0] - 1}  # the two close runaways see each other


def test_bulk_of_equal_radii_sits_on_one_level():
    """A lattice whose radii are equal up to round-off (1e-12 relative, as the
    l of a bulk at rest after a few Newton solves): every particle on level 0,
    where the median rule sent half of them to level 1 (2.5 times the
    candidates per scan); the list still equals brute force."""
    rng = np.random.default_rng(5)
    g1 = np.arange(40) * 0.1
    gx, gy = np.meshgrid(g1, g1)
    pos = np.column_stack([gx.ravel(), gy.ravel()])
    rad = 0.44 * (1.0 + 1e-12 * rng.standard_normal(pos.shape[0]))
    x0, y0, cell, nx, ny = grid_frame([pos], [rad])
    assert SUB * cell >= rad.max()
    g = build_grid(pos, rad, x0, y0, cell, nx, ny)
    assert g.start[g.base[1]] == pos.shape[0]  # all of them binned in level 0's cells
    offs, nbr = neighbour_list(pos, rad, pos.shape[0], pos, g)
    assert _listed(offs, nbr, pos.shape[0]) == _brute(pos, rad, pos.shape[0], pos, rad)


# ------------------------------------------------------ summation heights
@pytest.mark.parametrize("name, k, eta", [("cubic_spline", CUBIC_SPLINE, 1.2), ("wendland_c2", WENDLAND_C2, 1.5),
                                          ("cubic_spline", CUBIC_SPLINE, 1.0)])
@pytest.mark.parametrize("dim", [1, 2])
def test_summation_heights_on_calibrated_lattice(name, k, eta, dim):
    """A uniform lattice (dx = 0.1 m, h = 0.7 m) with calibrated volumes
    V = c h dx^d: the Newton-solved summed height equals 0.7 m in the bulk
    (two search radii from the edge; the lists are widened, as in the engine, for
    edge particles whose l outgrows them) to 1e-10 relative (measured <= 1.5e-14), with
    l = eta c^(1/d) dx and the grad-h factor Omega = 1 + l/(d h) sum V dW/dl
    positive."""
    dx, h0 = 0.1, 0.7
    c = lattice_volume_factor(name, dim, eta)
    n1 = 40 if dim == 2 else 200
    idx = (np.arange(n1) + 0.5) * dx
    if dim == 1:
        pos = np.column_stack([idx, np.zeros(n1)])
    else:
        gx, gy = np.meshgrid(idx, idx)
        pos = np.column_stack([gx.ravel(), gy.ravel()])
    n = pos.shape[0]
    V = np.full(n, c * h0 * dx**dim)
    l0 = eta * (V / h0) ** (1.0 / dim)
    margin = 1.25
    for _ in range(6):  # as engine.evaluate: widen the lists while an edge particle's l outgrows them
        l = l0.copy()
        rad = SUPPORT * margin * l
        x0, y0, cell, nx, ny = grid_frame([pos], [rad])
        g = build_grid(pos, rad, x0, y0, cell, nx, ny)
        offs, nbr = neighbour_list(pos, rad, n, pos, g)
        h, om = np.empty(n), np.empty(n)
        bad = sph.summation_heights(pos, V, l, 100.0 * l0, rad / SUPPORT, n, offs, nbr, k, dim, eta, 1e-8, 30,
                                    True, h, om, np.zeros(n, dtype=np.int64))
        if bad == 0:
            break
        margin *= 1.5
    assert bad == 0
    edge = 2 * SUPPORT * 1.25 * l0.max()
    L = n1 * dx
    bulk = np.all((pos[:, :dim] > edge) & (pos[:, :dim] < L - edge), axis=1)
    assert bulk.sum() > 50
    assert np.abs(h[bulk] / h0 - 1.0).max() < 1e-10
    assert np.allclose(l[bulk], eta * c ** (1.0 / dim) * dx, rtol=1e-10)
    assert np.all(om[bulk] > 0.0)


@pytest.mark.parametrize("start", [1e-6, 3e-5, 1e-2])
def test_newton_heights_taylor_step_consistent(start):
    """A jittered 2D lattice (Wendland C2, eta 2, as the 2D default), Newton
    started from l off by ``start`` relative: a last step of at most
    sqrt(tol) = 1e-4 l is taken without a new sum, h carried by Taylor.
    Returned h equals the direct sum at the returned l to 1e-11 relative
    (measured <= 2.5e-14), l solves l = eta (V/h)^(1/d) to 1e-8 (measured <=
    1.5e-9, at a start 3e-5 off) and agrees with a solve at tol 1e-14 to 1e-8
    (measured 1.7e-9); Omega to 1e-7 (measured 1e-9)."""
    rng = np.random.default_rng(3)
    dx, eta, n1 = 0.1, 2.0, 30
    g1 = (np.arange(n1) + 0.5) * dx
    gx, gy = np.meshgrid(g1, g1)
    pos = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(-0.2, 0.2, (n1 * n1, 2)) * dx
    n = pos.shape[0]
    V = np.full(n, 0.5 * dx * dx)
    l_true = np.full(n, eta * dx * math.sqrt(0.5))
    rad = SUPPORT * 4.0 * l_true  # room for the edges' larger l
    g = build_grid(pos, rad, *grid_frame([pos], [rad]))
    offs, nbr = neighbour_list(pos, rad, n, pos, g)
    ref_l = l_true.copy()
    ref_h, ref_om = np.empty(n), np.empty(n)
    args = (np.full(n, 1e3), rad / SUPPORT, n, offs, nbr, WENDLAND_C2, 2, eta)
    sph.summation_heights(pos, V, ref_l, *args, 1e-14, 60, True, ref_h, ref_om, np.zeros(n, dtype=np.int64))
    l = ref_l * (1.0 + start * rng.choice([-1.0, 1.0], n))
    h, om = np.empty(n), np.empty(n)
    assert sph.summation_heights(pos, V, l, *args, 1e-8, 30, True, h, om, np.zeros(n, dtype=np.int64)) == 0
    direct = np.array([sum(V[j] * kernel_w(WENDLAND_C2, 2, float(np.hypot(*(pos[i] - pos[j]))), l[i])
                           for j in nbr[offs[i]:offs[i + 1]]) for i in range(n)])
    assert np.abs(h / direct - 1.0).max() < 1e-11
    assert np.abs(l / (eta * np.sqrt(V / h)) - 1.0).max() < 1e-8
    assert np.abs(l / ref_l - 1.0).max() < 1e-8
    assert np.abs(om - ref_om).max() < 1e-7


# --------------------------------------------------------- local implicit step
RHO_S, RHO_W = 2000.0, 1000.0


@pytest.mark.parametrize("z", [1e-3, 0.1, 1.0, 30.0, 1e4])
def test_local_drag_exact_any_dt(z):
    """Drag only, zero explicit increment (v* = v^n), z = lambda dt from 1e-3
    to 1e4: the mixture momentum m_s v_s + m_w v_w is kept to round-off
    (measured <= 2.6e-16 relative; asserted 1e-14) and the slip decays exactly
    as exp(-z) (measured <= 1.4e-16 relative; asserted 1e-12)."""
    m_s, m_w, k = RHO_S * 0.4, RHO_W * 0.6, 50.0
    lam = k * (1 / m_s + 1 / m_w)
    dt = z / lam
    vs = (0.3, -1.2)
    vw = (1.1, 0.4)
    a, b, c_, d = _solve(m_s, m_w, k, 0.0, 0.0, 0.0, dt, vs[0], vs[1], vs[0], vs[1], vw[0], vw[1], vw[0], vw[1], 0.0, 0.0)
    for comp, (s0, w0, s1, w1) in enumerate([(vs[0], vw[0], a, c_), (vs[1], vw[1], b, d)]):
        p0 = m_s * s0 + m_w * w0
        scale = m_s * abs(s0) + m_w * abs(w0)
        assert abs(m_s * s1 + m_w * w1 - p0) <= 1e-14 * scale
        slip0 = w0 - s0
        expect = slip0 * math.exp(-z)
        assert abs((w1 - s1) - expect) <= 1e-12 * abs(slip0) + 1e-14


def test_local_drag_with_explicit_increment_reaches_terminal_slip():
    """Starting without slip, with a constant explicit acceleration difference
    held over the step and z = 1e3, the slip reaches its terminal value
    (a_w - a_s)/lambda (module doc: exact for a constant increment, up to
    e^-z): measured relative error 3e-14, asserted 1e-12."""
    m_s, m_w, k = RHO_S * 0.4, RHO_W * 0.6, 50.0
    lam = k * (1 / m_s + 1 / m_w)
    z = 1e3
    dt = z / lam
    a_s, a_w = 0.0, 2.0  # m/s^2, explicit accelerations over the step
    a, b, c_, d = _solve(m_s, m_w, k, 0.0, 0.0, 0.0, dt, 0.0, 0.0, a_s * dt, 0.0, 0.0, 0.0, a_w * dt, 0.0, 0.0, 0.0)
    terminal = (a_w - a_s) / lam
    assert abs((c_ - a) / terminal - 1.0) <= 1e-12


def test_local_coulomb_sticks_below_bound_and_slides_above():
    """A solid at rest (single phase, m_s = 800 kg/m^2, F_c = 4000 Pa) with a
    driving increment m_s |v*| below dt F_c stays at exactly 0 (both
    components); above it moves along v* with speed |v*| - dt F_c / m_s (to
    1e-14 relative). Two-phase with drag: the speed lost is dt F_c / m_eff,
    1/m_eff = (m_s + m_w phi_1) / (M m_s)."""
    m_s, Fc, dt = 800.0, 4000.0, 0.01
    bound = dt * Fc / m_s  # 0.05 m/s
    d = np.array([0.6, -0.8])
    for frac in (0.0, 0.3, 0.999999):
        v = frac * bound * d
        out = _solve(m_s, 0.0, 0.0, Fc, 0.0, 0.0, dt, 0.0, 0.0, v[0], v[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert out[0] == 0.0 and out[1] == 0.0
    v = 3.0 * bound * d
    out = _solve(m_s, 0.0, 0.0, Fc, 0.0, 0.0, dt, 0.0, 0.0, v[0], v[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert np.allclose(out[:2], 2.0 * bound * d, rtol=1e-14, atol=0.0)
    # two-phase, both phases at the same velocity (no slip): friction acts on the drag-coupled inertia
    m_w, k = 600.0, 200.0
    M = m_s + m_w
    z = k * (1 / m_s + 1 / m_w) * dt
    phi1 = -math.expm1(-z) / z
    inv_meff = (m_s + m_w * phi1) / (M * m_s)
    u = 0.4
    out = _solve(m_s, m_w, k, Fc, 0.0, 0.0, dt, u, 0.0, u, 0.0, u, 0.0, u, 0.0, 0.0, 0.0)
    assert out[0] == pytest.approx(u - dt * Fc * inv_meff, rel=1e-13)
    # the fluid receives the reaction (1 - phi1)/M of the impulse; mixture momentum loses exactly dt F_c
    assert m_s * out[0] + m_w * out[2] == pytest.approx(M * u - dt * Fc, rel=1e-13)


def test_local_locked_limit_decelerates_mixture():
    """Locked limit (k = 1e12, z = lambda dt = 2.9e7): a column moving at 1 m/s
    decelerates as a whole by dt F_c / (m_s + m_w), both phases. The relative
    deviation is the finite-coupling one, m_w phi_1 / m_s = m_w / (m_s z):
    measured 2.6e-8 (solid) and 3.4e-8 (fluid), asserted below 2 m_w / (m_s z)."""
    m_s, m_w, Fc, dt, k = 800.0, 600.0, 4000.0, 0.01, 1e12
    z = k * (1 / m_s + 1 / m_w) * dt
    u = 1.0
    out = _solve(m_s, m_w, k, Fc, 0.0, 0.0, dt, u, 0.0, u, 0.0, u, 0.0, u, 0.0, 0.0, 0.0)
    dv = dt * Fc / (m_s + m_w)
    tol = 2.0 * m_w / (m_s * z)
    assert abs((u - out[0]) / dv - 1.0) < tol
    assert abs((u - out[2]) / dv - 1.0) < tol
    assert out[1] == 0.0 and out[3] == 0.0


def test_local_coulomb_no_sign_chatter():
    """Zero driving (v* = v^n) on a moving solid: repeated steps reduce its speed
    by exactly dt F_c / m_s per step, bring it to exactly 0 (no overshoot to the
    other sign) and keep it there for 50 more steps. With a drag-coupled
    fluid moving on, the solid stays exactly at 0 once stopped while the fluid
    decays monotonically (its drag on the solid stays below the friction
    bound)."""
    m_s, Fc, dt = 800.0, 4000.0, 0.01
    v = np.array([0.123, -0.077])
    speeds = []
    for _ in range(100):
        out = _solve(m_s, 0.0, 0.0, Fc, 0.0, 0.0, dt, v[0], v[1], v[0], v[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        nv = np.array(out[:2])
        if np.any(nv != 0.0):
            assert np.all(np.sign(nv) == np.sign(v))
        v = nv
        speeds.append(math.hypot(*v))
    speeds = np.array(speeds)
    stop = int(np.nonzero(speeds == 0.0)[0][0])
    assert stop == math.ceil(math.hypot(0.123, 0.077) / (dt * Fc / m_s)) - 1
    assert np.all(speeds[stop:] == 0.0) and stop < 50
    assert np.all(np.diff(speeds) <= 0.0)
    # two-phase: the solid stops and stays stopped; the fluid relaxes
    m_w, k = 600.0, 2000.0
    vs = np.array([0.3, 0.0])
    vw = np.array([0.5, 0.0])
    hist_s, hist_w = [], []
    for _ in range(200):
        a, b, c_, d = _solve(m_s, m_w, k, Fc, 0.0, 0.0, dt, vs[0], vs[1], vs[0], vs[1], vw[0], vw[1], vw[0], vw[1], 0.0, 0.0)
        vs, vw = np.array([a, b]), np.array([c_, d])
        hist_s.append(vs.copy())
        hist_w.append(vw.copy())
    hist_s, hist_w = np.array(hist_s), np.array(hist_w)
    first = int(np.nonzero(np.all(hist_s == 0.0, axis=1))[0][0])
    assert first < 100 and np.all(hist_s[first:] == 0.0)
    assert np.all(hist_w[:, 1] == 0.0) and np.all(np.diff(hist_w[first:, 0]) <= 0.0) and hist_w[-1, 0] >= 0.0


# ------------------------------------------------ Numba threading regression
def _two_phase_setup():
    case = dict(
        dimension=2,
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=20.0)),
                    fluid=dict(density=RHO_W, basal=dict(law="manning", coefficient=0.03))),
        drag=dict(law="anderson", terminal_velocity=1e-2, exponent=1.0),
        initial=[
            dict(region=dict(shape="rectangle", x_min=0.0, x_max=1.0, y_min=0.0, y_max=0.6), h_s=0.3, h_w=0.5,
                 solid_velocity=[0.3, 0.1], fluid_velocity=[0.5, -0.2]),
            dict(region=dict(shape="rectangle", x_min=1.0, x_max=1.6, y_min=0.0, y_max=0.6), h_s=0.6, h_w=0.2),
        ],
        walls=[dict(type="polyline", points=[[-0.5, -0.2], [3.0, -0.2], [3.0, 1.0], [-0.5, 1.0]], closed=True)],
        numerics=dict(particle_spacing=0.04),
        time=dict(end=1.0),
    )
    return lower(Case.model_validate(case))


def _run_steps(threads, nsteps=3):
    previous = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        eng = Engine(_two_phase_setup())
        evs = []
        for _ in range(nsteps):
            ev = eng.evaluate(eng.pos, eng.vel)
            evs.append({k: (e.h.copy(), e.om.copy(), e.l.copy(), e.h_oth.copy(), e.v_oth.copy(), e.acc.copy())
                        for k, e in ev.items()})
            eng.advance(ev, min(eng.dt_cfl(ev), 0.01))
        return evs, {k: v.copy() for k, v in eng.pos.items()}, {k: v.copy() for k, v in eng.vel.items()}
    finally:
        numba.set_num_threads(previous)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs at least 2 Numba threads")
def test_gather_kernels_identical_with_1_and_2_threads():
    """DESIGN.md: writes in prange loops can be lost (writes through NamedTuple
    attributes). Three full steps of a 2D two-phase case with walls (ghosts,
    corners), drag, Coulomb and Manning (about 600 + 600 particles) with 1 and
    with 2 Numba threads: every field the gather kernels write (summation
    heights h, Omega, l; other-phase h and v; accelerations; the local step's
    velocities, hence positions) is bit-identical."""
    e1, p1, v1 = _run_steps(1)
    e2, p2, v2 = _run_steps(2)
    for s1, s2 in zip(e1, e2):
        for k in s1:
            for a, b in zip(s1[k], s2[k]):
                assert np.array_equal(a, b)
    for k in p1:
        assert np.array_equal(p1[k], p2[k]) and np.array_equal(v1[k], v2[k])
    # and the step actually did something
    assert np.abs(p1["solid"] - _two_phase_setup().phases["solid"].pos).max() > 1e-4


def test_splice_rows_replaces_only_the_listed_rows():
    """CSR rows 1 and 3 of a 4-row list replaced; the others unchanged."""
    from debrisflow.numerics.neighbours import splice_rows

    offs = np.array([0, 2, 3, 5, 6], dtype=np.int64)
    nbr = np.array([10, 11, 12, 13, 14, 15], dtype=np.int64)
    rows = np.array([1, 3], dtype=np.int64)
    sub_offs = np.array([0, 3, 4], dtype=np.int64)
    sub_nbr = np.array([20, 21, 22, 23], dtype=np.int64)
    o, n = splice_rows(offs, nbr, rows, sub_offs, sub_nbr)
    assert o.tolist() == [0, 2, 5, 7, 8]
    assert n.tolist() == [10, 11, 20, 21, 22, 13, 14, 23]


def test_kept_neighbour_lists_give_the_fresh_evaluation():
    """engine._reusable: after particles move by 1 % of l the last lists
    still cover every kernel support and are kept; the evaluation (heights,
    Omega, l, other phase's height and velocity, accelerations) equals the
    one with lists built afresh to round-off (the sums run in another
    order). After a move of 30 % of l they are not kept."""
    setup = _two_phase_setup()
    setup.walls_2d = np.empty((0, 4))
    setup.wall_corners = np.empty((0, 2), dtype=np.int64)
    eng = Engine(setup)
    eng.evaluate(eng.pos, eng.vel)
    built = eng._lists
    rng = np.random.default_rng(3)
    l0 = {k: v.copy() for k, v in eng.l.items()}
    moved = {k: eng.pos[k] + 0.01 * eng.l[k][:, None] * rng.uniform(-0.7, 0.7, eng.pos[k].shape) for k in eng.names}
    assert eng._reusable(moved) is not None
    kept = eng.evaluate(moved, eng.vel)
    assert eng._lists is built  # kept, not rebuilt
    for k in eng.names:
        eng.l[k][:] = l0[k]
    eng._lists = None
    fresh = eng.evaluate(moved, eng.vel)
    for k in eng.names:
        for name in ("h", "om", "l", "h_oth", "v_oth", "acc"):
            a, b = getattr(kept[k], name), getattr(fresh[k], name)
            assert np.abs(a - b).max() <= 1e-11 * max(np.abs(b).max(), 1.0), (k, name)
    far = {k: eng.pos[k] + 0.3 * eng.l[k][:, None] * rng.uniform(-1.0, 1.0, eng.pos[k].shape) for k in eng.names}
    assert eng._reusable(far) is None


def test_cross_list_transpose_equals_the_scan():
    """The fluid's cross list as the transpose of the solid's (engine.py, no
    ghosts): the same pairs as a scan from the fluid's side, row by row."""
    from debrisflow.numerics.neighbours import transpose
    rng = np.random.default_rng(21)
    spos, srad = _random_set(rng, 900, 2)
    fpos, frad = _random_set(rng, 1100, 2, spread=8.0)
    frame = grid_frame([spos, fpos], [srad, frad])
    gs, gf = build_grid(spos, srad, *frame), build_grid(fpos, frad, *frame)
    o_s, n_s = neighbour_list(spos, srad, spos.shape[0], fpos, gf)
    o_f, n_f = neighbour_list(fpos, frad, fpos.shape[0], spos, gs)
    o_t, n_t = transpose(o_s, n_s, fpos.shape[0])
    assert np.array_equal(o_t, o_f)
    assert _listed(o_t, n_t, fpos.shape[0]) == _listed(o_f, n_f, fpos.shape[0])
    assert all(np.all(np.diff(n_t[o_t[i]:o_t[i + 1]]) > 0) for i in range(fpos.shape[0]))
    previous = numba.get_num_threads()  # each thread places its block of rows: the same for any number
    try:
        for threads in range(1, min(numba.config.NUMBA_NUM_THREADS, 3) + 1):
            numba.set_num_threads(threads)
            o_k, n_k = transpose(o_s, n_s, fpos.shape[0])
            assert np.array_equal(o_k, o_t) and np.array_equal(n_k, n_t)
    finally:
        numba.set_num_threads(previous)
    o_e, n_e = transpose(np.zeros(1, dtype=np.int64), np.empty(0, dtype=np.int64), 5)  # no rows
    assert np.array_equal(o_e, np.zeros(6)) and n_e.size == 0


def test_first_guess_of_l_follows_the_stages():
    """engine.Engine._guess_l: on a disordered 2D dam break (2,500 particles,
    RK4 at the CFL step, where l changes by up to 3 % in a stage), the guess
    each Newton solve starts from is off the l it converges to by a median
    (over the particles) many times smaller than the last evaluation's l,
    the start before the guess (measured over the evaluations of steps 1-6:
    3.1 to 430 times, median 41; the guess's median at most 5.2e-4, in the
    first steps' transient). Asserted: every evaluation at least 2 times,
    the median one 10 times (a guess that stopped following the stages
    gives 1), the guess's median below 1e-3."""
    case = dict(dimension=2, phases={"fluid": {"density": 1000.0}},
                initial=[dict(region=dict(shape="rectangle", x_min=-2.5, x_max=2.5, y_min=-2.5, y_max=2.5),
                              h_s=0.0, h_w=1.0)],
                numerics=dict(particle_spacing=0.1), time=dict(end=10.0))
    eng = Engine(lower(Case.model_validate(case)))
    eng.pos["fluid"] += 0.02 * np.random.default_rng(8).uniform(-1.0, 1.0, eng.pos["fluid"].shape)
    evaluate = eng.evaluate
    off, off_last = [], []
    last = {}

    def recording(pos, vel, step_start=True):
        guess = eng.l["fluid"].copy()
        out = evaluate(pos, vel, step_start)
        got = eng.l["fluid"]
        if "l" in last:
            off.append(np.median(np.abs(guess / got - 1.0)))
            off_last.append(np.median(np.abs(last["l"] / got - 1.0)))
        last["l"] = got.copy()
        return out

    eng.evaluate = recording
    for _ in range(6):
        ev = eng.evaluate(eng.pos, eng.vel)
        eng.advance(ev, eng.dt_cfl(ev))
    off, off_last = np.array(off[3:]), np.array(off_last[3:])
    ratio = off_last / np.maximum(off, 1e-300)
    assert ratio.min() > 2.0 and np.median(ratio) > 10.0, ratio
    assert off.max() < 1e-3, off


def test_max_distance_equals_numpy():
    """neighbours.max_distance (engine._reusable's motion since a list was
    built) against numpy on random points, and 0 for no points."""
    from debrisflow.numerics.neighbours import max_distance
    rng = np.random.default_rng(4)
    a, b = rng.uniform(-5.0, 5.0, (3001, 2)), rng.uniform(-5.0, 5.0, (3001, 2))
    assert max_distance(a, b) == pytest.approx(float(np.sqrt(((a - b) ** 2).sum(axis=1).max())), rel=1e-15)
    assert max_distance(a[:0], b[:0]) == 0.0


def test_large_arrays_reuse_freed_memory():
    """process.keep_freed_memory: with glibc, an array above its default
    mapping threshold (here 64 MB) freed and allocated again comes back from
    the heap with its old content, not as fresh pages the kernel must zero
    (3 to 8 % of a step at 100,000 particles per phase)."""
    from debrisflow.process import keep_freed_memory
    if not keep_freed_memory():
        pytest.skip("not glibc: malloc's thresholds are not set")
    n = 8 << 20  # 64 MB of float64
    a = np.empty(n)
    a[:] = 7.0
    del a
    b = np.empty(n)
    assert np.count_nonzero(b[1024:] == 7.0) > 0.99 * (n - 1024)


def test_centripetal_load_full_in_friction_bounded_in_pressure():
    """surface_terms on a 30 deg slope, a hollow of curvature Z_xx: at low
    speed the centripetal gravity cos q enters g_n and the pressure gravity
    g_p = g_n cos alike; where it exceeds g cos (a flow meeting a wall) g_n
    keeps all of it (friction) and the pressure at most 2 g cos of it
    (numerics/surface.py, PRESSURE_CENTRIPETAL_MAX); over a crest g_n stops
    at 0."""
    from debrisflow.numerics.surface import PRESSURE_CENTRIPETAL_MAX, surface_terms

    g, t = 9.81, math.tan(math.radians(30.0))
    speeds = np.array([2.0, 40.0, 40.0])
    zxx = np.array([0.1, 0.1, -0.1])
    n = speeds.size
    vel = np.column_stack([speeds, np.zeros(n)])
    zx, zy, zxy, zyy = np.full(n, t), np.zeros(n), np.zeros(n), np.zeros(n)
    cos, gn, gp = np.empty(n), np.empty(n), np.empty(n)
    gt, ginv = np.empty((n, 2)), np.empty((n, 3))
    surface_terms(zx, zy, zxx, zxy, zyy, vel, n, g, True, cos, gn, gp, gt, ginv)
    c = math.cos(math.radians(30.0))
    q = zxx * speeds**2
    assert gn[0] == pytest.approx(g * c + c * q[0]) and gp[0] == pytest.approx(gn[0] * c)
    assert gn[1] == pytest.approx(g * c + c * q[1])  # 17 g: friction takes all of it
    assert gp[1] == pytest.approx((1.0 + PRESSURE_CENTRIPETAL_MAX) * g * c * c)
    assert gn[2] == 0.0 and gp[2] == 0.0
