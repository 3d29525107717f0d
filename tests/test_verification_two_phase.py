"""Two-phase and friction checks against exact answers (MODEL.md V3, V4, V5, V7, V9)."""

import math

import numpy as np
import pytest

from debrisflow.physics.drag import anderson
from debrisflow.verification.exact import RIEMANN_41, mangeney, relative_l1, riemann_41
from debrisflow.verification.runner import run_dict

RHO_S, RHO_W = 2000.0, 1000.0


def riemann_41_case(dx=0.02, end=2.0):
    p = RIEMANN_41
    return dict(
        dimension=1,
        phases=dict(solid=dict(density=RHO_S), fluid=dict(density=RHO_W)),
        drag=dict(law="anderson", terminal_velocity=1e-3, exponent=1.0),
        initial=[
            dict(region=dict(shape="interval", x_min=-10.0, x_max=0.0), h_s=p["hs_L"], h_w=p["hw_L"]),
            dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=p["hs_R"], h_w=p["hw_R"]),
        ],
        walls=[dict(type="point", x=-10.0), dict(type="point", x=10.0)],
        numerics=dict(particle_spacing=dx),
        time=dict(end=end),
    )


@pytest.fixture(scope="module")
def v5_run():
    return run_dict(riemann_41_case())


def _v5_errors(snap):
    """{phase: (L1 of the flow depth at its particles, L1 of its own height)}."""
    out = {}
    for phase, frac in (("solid", lambda n: 1 - n), ("fluid", lambda n: n)):
        f = snap.phases[phase]
        x = f["position"][:, 0]
        he, ne = riemann_41(x, snap.time)
        out[phase] = (relative_l1(f["flow_depth"], he, f["volume"] * f["flow_depth"] / f["height"]),
                      relative_l1(f["height"], he * frac(ne), f["volume"]))
    return out


def test_v5_riemann_errors(v5_run):
    """V5 at t = 2 s with 1,000 particles per phase (dx = 0.02 m over 20 m):
    relative L1 error of the flow depth <= 2e-3, of h_s and h_w <= 5e-3
    (measured 7.9e-4 / 6.2e-4 at the solid / fluid particles, h_s 1.4e-3, h_w
    2.0e-3)."""
    snap = v5_run.last
    assert snap.time == pytest.approx(2.0)
    assert all(f["volume"].size <= 1000 for f in snap.phases.values())
    for phase, (l1_h, l1_own) in _v5_errors(snap).items():
        assert l1_h <= 2.0e-3, phase
        assert l1_own <= 5.0e-3, phase


def test_v5_meets_its_targets_with_half_the_particles():
    """With the drag's slip formed consistently (numerics/local_step.py) 500
    particles per phase (dx = 0.04 m) already meet V5's targets: measured
    flow depth 1.6e-3 / 1.1e-3 at the solid / fluid particles, h_s 2.4e-3,
    h_w 3.7e-3 (292 steps; 1,000 particles per phase were needed before)."""
    run = run_dict(riemann_41_case(dx=0.04))
    errs = _v5_errors(run.last)
    assert all(f["volume"].size == 500 for f in run.last.phases.values())
    for phase, (l1_h, l1_own) in errs.items():
        assert l1_h <= 2.0e-3 and l1_own <= 5.0e-3, (phase, errs)


def test_v5_no_overshoot_at_shock(v5_run):
    """Between the left shock and the contact the depth never exceeds the exact
    star state by more than 0.5%."""
    snap = v5_run.last
    t = snap.time
    p = RIEMANN_41
    for phase in ("solid", "fluid"):
        f = snap.phases[phase]
        x = f["position"][:, 0]
        window = (x > p["shock"] * t - 0.5) & (x < p["contact"] * t - 0.2)
        assert f["flow_depth"][window].max() <= 1.005 * p["h_star_L"]


def test_v5_keeps_buoyancy(v5_run):
    """The contact separates two star depths 1.2667 and 1.1421 m; a code that lost
    the grad-n term would show a single state 1.20383 m there instead."""
    f = v5_run.last.phases["fluid"]
    x, h = f["position"][:, 0], f["flow_depth"]
    left = (x > -3.0) & (x < -1.8)
    right = (x > 0.0) & (x < 4.0)
    assert abs(np.median(h[left]) - RIEMANN_41["h_star_L"]) < 2e-3
    assert abs(np.median(h[right]) - RIEMANN_41["h_star_R"]) < 2e-3


def test_v9_mass_of_each_phase(v5_run):
    """V9: without erosion each phase's mass is conserved to round-off."""
    first, last = v5_run.snapshots[0], v5_run.last
    for phase in ("solid", "fluid"):
        m0 = first.phases[phase]["volume"].sum()
        m1 = last.phases[phase]["volume"].sum()
        assert abs(m1 - m0) <= 1e-12 * m0


