"""2D checks against exact answers and invariants (MODEL.md V6, V7, V9, V1 in a
channel), and the 2D wall regression.

Resolutions are stated per test. The relative L1 error is
sum |h - h_exact| A / sum h_exact A over particles, A = V / h their plan area.
Tolerances are the measured values (in the docstrings, for the code as of
this file) with margin.
"""

import math

import numpy as np
import pytest

from debrisflow.diagnostics import fronts
from debrisflow.verification.exact import paraboloid, relative_l1, ritter
from debrisflow.verification.runner import run_dict

G = 9.81
RHO_S, RHO_W = 2000.0, 1000.0


# ------------------------------------------------------------------ V6
@pytest.fixture(scope="module")
def v6_run():
    return run_dict(dict(
        dimension=2,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=1.0), h_s=0.0, h_w=1.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=0.025),
        time=dict(end=0.5),
    ))


def test_v6_paraboloid_depth(v6_run):
    """V6 radial paraboloid (R0 = 1 m, h0 = 1 m, fluid, flat, frictionless) at
    t = 0.5 s with 5,027 particles on rings of spacing 0.025 m: relative L1
    error of the depth measured 4.3e-3 (1.4e-3 of it already at t = 0 from the
    ring seeding), asserted <= 6e-3; at 0.05 m (1,257 particles) it is 7.6e-3.
    The radial velocity is within 1% of the largest exact one (measured
    0.36%)."""
    snap = v6_run.last
    assert v6_run.stats.status == "complete"
    assert snap.time == pytest.approx(0.5)
    f = snap.phases["fluid"]
    assert 4900 <= f["volume"].size <= 5200
    x = f["position"]
    r = np.hypot(x[:, 0], x[:, 1])
    he, ue, R = paraboloid(r, snap.time)
    assert relative_l1(f["height"], he, f["volume"]) <= 6.0e-3
    ur = (x * f["velocity"]).sum(axis=1) / np.maximum(r, 1e-12)
    u_max = 2 * G * 1.0 * snap.time / R  # R'(t): the exact speed at the margin
    assert np.abs(ur - ue).max() <= 0.01 * u_max


def test_v6_paraboloid_margin(v6_run):
    """R(t) = sqrt(R0^2 + 2 g h0 t^2) = 2.4300 m at t = 0.5 s. The outermost
    particle lags it (it carries the thin tip's share of volume), measured
    2.383 m = R (1 - 1.9%); asserted within [R - 3.5%, R]. The 1 cm contour
    (largest r with h >= 0.01 m, exact 2.357 m) measured 2.338 m, asserted
    within 5 cm."""
    f = v6_run.last.phases["fluid"]
    r = np.hypot(f["position"][:, 0], f["position"][:, 1])
    _, _, R = paraboloid(np.zeros(1), v6_run.last.time)
    assert R == pytest.approx(math.sqrt(1.0 + 2 * G * 0.25))
    assert R * (1 - 0.035) <= r.max() <= R
    r01 = R * math.sqrt(1.0 - 0.01 * R * R)  # h = h0 (R0/R)^2 (1 - r^2/R^2) = 0.01
    assert abs(r[f["height"] >= 0.01].max() - r01) <= 0.05


# ------------------------------------------------------------------ V7
@pytest.mark.parametrize("split_edge, end", [(False, 10.0), (True, 2.0)])
def test_v7_lake_at_rest_in_closed_box(split_edge, end):
    """A lake 1 m deep in a closed 2 x 1 m box (one closed polyline, corner
    ghosts), dx = 0.05 m (800 particles): after 10 s the velocities are below
    1e-6 m/s (measured 1.6e-14) and the heights equal 1 m within 1e-6
    (measured 3e-15). With the bottom edge split into two collinear segments
    (a vertex at x = 1 m, 2 s) the same holds (measured 2e-14 m/s, 2e-15 m):
    before the half-open foot test of the ghosts, the particles by that vertex
    were mirrored twice (and onto themselves by a corner ghost), h = 2.01 m."""
    pts = [[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]]
    if split_edge:
        pts.insert(1, [1.0, 0.0])
    run = run_dict(dict(
        dimension=2,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="rectangle", x_min=0.0, x_max=2.0, y_min=0.0, y_max=1.0), h_s=0.0, h_w=1.0)],
        walls=[dict(type="polyline", points=pts, closed=True)],
        numerics=dict(particle_spacing=0.05),
        time=dict(end=end, snapshot_interval=end),
    ))
    assert run.stats.status == "complete"
    for snap in run.snapshots:
        f = snap.phases["fluid"]
        assert f["volume"].size == 800
        assert np.abs(f["velocity"]).max() < 1e-6
        assert np.abs(f["height"] - 1.0).max() < 1e-6


