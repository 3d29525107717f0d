"""MODEL.md V10: the paper's two-phase dam breaks (section 4.2), shipped as
cases/paper/dambreak_4_2_*.yaml, against the runouts of an independent
finite-volume solution (second order, 800-1,600 cells per 10 m).

Runout = distance from the gate (x = 0) to where that phase's height falls
below 1 cm, once the solid has stopped. Resolution: the shipped 0.05 m (200
particles per phase in the 10 m reservoir), 0.025 m for the dry column, whose
1 cm front converges slowly (15.5, 16.3, 17.0 m at 0.05, 0.025, 0.0125 m).
"""

from pathlib import Path

import numpy as np
import pytest

from debrisflow.diagnostics import fronts
from debrisflow.verification.runner import run_file

CASES = Path(__file__).resolve().parents[1] / "cases" / "paper"
THRESHOLD = 0.01


def _front(snap, phase):
    f = snap.phases[phase]
    return fronts(f["position"], f["height"], f["volume"], np.array([1.0]), THRESHOLD)[1]


def _run(name, overrides=()):
    run = run_file(CASES / f"{name}.yaml", overrides)
    assert run.stats.status in ("complete", "stopped_at_rest"), run.stats.message
    solid = run.last.phases["solid"]
    assert np.abs(solid["velocity"]).max() < 0.01, "the solid has not stopped"
    return run


@pytest.mark.parametrize(
    "name, reference, tolerance, overrides",
    [
        ("dambreak_4_2_drag", 60.9, 0.10, ()),
        ("dambreak_4_2_drag_total_stress", 30.3, 0.10, ("numerics.particle_spacing=0.025",)),
        ("dambreak_4_2_dry", 18.0, 0.10, ("numerics.particle_spacing=0.025",)),
    ],
)
def test_runout_with_drag_and_dry(name, reference, tolerance, overrides):
    """With drag both phases stop together at the reference runout (10%).
    Measured (both phases, dx = 0.05 / 0.025 m): effective stress 57.7 /
    59.3 m (reference 60.9), total stress 27.4 / 28.5 m (30.3; at the shipped
    0.05 m only 1% inside the tolerance, so tested at 0.025 m); the 1 cm
    front gains 1.2-1.6 m per halving of dx."""
    run = _run(name, overrides)
    for phase in run.last.phases:
        runout = _front(run.last, phase)
        assert abs(runout - reference) <= tolerance * reference, (phase, runout, reference)


@pytest.mark.parametrize(
    "name, reference",
    [("dambreak_4_2_no_drag", 37.7), ("dambreak_4_2_no_drag_total_stress", 18.6)],
)
def test_runout_without_drag(name, reference):
    """Without drag the solid stops within 15% of the reference and the fluid
    runs far beyond it."""
    run = _run(name)
    solid = _front(run.last, "solid")
    fluid = _front(run.last, "fluid")
    assert abs(solid - reference) <= 0.15 * reference, solid
    assert fluid > solid + 20.0, (fluid, solid)


def test_water_drains_smoothly_through_still_grains():
    """tan(phi) = 19 without drag: the water sliding through the still grain
    column must not feel the grains' lattice. With the conservative cross
    gradient the depth rippled at the lattice period (rms of the second
    difference 0.023 m at 3 s); the consistent one (the default without drag)
    gives 0.0005 m. Asserted below 0.003 m at every snapshot."""
    run = _run("dambreak_4_2_high_friction")
    for snap in run.snapshots[1:]:
        f = snap.phases["fluid"]
        x = f["position"][:, 0]
        inside = (x > -8.0) & (x < -2.0)
        h = f["height"][inside][np.argsort(x[inside])]
        assert np.sqrt(np.mean(np.diff(h, 2) ** 2)) < 3e-3, snap.time


def test_high_friction_solid_stays_water_leaves():
    """tan(phi) = 19 without drag: the solid stays within 3 m of the gate while
    the water drains out of it and runs away."""
    run = _run("dambreak_4_2_high_friction")
    assert _front(run.last, "solid") <= 3.0
    assert _front(run.last, "fluid") > 20.0
    f = run.last.phases["fluid"]
    # most of the water has left the reservoir
    assert f["volume"][f["position"][:, 0] > 0.0].sum() > 0.5 * f["volume"].sum()