def test_v3_granular_dam_break_on_incline():
    """V3 (Mangeney et al. 2000): 22 deg slope, 21 deg friction, h0 = 1 m, t = 5 s,
    1D with dx = 0.05 m (1,000 particles in a 50 m reservoir, long enough that its
    back does not disturb the window): relative L1 error <= 2e-3 over the
    rarefaction, the front and 5 m of plateau behind them."""
    th, de, h0 = 22.0, 21.0, 1.0
    run = run_dict(dict(
        dimension=1,
        bed=dict(type="inclined_plane", angle_deg=th),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=de))),
        initial=[dict(region=dict(shape="interval", x_min=-50.0, x_max=0.0), h_s=h0, h_w=0.0)],
        numerics=dict(particle_spacing=0.05),
        time=dict(end=5.0),
    ))
    snap = run.last
    f = snap.phases["solid"]
    s = f["surface_position"][:, 0]
    he, ue = mangeney(s, snap.time, th, de, h0)
    g = 9.81
    m = g * math.sin(math.radians(th)) - g * math.cos(math.radians(th)) * math.tan(math.radians(de))
    c0 = math.sqrt(g * h0 * math.cos(math.radians(th)))
    window = s - 0.5 * m * snap.time**2 > -c0 * snap.time - 5.0
    assert relative_l1(f["height"], he, f["volume"], window) <= 2.0e-3
    # map coordinates are the horizontal projection of the along-slope ones
    assert np.allclose(f["position"][:, 0], s * math.cos(math.radians(th)))


def _v4_case(dt_factor):
    hs, hw = 0.4, 0.6
    n = hw / (hs + hw)
    lam = anderson(n, RHO_S, RHO_W, 9.81, 1e-3, 1.0) * (1 / (RHO_S * (1 - n)) + 1 / (RHO_W * n))
    vw = 1.0
    vs = -RHO_W * hw * vw / (RHO_S * hs)  # zero mixture momentum: no waves
    dt = dt_factor / lam
    end = 3 * dt
    case = dict(
        dimension=1,
        phases=dict(solid=dict(density=RHO_S), fluid=dict(density=RHO_W)),
        drag=dict(law="anderson", terminal_velocity=1e-3, exponent=1.0),
        initial=[dict(region=dict(shape="interval", x_min=-5.0, x_max=5.0), h_s=hs, h_w=hw,
                      solid_velocity=[vs], fluid_velocity=[vw])],
        numerics=dict(particle_spacing=0.1, dt_max=dt, integrator="rk4", cfl=1.4),  # dt_max binds
        time=dict(end=end, snapshot_interval=dt),
    )
    return case, lam, vw - vs, dt


@pytest.mark.parametrize("dt_factor", [0.1, 1.0, 100.0])
def test_v4_drag_relaxation_any_step(dt_factor):
    """V4: the slip v_w - v_s decays as exp(-lambda t) and the mixture momentum
    stays constant, to 1e-3 relative, with dt = 0.1, 1 and 100 / lambda."""
    case, lam, slip0, dt = _v4_case(dt_factor)
    run = run_dict(case)
    assert run.stats.dt_max == pytest.approx(dt)
    p0 = RHO_W * 0.6 * 10.0 * 1.0  # fluid momentum scale (kg m/s per m)
    for snap in run.snapshots[1:]:
        S, F = snap.phases["solid"], snap.phases["fluid"]
        mid = np.abs(S["position"][:, 0]) < 3.0
        slip = F["velocity"][mid, 0].mean() - S["velocity"][mid, 0].mean()
        assert abs(slip / slip0 - math.exp(-lam * snap.time)) <= 1e-3
        mom = RHO_S * np.sum(S["volume"] * S["velocity"][:, 0]) + RHO_W * np.sum(F["volume"] * F["velocity"][:, 0])
        assert abs(mom) <= 1e-3 * p0


@pytest.mark.parametrize("angle", [0.0, 10.0])
def test_v7_heap_at_rest(angle):
    """V7 (granular heap at rest): a parabolic heap 0.5 m high and 10 m long
    (surface slope at most 0.2) with 30 deg friction, on a flat bed and on a
    10 deg plane (tan 10 + 0.2 < tan 30), stays exactly at rest: zero velocity
    and zero displacement after 10 s."""
    run = run_dict(dict(
        dimension=1,
        bed=dict(type="inclined_plane", angle_deg=angle),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=30.0))),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=0.5, h_w=0.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=0.05),
        time=dict(end=10.0),
    ))
    first, last = run.snapshots[0].phases["solid"], run.last.phases["solid"]
    assert np.abs(last["velocity"]).max() < 1e-6
    assert np.array_equal(first["position"], last["position"])


def test_v7_lake_at_rest_between_walls():
    """A still lake between two walls on a flat bed stays still (velocities at
    round-off) for 10 s."""
    run = run_dict(dict(
        dimension=1,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=25.0), h_s=0.0, h_w=0.5)],
        walls=[dict(type="point", x=0.0), dict(type="point", x=25.0)],
        numerics=dict(particle_spacing=0.1),
        time=dict(end=10.0),
    ))
    assert np.abs(run.last.phases["fluid"]["velocity"]).max() < 1e-6