def _heap(angle, dx, end):
    return run_dict(dict(
        dimension=2,
        bed=dict(type="inclined_plane", angle_deg=angle),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=30.0))),
        initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=5.0), h_s=0.5, h_w=0.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=dx),
        time=dict(end=end),
    ))


@pytest.mark.parametrize("angle, dx", [(0.0, 0.25), (10.0, 0.25), (0.0, 0.125)])
def test_v7_heap_at_rest_2d(angle, dx):
    """V7 granular heap in 2D: a paraboloid of solid, radius 5 m, height 0.5 m
    (surface slope at most 0.2), Coulomb 30 deg, on a flat bed and on a 10 deg
    plane (tan 10 + 0.2 = 0.38 < tan 30 = 0.58): after 5 s zero velocity and
    unchanged positions, exactly. dx = 0.25 m (1,257 particles) on both beds,
    0.125 m (5,027) on the flat bed.

    Resolution limit (see the xfail below): the ring seeding puts 3 particles
    on the innermost ring; there the summed height is 8% above the intended
    one and the spurious pressure acceleration is about 0.08 g h0 / l, i.e.
    growing as 1/dx: 4.2 m/s^2 at dx = 0.25 m, 4.9 at 0.125 m (the exact
    slope gives 0.02 m/s^2 there), against a friction bound of
    g cos(theta) tan 30 = 5.6 m/s^2 from which the slope takes 1.7 on the
    10 deg plane."""
    run = _heap(angle, dx, 5.0)
    assert run.stats.status == "complete"
    first, last = run.snapshots[0].phases["solid"], run.last.phases["solid"]
    assert np.all(last["velocity"] == 0.0)
    assert np.array_equal(first["position"], last["position"])


def test_v7_heap_at_rest_2d_fine_on_incline():
    """The same heap on the 10 deg plane at dx = 0.125 m stays exactly at rest.
    (With three particles on the innermost ring and none at the centre, as the
    ring seeding once had, one of them slid 5.8 mm: the summed height there was
    8% high.)"""
    run = _heap(10.0, 0.125, 0.5)
    first, last = run.snapshots[0].phases["solid"], run.last.phases["solid"]
    assert np.array_equal(first["position"], last["position"])


# ------------------------------------------------------- V9 mass, momentum
def _two_phase_case(mode, end):
    """Two blocks of different composition (the left and right states of case
    4.1), one a rectangle and one a skewed quadrilateral, so that no symmetry
    makes the momentum vanish: dx = 0.05 m, 434 particles per phase."""
    case = dict(
        dimension=2,
        phases=dict(solid=dict(density=RHO_S), fluid=dict(density=RHO_W)),
        initial=[
            dict(region=dict(shape="rectangle", x_min=-1.0, x_max=0.0, y_min=0.0, y_max=0.6), h_s=0.32, h_w=0.72),
            dict(region=dict(shape="polygon", vertices=[[0.0, 0.1], [0.8, 0.0], [1.0, 0.7], [0.0, 0.5]]),
                 h_s=0.84, h_w=0.54),
        ],
        numerics=dict(particle_spacing=0.05),
        time=dict(end=end, snapshot_interval=end / 4),
    )
    if mode in ("box", "box_drag"):
        case["walls"] = [dict(type="polyline", points=[[-1.5, -0.5], [1.5, -0.5], [1.5, 1.0], [-1.5, 1.0]],
                              closed=True)]
    if mode == "box_drag":
        case["drag"] = dict(law="anderson", terminal_velocity=1e-3, exponent=1.0)
        case["phases"]["solid"]["basal"] = dict(law="coulomb", friction_angle_deg=20.0)
    if mode == "free":
        case["numerics"]["cross_gradient"] = "conservative"
    if mode == "free_consistent":
        case["numerics"]["cross_gradient"] = "consistent"
    if mode == "fluid_only":
        case["phases"] = dict(fluid=dict(density=RHO_W))
        for reg in case["initial"]:
            reg["h_s"] = 0.0
    return case


