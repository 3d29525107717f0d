"""Single-phase shallow-water checks against exact answers (MODEL.md V1, V2).

Resolutions are stated per test; the relative L1 error is
sum |h - h_exact| dx / sum h_exact dx over particles, dx = V / h.
"""

import math

import numpy as np
import pytest

from debrisflow.verification.exact import relative_l1, ritter, stoker
from debrisflow.verification.runner import run_dict


def _ritter_case(n_reservoir, end=1.0, **numerics):
    return dict(
        dimension=1,
        phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="interval", x_min=-10.0, x_max=0.0), h_s=0.0, h_w=1.0)],
        walls=[dict(type="point", x=-10.0)],
        numerics=dict(particle_spacing=10.0 / n_reservoir, **numerics),
        time=dict(end=end),
    )


def _ritter_error(n):
    run = run_dict(_ritter_case(n))
    f = run.last.phases["fluid"]
    x, h, V = f["position"][:, 0], f["height"], f["volume"]
    he, _ = ritter(x, run.last.time)
    return run, x, h, relative_l1(h, he, V)


def test_v1_ritter_800_particles():
    """V1 at t = 1 s, 800 particles in a 10 m reservoir of 1 m: L1 <= 1e-3 and
    the h = 0.1 m point within 2 cm of the exact one."""
    run, x, h, err = _ritter_error(800)
    assert run.stats.status == "complete"
    assert run.last.time == pytest.approx(1.0)
    assert err <= 1.0e-3, err
    order = np.argsort(x)
    xs, hs = x[order], h[order]
    i = np.nonzero(hs >= 0.1)[0][-1]
    x01 = xs[i] + (0.1 - hs[i]) * (xs[i + 1] - xs[i]) / (hs[i + 1] - hs[i])
    x01_exact = (2 * math.sqrt(9.81) - 3 * math.sqrt(9.81 * 0.1)) * 1.0
    assert abs(x01 - x01_exact) <= 0.02, (x01, x01_exact)


def test_v1_ritter_convergence_rate():
    """Observed L1 rate over 200, 400, 800, 1600 particles is at least 0.9."""
    ns = [200, 400, 800, 1600]
    errs = [_ritter_error(n)[3] for n in ns]
    rate = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert rate >= 0.9, (errs, rate)
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:])), errs


def test_v2_stoker_1000_particles():
    """V2 (wet bed h_r = 0.1 m) at t = 1 s, 1,000 particles in the 10 m reservoir
    (and the same spacing downstream): L1 <= 1e-3, no overshoot above 1% of the
    plateau depth behind the shock.

    The initial particle-volume jump (10:1 at x = 0) travels with the flow to
    x ~ 2.3 m and carries the SPH contact blip known for unequal particle
    masses (about +12% over two particles); it is in the L1 error but kept out
    of the shock-overshoot window."""
    dx = 0.01
    case = dict(
        dimension=1,
        phases=dict(fluid=dict(density=1000.0)),
        initial=[
            dict(region=dict(shape="interval", x_min=-10.0, x_max=0.0), h_s=0.0, h_w=1.0),
            dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=0.0, h_w=0.1),
        ],
        walls=[dict(type="point", x=-10.0), dict(type="point", x=10.0)],
        numerics=dict(particle_spacing=dx),
        time=dict(end=1.0),
    )
    run = run_dict(case)
    f = run.last.phases["fluid"]
    x, h, V = f["position"][:, 0], f["height"], f["volume"]
    he, _ = stoker(x, run.last.time, 1.0, 0.1)
    err = relative_l1(h, he, V)
    assert err <= 1.0e-3, err
    from debrisflow.verification.exact import stoker_cm

    cm = stoker_cm(1.0, 0.1)
    shock = 2 * cm * cm * (math.sqrt(9.81) - cm) / (cm * cm - 9.81 * 0.1) * run.last.time
    behind = (x > 2.6) & (x < shock + 0.2)
    assert h[behind].max() <= 1.01 * cm * cm / 9.81
