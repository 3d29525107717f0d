"""What a scene does not need costs nothing, and skipping it changes nothing.

Each test runs a case twice: once with the feature present but idle (walls
the flow never reaches, a drag with a negligible coefficient, a second phase
far away, no stop criterion) and once without it (the engine then skips the
work: no ghost particles or wall checks, no local drag step and no smoothed
slip, no cross-phase searches, no steps after the flow is at rest), and
asserts the same answer to a stated tolerance. The savings are measured by
``benchmarks/skipping.py`` (`benchmarks/results/skipping.md`). The flat bed
(a flat DTM against the horizontal bed: bit-identical,
tests/test_dtm_runs.py::test_v6_paraboloid_on_flat_dtm) and erosion off
(against growth rate 0: identical,
tests/test_dtm_runs.py::test_erosion_with_zero_growth_rate_changes_nothing)
are tested where their features are.
"""

from __future__ import annotations

import numpy as np

from debrisflow.verification.runner import run_dict

FIELDS = ("position", "velocity", "height")


def _column(*, phases=("solid",), mixture=True, stress="total", dx=0.05, end=1.0, extra_regions=(), **top):
    """A 1D column [-2, 0] m, h = 1 m (a 50 % mixture if two phases and
    ``mixture``, else dry grains), on a dry bed, Coulomb 30 deg on the solid
    with the total normal stress (the effective one, the two-phase default,
    counts buoyancy even where a grain has no water around it, so it would
    differ from the solid-only run, which has no fluid to be buoyant in)."""
    ph = {}
    if "solid" in phases:
        ph["solid"] = dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0),
                           basal_normal_stress=stress)
    if "fluid" in phases:
        ph["fluid"] = dict(density=1000.0)
    two = len(phases) == 2 and mixture
    case = dict(
        dimension=1, phases=ph,
        initial=[dict(region=dict(shape="interval", x_min=-2.0, x_max=0.0),
                      h_s=0.5 if two else 1.0, h_w=0.5 if two else 0.0), *extra_regions],
        numerics=dict(particle_spacing=dx),
        time=dict(end=end, snapshot_interval=end / 4),
    )
    case.update(top)
    return case


def _max_diff(a, b, phase):
    fa, fb = a.last.phases[phase], b.last.phases[phase]
    assert fa["volume"].size == fb["volume"].size
    return max(float(np.abs(fa[k] - fb[k]).max()) for k in FIELDS)


def _moved(run, phase):
    return float(np.abs(run.last.phases[phase]["position"] - run.snapshots[0].phases[phase]["position"]).max())


def test_no_walls_same_answer_as_walls_never_reached():
    """Walls at -50 and +50 m (the column spreads to ~4 m in 1 s): no ghost
    particle is ever made and no particle is put back, so the run equals the
    run without walls to round-off (asserted 1e-10 m, measured 4e-12: where
    a particle's l outgrows its list, the run with walls rebuilds all lists
    with a larger margin instead of widening that particle's row, so its
    lists, kept between Runge-Kutta stages while the particles move less
    than the margin, are kept at other stages and sum in another order; with
    lists rebuilt at every stage the two runs were equal to the bit)."""
    walled = run_dict(_column(walls=[dict(type="point", x=-50.0), dict(type="point", x=50.0)]))
    free = run_dict(_column())
    assert walled.stats.status == free.stats.status == "complete"
    assert walled.stats.steps == free.stats.steps
    assert _max_diff(walled, free, "solid") <= 1e-10
    assert _moved(free, "solid") > 0.5  # not vacuous: the column collapsed


def test_no_drag_same_answer_as_negligible_drag():
    """A saturated column (h_s = h_w = 0.5 m, 40 + 40 particles) without drag
    against Anderson drag with V_T = 1e12 m/s (relaxation rate 1.5e-11 1/s:
    over 1 s it changes the slip by ~1e-11 of itself): same steps, positions,
    velocities and heights of both phases to 1e-9 (measured 1.5e-11). The
    cross-phase gradient is fixed (conservative) in both, since its default
    depends on whether there is drag."""
    num = dict(particle_spacing=0.05, cross_gradient="conservative")
    off = run_dict(_column(phases=("solid", "fluid"), numerics=num))
    on = run_dict(_column(phases=("solid", "fluid"), numerics=num,
                          drag=dict(law="anderson", terminal_velocity=1e12, exponent=1.0)))
    assert on.stats.status == off.stats.status == "complete"
    assert on.stats.steps == off.stats.steps
    for k in ("solid", "fluid"):
        assert _max_diff(on, off, k) <= 1e-9, k
    slip = np.abs(off.last.phases["fluid"]["velocity"]).max() - np.abs(off.last.phases["solid"]["velocity"]).max()
    assert abs(slip) > 0.1  # not vacuous: without drag the phases move apart


def test_absent_phase_same_answer_as_a_phase_far_away():
    """A dry column alone against the same column with a 1 cm water layer
    100 m away (never within reach: no cross-phase neighbour, so no buoyancy
    and no drag on the grains): the grains' state is the same to 1e-12
    (measured 4.8e-15: round-off of the cross-phase sums, which find nothing;
    the grains set the step, the thin layer's CFL step being longer)."""
    water = dict(region=dict(shape="interval", x_min=100.0, x_max=110.0), h_s=0.0, h_w=0.01)
    alone = run_dict(_column())
    both = run_dict(_column(phases=("solid", "fluid"), mixture=False, extra_regions=(water,)))
    assert alone.stats.status == both.stats.status == "complete"
    assert set(both.last.phases) == {"solid", "fluid"} and set(alone.last.phases) == {"solid"}
    assert alone.stats.steps == both.stats.steps
    assert _max_diff(alone, both, "solid") <= 1e-12
    assert _moved(alone, "solid") > 0.5


def test_stop_at_rest_same_deposit_as_running_to_the_end():
    """A dry column with Coulomb 30 deg stops within 1 s; with
    time.stop the run ends there ('stopped_at_rest') instead of running to
    10 s, and its deposit is the one the full run ends with: positions and
    positions identical (a stopped particle's velocity is exactly zero and
    its position is not touched), heights to 1e-9 (measured 8e-11: the full
    run's Newton solves go on refining l). The full run takes nine times the
    steps."""
    full = run_dict(_column(end=10.0))
    stop = run_dict(_column(end=10.0, time=dict(end=10.0, snapshot_interval=2.5,
                                                 stop=dict(kinetic_energy_fraction=1e-4, max_speed=1e-9))))
    assert full.stats.status == "complete" and stop.stats.status == "stopped_at_rest"
    assert stop.last.time < 3.0 and stop.stats.steps * 3 < full.stats.steps
    a, b = stop.last.phases["solid"], full.last.phases["solid"]
    assert np.all(a["velocity"] == 0.0)
    assert np.array_equal(a["position"], b["position"])
    # the heights: each step's Newton solve (tolerance 1e-8 on l) starts from the last l
    assert np.abs(a["height"] - b["height"]).max() <= 1e-9
