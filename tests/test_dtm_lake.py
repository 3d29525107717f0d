"""Lakes at rest on a DTM (MODEL.md V7, in 2D) and the vertical (Saint-Venant) pressure.

A lake of free surface 0.5 m in a walled 24 m x 9 m box over a smooth bump
(Z = 0.2 exp(-r^2 / 1.5^2), r from (10, 0), on a DTM of 0.1 m cells), filled
with ``surface_elevation: 0.5`` at dx = 0.25 m (3,456 particles).

* ``bed.pressure: vertical`` (well-balanced difference form, sph.surface_gradient_rhs):
  the summation heights are matched to 0.5 - Z at the particles (to 1.5e-7
  m here) and the lake stays at rest: measured max |v| 2.8e-8 m/s at t = 5 s.
* ``bed.pressure: bed_normal`` (Savage-Hutter, the default): its steady state
  over a sloping bed is not the horizontal lake (grad H = -(1 + |grad Z|^2)
  grad Z), so the lake moves: measured 5.7e-3 m/s. This is the documented
  reason for the option, pinned here.
* The renormalised difference form is accurate for moving water too: V6
  (radial paraboloid) on a flat DTM, relative L1 3.0e-3 at dx = 0.025 m
  (the conservative bed_normal form: 3.7e-3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from debrisflow.terrain import generated, write_geotiff
from debrisflow.verification.exact import paraboloid, relative_l1
from debrisflow.verification.runner import run_dict


def _bump(X, Y):
    return 0.2 * np.exp(-((X - 10.0) ** 2 + Y**2) / 1.5**2)


def _lake(pressure, end):
    return dict(
        dimension=2,
        # smoothing 0: the well-balancing is checked over the bump as given (the
        # flow-scale Gaussian would flatten it to 0.1 m at this spacing)
        bed=dict(type="dtm", file="bump.tif", pressure=pressure, smoothing=0.0),
        phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="rectangle", x_min=0.5, x_max=24.5, y_min=-4.5, y_max=4.5),
                      surface_elevation=0.5, porosity=1.0)],
        walls=[dict(type="polyline", points=[[0.5, -4.5], [24.5, -4.5], [24.5, 4.5], [0.5, 4.5]], closed=True)],
        numerics=dict(particle_spacing=0.25, threads=1),
        time=dict(end=end, snapshot_interval=end / 2),
    )


@pytest.fixture(scope="module")
def bump_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("lake")
    write_geotiff(d / "bump.tif", generated(_bump, (0.0, 25.0), (-5.0, 5.0), 0.1))
    return d


def test_lake_over_a_bump_stays_at_rest_with_vertical_pressure(bump_dir):
    """max |v| < 1e-6 m/s over 5 s; the free surface h + Z stays 0.5 m to 1e-6 m."""
    run = run_dict(_lake("vertical", 5.0), bump_dir)
    assert run.stats.status == "complete"
    f0 = run.snapshots[0].phases["fluid"]
    assert f0["volume"].size == 96 * 36
    assert f0["elevation"].max() > 0.19  # particles sit on the bump
    for snap in run.snapshots:
        f = snap.phases["fluid"]
        assert np.abs(f["velocity"]).max() < 1e-6, snap.time
        assert np.abs(f["height"] + f["elevation"] - 0.5).max() < 1e-6, snap.time


def test_bed_normal_pressure_is_not_well_balanced_over_a_slope(bump_dir):
    """The Savage-Hutter lake over the bump moves (> 1e-4 m/s within 1 s):
    its steady state is not the horizontal surface (module doc)."""
    run = run_dict(_lake("bed_normal", 1.0), bump_dir)
    vmax = max(np.abs(s.phases["fluid"]["velocity"]).max() for s in run.snapshots)
    assert vmax > 1e-4


def test_v6_with_vertical_pressure(tmp_path):
    """V6 on a flat DTM with the vertical pressure: relative L1 <= 1e-2 at
    t = 0.5 s with 5,153 particles (measured 3.0e-3)."""
    write_geotiff(tmp_path / "flat.tif", generated(lambda X, Y: 0.0 * X, (-4.0, 4.0), (-4.0, 4.0), 0.5))
    run = run_dict(dict(
        dimension=2, bed=dict(type="dtm", file="flat.tif", pressure="vertical"),
        phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=1.0), h_s=0.0, h_w=1.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=0.025), time=dict(end=0.5)), tmp_path)
    f = run.last.phases["fluid"]
    r = np.hypot(f["position"][:, 0], f["position"][:, 1])
    he, _, R = paraboloid(r, run.last.time)
    assert R == pytest.approx(math.sqrt(1.0 + 2 * 9.81 * 0.25))
    assert relative_l1(f["height"], he, f["volume"]) <= 1e-2
    assert r.max() > 0.95 * R


def test_vertical_pressure_needs_a_fluid_alone():
    from pydantic import ValidationError

    from debrisflow.config.schema import Case

    with pytest.raises(ValidationError, match="fluid phase alone"):
        Case.model_validate(dict(
            dimension=2, bed=dict(type="dtm", file="x.tif", pressure="vertical"),
            phases=dict(solid=dict(density=2000.0), fluid=dict(density=1000.0)),
            initial=[dict(region=dict(shape="rectangle", x_min=0, x_max=1, y_min=0, y_max=1), h_s=1, h_w=1)],
            numerics=dict(particle_spacing=0.1), time=dict(end=1.0)))
