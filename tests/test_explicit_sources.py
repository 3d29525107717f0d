"""numerics.source_terms: explicit, the paper's scheme kept as a benchmark baseline.

Drag and friction go into every Runge-Kutta stage; the time step is limited to
0.9 of the scheme's real-axis stability limit over the drag rate lambda (RK4:
2.785 / lambda). Checked on V4 (uniform two-phase layer, flat, frictionless):
the step is that limit, the slip decays as exp(-lambda t) (RK4's error at
lambda dt = 2.5 per step is the scheme's, stated below), and the mixture momentum
is kept; and a Coulomb block slows down at tan(phi) g.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from debrisflow.numerics.integrators import REAL_AXIS_LIMIT
from debrisflow.physics.drag import anderson
from debrisflow.verification.runner import run_dict

RHO_S, RHO_W = 2000.0, 1000.0


def test_explicit_drag_step_limit_and_relaxation():
    """V_T = 1e-2 m/s: lambda = 1,145 1/s in the layer; dt = 0.9 * 2.785 / lambda_max
    (within 5 % of the interior's); after 20 steps of 0.94 of that the slip is
    R(z)^20 of the initial one, R the RK4 amplification
    factor at z = lambda dt (to 1e-3), far from the exact exp(-lambda t), and
    the mixture momentum is kept to 5e-3 of its scale (measured 1.9e-3: with
    interpolated velocities the drag forces do not cancel pair by pair)."""
    hs, hw = 0.4, 0.6
    n = hw / (hs + hw)
    vt = 1e-2
    lam = anderson(n, RHO_S, RHO_W, 9.81, vt, 1.0) * (1 / (RHO_S * (1 - n)) + 1 / (RHO_W * n))
    vw = 1.0
    vs = -RHO_W * hw * vw / (RHO_S * hs)  # zero mixture momentum: no waves
    dt = 0.9 * REAL_AXIS_LIMIT["rk4"] / lam

    def case(end, dt_max):
        return dict(
            dimension=1,
            phases=dict(solid=dict(density=RHO_S), fluid=dict(density=RHO_W)),
            drag=dict(law="anderson", terminal_velocity=vt, exponent=1.0),
            initial=[dict(region=dict(shape="interval", x_min=-5.0, x_max=5.0), h_s=hs, h_w=hw,
                          solid_velocity=[vs], fluid_velocity=[vw])],
            numerics=dict(particle_spacing=0.1, integrator="rk4", source_terms="explicit", cfl=1.4, dt_max=dt_max),
            time=dict(end=end, snapshot_times=[]))

    # the step is set by the largest lambda: the layer's ends, where the summation
    # porosity differs a little, have a lambda up to 5 % above the interior's
    limit = run_dict(case(5 * dt, 1.0)).stats.dt_max
    assert 0.95 * dt <= limit <= dt * (1 + 1e-9)
    # 20 equal steps of 0.94 dt (below that limit) for the decay
    dt_run = 0.94 * dt
    run = run_dict(case(20 * dt_run * (1 + 1e-9), dt_run))
    assert run.stats.steps == 20 and run.stats.dt_min == pytest.approx(dt_run, rel=1e-6)
    s, w = run.last.phases["solid"], run.last.phases["fluid"]
    mid = np.abs(s["position"][:, 0]) < 3.0
    slip = np.median(w["velocity"][np.abs(w["position"][:, 0]) < 3.0, 0]) - np.median(s["velocity"][mid, 0])
    z = lam * dt_run
    R = 1 - z + z**2 / 2 - z**3 / 6 + z**4 / 24
    assert slip == pytest.approx((vw - vs) * R**20, rel=1e-3)
    # the exact slip exp(-lambda t) = exp(-47) is 1e-20: explicit drag near its
    # stability limit keeps R(2.36) = 0.57 of the slip per step (the implicit step: exp(-z))
    assert slip > 1e3 * (vw - vs) * math.exp(-lam * run.last.time)
    mom = RHO_S * (s["volume"] * s["velocity"][:, 0]).sum() + RHO_W * (w["volume"] * w["velocity"][:, 0]).sum()
    scale = RHO_W * (w["volume"]).sum() * vw
    assert abs(mom) <= 5e-3 * scale  # measured 1.9e-3: the drag pairs interpolated velocities (ends of the layer)


def test_explicit_coulomb_deceleration():
    """A dry block sliding at 2 m/s on a flat bed, Coulomb 30 deg: after 0.1 s
    its speed is 2 - tan(30) g 0.1 = 1.4336 m/s (to 1e-6 in the interior)."""
    run = run_dict(dict(
        dimension=1,
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=30.0))),
        initial=[dict(region=dict(shape="interval", x_min=-5.0, x_max=5.0), h_s=1.0, h_w=0.0, velocity=[2.0])],
        numerics=dict(particle_spacing=0.1, integrator="rk4", source_terms="explicit"),
        time=dict(end=0.1)))
    s = run.last.phases["solid"]
    mid = np.abs(s["position"][:, 0] - 0.2) < 2.0
    expect = 2.0 - math.tan(math.radians(30.0)) * 9.81 * 0.1
    assert np.abs(s["velocity"][mid, 0] - expect).max() <= 1e-6


@pytest.mark.parametrize("phase", ["solid", "fluid"])
def test_explicit_and_local_sources_agree_on_a_dtm(tmp_path, phase):
    """A layer sliding down a 30 deg plane given as a DTM, with the |v|^2 law
    of the phase (Voellmy xi = 200 m/s^2 on the solid, Manning n = 0.05 on the
    fluid): ``numerics.source_terms: explicit`` and the default local step
    give the same mean speed at t = 3 s within 1 % (measured 0.3 % solid, 0.7 %
    fluid; before the two shared one function, basal_laws, the explicit terms
    on a DTM lacked the local step's 1/cos(theta) and surface speed: 5.9 % and
    10.6 % faster)."""
    from debrisflow.terrain import generated, inclined_plane, write_geotiff

    write_geotiff(tmp_path / "plane.tif", generated(inclined_plane(30.0), (-5.0, 80.0), (-12.0, 12.0), 1.0))
    phases = ({"solid": {"density": RHO_S, "basal": {"law": "voellmy", "friction_angle_deg": 10.0,
                                                       "turbulence": 200.0}, "basal_normal_stress": "total"}}
              if phase == "solid" else {"fluid": {"density": RHO_W, "basal": {"law": "manning", "coefficient": 0.05}}})
    heights = {"h_s": 1.0, "h_w": 0.0} if phase == "solid" else {"h_s": 0.0, "h_w": 1.0}
    speeds = {}
    for sources in ("implicit", "explicit"):
        case = {"dimension": 2, "bed": {"type": "dtm", "file": "plane.tif", "curvature": False}, "phases": phases,
                "initial": [{"region": {"shape": "rectangle", "x_min": 0.0, "x_max": 12.0, "y_min": -6.0,
                                        "y_max": 6.0}, **heights}],
                "numerics": {"particle_spacing": 1.0, "source_terms": sources, "splitting": {"enabled": False}},
                "time": {"end": 3.0, "snapshot_interval": 3.0}}
        run = run_dict(case, base_dir=tmp_path)
        last = run.snapshots[-1].phases[phase]
        speeds[sources] = float(np.average(last["speed"], weights=last["volume"]))
    assert speeds["implicit"] > 5.0
    assert speeds["explicit"] == pytest.approx(speeds["implicit"], rel=0.01), speeds