@pytest.mark.parametrize("mode", ["box", "box_drag"])
def test_v9_2d_volume_of_each_phase(mode):
    """V9 in 2D: a two-phase dam break in a closed 3 x 1.5 m box, without drag
    and friction, and with Anderson drag (V_T = 1e-3 m/s) and Coulomb 20 deg,
    0.5 s (the waves reach the walls): each phase's total volume is constant
    to 1e-12 relative (measured 0)."""
    run = run_dict(_two_phase_case(mode, 0.5))
    assert run.stats.status == "complete"
    first = run.snapshots[0].phases
    for snap in run.snapshots[1:]:
        for k in ("solid", "fluid"):
            v0, v1 = first[k]["volume"].sum(), snap.phases[k]["volume"].sum()
            assert abs(v1 - v0) <= 1e-12 * v0


def _momenta(snap, rho):
    return {k: rho[k] * (p["volume"][:, None] * p["velocity"]).sum(axis=0) for k, p in snap.phases.items()}


@pytest.mark.parametrize("mode", ["fluid_only", "free"])
def test_v9_2d_momentum_free_spreading(mode):
    """Free spreading (no walls, drag or friction), 0.3 s: the own-phase
    pressure and viscosity sums are pairwise antisymmetric, so a single phase
    keeps its momentum to round-off: measured 1e-16 of the scale
    M sqrt(g h_max) (M the total mass), asserted 1e-13. With two phases the
    cross terms -kappa g_n grad h_other exchange momentum between the phases
    (buoyancy: each phase's momentum reaches 1.9% of the scale, equal and
    opposite) and, in their conservative form (numerics.cross_gradient), cancel
    pair by pair in the mixture, whose momentum stays at round-off: measured
    1.5e-16, asserted 1e-13."""
    run = run_dict(_two_phase_case(mode, 0.3))
    assert run.stats.status == "complete"
    rho = {"solid": RHO_S, "fluid": RHO_W}
    first = run.snapshots[0].phases
    scale = sum(rho[k] * p["volume"].sum() for k, p in first.items()) * math.sqrt(G * 1.38)
    exchanged = 0.0
    for snap in run.snapshots[1:]:
        P = _momenta(snap, rho)
        assert np.abs(sum(P.values())).max() <= 1e-13 * scale
        if mode == "free":
            exchanged = max(exchanged, np.abs(P["solid"]).max() / scale)
    if mode == "free":
        assert exchanged > 1e-3  # the test is not trivial: the phases do exchange momentum


def test_v9_2d_momentum_consistent_cross_gradient():
    """The same free spreading with the consistent cross gradient (the default
    without drag): no longer pairwise antisymmetric, the mixture momentum drifts
    by the lattice error of the kernel-gradient sums only: measured 2.1e-3 of
    the scale after 0.3 s, asserted 5e-3."""
    run = run_dict(_two_phase_case("free_consistent", 0.3))
    rho = {"solid": RHO_S, "fluid": RHO_W}
    first = run.snapshots[0].phases
    scale = sum(rho[k] * p["volume"].sum() for k, p in first.items()) * math.sqrt(G * 1.38)
    drift = max(np.abs(sum(_momenta(s, rho).values())).max() for s in run.snapshots[1:]) / scale
    assert drift <= 5e-3


# ------------------------------------------------- V1 in a channel (2D)
@pytest.fixture(scope="module")
def channel_run():
    return run_dict(dict(
        dimension=2,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="rectangle", x_min=-10.0, x_max=0.0, y_min=0.0, y_max=0.5), h_s=0.0,
                      h_w=1.0)],
        walls=[dict(type="polyline", points=[[20.0, 0.0], [-10.0, 0.0], [-10.0, 0.5], [20.0, 0.5]])],
        numerics=dict(particle_spacing=0.05),
        time=dict(end=1.0),
    ))


