"""Rough generated ground (terrain_library.rough_slope: a concave 500 m slope
cut by gullies, with fractal noise of 1.5 m RMS down to 5 m wavelengths) holds
the bounds that physics guarantees (issue 12; the same checks on the real
DTMs are in test_real_terrain.py, which needs ../shared/data):

* energy: no particle is ever faster than its drop allows,
  v^2/2g + z <= z0 + v0^2/2g (numerics/energy_line.py), with and without
  friction and curvature;
* the energy line: with Coulomb friction phi and the curvature term off, the
  centre of mass comes to rest at a travel angle within 1.5 deg of phi; with
  it on (the concave slope adds friction) within -1.5 / +3 deg;
* the bed at the flow's scale (terrain.flow_scale_bed): the travel angle
  does not depend on the DTM's cell size (2.5, 5, 10 m within 0.5 deg);
* mass exact, every output finite.

Release: 100 m x 120 m, 2 m thick (27,000 m^3), 480 particles at 5 m spacing.
Measured (this file's code, 2 threads): travel angles 14.96 / 24.94 / 34.91
deg at phi 15 / 25 / 35 with curvature off, 16.98 / 26.55 / 35.28 with it on;
the largest energy excess 0.0005 m; the raw cells (bed.smoothing 0) with
curvature on give 28.9 deg at phi 25, 2.3 deg of friction from cell noise.
The file runs in about 60 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from debrisflow import terrain_library
from debrisflow.verification.runner import run_dict

EXCESS_TOL = 0.05  # m of head: the bound holds to the integrator's error (measured 5e-4 m)


def _case(phi, curvature, cell=5.0, spacing=5.0, end=400.0, smoothing="auto"):
    rel = terrain_library.release("rough_slope").as_case()
    rel["porosity"] = 0.0
    return dict(
        dimension=2,
        bed=dict(type="dtm", generated=dict(name="rough_slope", cell_size=cell), curvature=curvature,
                 smoothing=smoothing),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=phi),
                               basal_normal_stress="total")),
        initial=[rel],
        numerics=dict(particle_spacing=spacing),
        time=dict(end=end, snapshot_interval=end / 4),
    )


@pytest.fixture(scope="module")
def runs():
    out = {}
    for phi in (15.0, 25.0, 35.0):
        for curv in (False, True):
            out[phi, curv] = run_dict(_case(phi, curv))
    return out


def _energy(run):
    return run.stats.energy


@pytest.mark.parametrize("curv", [False, True])
@pytest.mark.parametrize("phi", [15.0, 25.0, 35.0])
def test_no_energy_from_nowhere(runs, phi, curv):
    run = runs[phi, curv]
    assert run.stats.status in ("complete", "stopped_at_rest"), run.stats.message
    assert _energy(run)["excess"]["head_m"] <= EXCESS_TOL, _energy(run)["excess"]


@pytest.mark.parametrize("curv", [False, True])
@pytest.mark.parametrize("phi", [15.0, 25.0, 35.0])
def test_energy_line(runs, phi, curv):
    e = _energy(runs[phi, curv])
    alpha = e["centre_of_mass_deg"]
    assert alpha is not None, "mass left the DTM"
    lo, hi = (-1.5, 1.5) if not curv else (-1.5, 3.0)
    assert lo <= alpha - phi <= hi, (phi, curv, alpha)
    assert abs(e["energy_line_deg"] - alpha) < 0.5  # the particles' mean path and the centre of mass's agree


@pytest.mark.parametrize("curv", [False, True])
@pytest.mark.parametrize("phi", [15.0, 25.0, 35.0])
def test_mass_exact_and_outputs_finite(runs, phi, curv):
    run = runs[phi, curv]
    first, last = run.snapshots[0], run.snapshots[-1]
    v0 = first.phases["solid"]["volume"].sum()
    assert last.phases["solid"]["volume"].sum() == pytest.approx(v0, rel=1e-12)
    assert not any(run.stats.removed.values())
    for name, arr in last.phases["solid"].items():
        if isinstance(arr, np.ndarray) and arr.dtype.kind == "f":
            assert np.isfinite(arr).all(), name


def test_no_friction_no_gain():
    """Frictionless (phi 0) with the curvature term on, 20 s down the rough
    slope (speeds to ~90 m/s): no particle above its source head."""
    run = run_dict(_case(0.0, True, end=20.0))
    assert run.stats.status == "complete", run.stats.message
    assert _energy(run)["excess"]["head_m"] <= EXCESS_TOL, _energy(run)["excess"]


def test_no_friction_no_gain_with_splitting():
    """The same with particle splitting on (numerics.splitting): the
    daughters, two per stretched particle along its velocity, one up the
    slope and one down, keep the bound (each starts from its parent's head
    moved to its own bed, the pair's shifts summing to zero)."""
    case = _case(0.0, True, end=20.0)
    case["numerics"]["splitting"] = dict(enabled=True)
    run = run_dict(case)
    assert run.stats.status == "complete", run.stats.message
    assert run.stats.splits.get("solid", 0) > 20  # measured 41
    assert _energy(run)["excess"]["head_m"] <= EXCESS_TOL, _energy(run)["excess"]


@pytest.mark.parametrize("smoothing", ["auto", 0.0])
def test_lone_particle_keeps_its_energy(smoothing):
    """One particle alone (no pressure), frictionless, curvature on, 20 s
    down the rough slope to 86 m/s, on the flow-scale bed and on the raw
    cells: its head v^2/2g + z stays its start head to 0.05 m (measured 0.005
    and 0.022 m; without the bed step limit, engine.BED_STEP, 0.64 and 65 m)."""
    case = _case(0.0, True, end=20.0, smoothing=smoothing)
    case["initial"] = [dict(region=dict(shape="rectangle", x_min=120.0, x_max=124.0, y_min=-2.0, y_max=2.0),
                            height=0.01, porosity=0.0)]
    run = run_dict(case)
    assert run.stats.particles == {"solid": 1} and run.stats.status == "complete"
    assert run.last.phases["solid"]["speed"][0] > 80.0
    assert _energy(run)["excess"]["head_m"] <= EXCESS_TOL, _energy(run)["excess"]


def test_travel_angle_independent_of_dtm_cells(runs):
    """The same ground sampled on cells of 2.5 and 10 m (phi 25, curvature on)
    gives the 5 m cells' travel angle within 0.5 deg: the flow sees the bed at
    its own scale (bed.smoothing auto), not the cells'."""
    ref = _energy(runs[25.0, True])["centre_of_mass_deg"]
    for cell in (2.5, 10.0):
        alpha = _energy(run_dict(_case(25.0, True, cell=cell)))["centre_of_mass_deg"]
        assert abs(alpha - ref) <= 0.5, (cell, alpha, ref)