def test_v1_channel_dam_break(channel_run):
    """Ritter in a 0.5 m channel: reservoir [-10, 0] x [0, 0.5] m, h0 = 1 m,
    walls along y = 0, y = 0.5 and x = -10 (one polyline, corner ghosts),
    dx = 0.05 m (2,000 particles), t = 1 s, against the 1D Ritter depth.

    In 2D the kernels are isotropic, but the flow stretches the particles
    along x only, so at the tip their x-spacing outgrows the support, they
    lose their x-neighbours and coast: without splitting the leading
    particles, still 0.14 m deep, stall at 4.06 m (L1 9.9e-3). With the 2D
    defaults (Wendland C2, smoothing ratio 2.0, splitting of the stretched
    leading particles: 50 split) measured: relative L1 7.3e-3 (asserted
    <= 9e-3), 1.8e-3 in the rarefaction x < 0 (asserted <= 3e-3), the 1 cm
    front at 5.29 m against 5.32 m exact (asserted within 3 %), the last
    particle deeper than 0.1 m at 3.44 m against the exact 3.29 m (asserted
    within 0.3 m). benchmarks/results/channel_front_2d.md compares kernels,
    ratios and splitting."""
    snap = channel_run.last
    assert channel_run.stats.status == "complete"
    f = snap.phases["fluid"]
    x, h, V = f["position"][:, 0], f["height"], f["volume"]
    he, _ = ritter(x, snap.time)
    assert relative_l1(h, he, V) <= 9.0e-3
    assert relative_l1(h, he, V, x < 0.0) <= 3.0e-3
    x01_exact = (2 * math.sqrt(G) - 3 * math.sqrt(G * 0.1)) * snap.time
    assert abs(x[h >= 0.1].max() - x01_exact) <= 0.3
    x001_exact = (2 * math.sqrt(G) - 3 * math.sqrt(G * 0.01)) * snap.time
    front = fronts(f["position"][:, :1], h, V, np.array([1.0]), 0.01)[1]
    assert abs(front / x001_exact - 1.0) <= 0.03, front
    y = f["position"][:, 1]
    assert y.min() >= 0.0 and y.max() <= 0.5 and x.min() >= -10.0


def test_walls_hold_at_unjoined_corners():
    """Regression of the wall leak: the channel with its three walls as
    separate polylines (no corner ghosts at the back corners) and
    smoothing_ratio 1.5. A corner particle, pushed diagonally into the corner,
    left through the quadrant outside both walls; the old enforce tested each
    segment once against the start of the step, and the crossing of the
    second wall's line lay beyond that segment's end, so only one coordinate
    was reflected: particles flew off to y = -2 m by t = 1 s while walls.enforce
    reported the crossings as corrected. Now the path is reflected across the
    walls in the order it meets them (tests/test_walls.py covers that
    directly), and segments of different polylines that share an end point now
    make a corner with its double-mirror ghosts, so the corner particles are no
    longer pushed out: after 0.3 s every particle is inside and none crossed."""
    run = run_dict(dict(
        dimension=2,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="rectangle", x_min=-10.0, x_max=0.0, y_min=0.0, y_max=0.5), h_s=0.0,
                      h_w=1.0)],
        walls=[dict(type="polyline", points=[[-10.0, 0.0], [20.0, 0.0]]),
               dict(type="polyline", points=[[-10.0, 0.5], [20.0, 0.5]]),
               dict(type="polyline", points=[[-10.0, 0.0], [-10.0, 0.5]])],
        numerics=dict(particle_spacing=0.05, smoothing_ratio=1.5),
        time=dict(end=0.3, snapshot_interval=0.05),
    ))
    assert run.stats.status == "complete"
    assert "wall crossings corrected" not in run.stats.message
    for snap in run.snapshots:
        p = snap.phases["fluid"]["position"]
        assert p[:, 1].min() >= 0.0 and p[:, 1].max() <= 0.5 and p[:, 0].min() >= -10.0, snap.time
