"""Property tests (hypothesis) on small random valid cases, and on the schema.

Every property runs a handful of examples (``max_examples`` below), derandomized
so that CI sees the same cases on every run. The random cases are 1D: one or
two intervals (0.5-2.5 m long, apart or touching), flow depths 0.05-2 m,
porosity 0 (dry grains), 1 (water) or 0.1-0.9 (a mixture, both phases), phase
velocities within +-2 m/s, Coulomb friction 0-45 deg or none, Anderson drag
V_T = 1e-5 to 1 m/s or none; dx = 0.05 m (at most 100 particles per phase),
0.1 s with dt <= 5 ms (20 to 100 steps, asserted >= 20).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from debrisflow.config.schema import DEFAULT_CFL, DEFAULT_INTEGRATOR, Case
from debrisflow.verification.runner import run_dict

G = 9.81
RHO = {"solid": 2000.0, "fluid": 1000.0}
DX = 0.05
END = 0.1

RUNS = settings(max_examples=10, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])
SCHEMA = settings(max_examples=25, deadline=None, derandomize=True, database=None)


# ------------------------------------------------------------ strategies
@st.composite
def regions_1d(draw, phases, moving=False):
    """One or two intervals with heights, porosity and phase velocities (always
    with ``moving``, else in half the regions)."""
    out = []
    x = draw(st.floats(-2.0, 0.0))
    for _ in range(draw(st.integers(1, 2))):
        length = draw(st.floats(0.5, 2.5))
        h = draw(st.floats(0.05, 2.0))
        n = {"solid": 0.0, "fluid": 1.0}.get(phases) if phases != "both" else draw(st.floats(0.1, 0.9))
        reg = dict(region=dict(shape="interval", x_min=x, x_max=x + length), height=h, porosity=n)
        if moving or draw(st.booleans()):
            reg["solid_velocity"] = [draw(st.floats(-2.0, 2.0))]
            reg["fluid_velocity"] = [draw(st.floats(-2.0, 2.0))]
        out.append(reg)
        x += length + draw(st.sampled_from([0.0, 0.0, 0.3, 1.0]))  # touching or apart
    return out


@st.composite
def random_case(draw, phases=("solid", "fluid", "both"), friction=True, drag="maybe", moving=False):
    """``drag``: 'maybe' (on or off, when both phases are present), 'always' or 'never'."""
    phases = draw(st.sampled_from(phases))
    case = dict(
        dimension=1,
        phases={},
        initial=draw(regions_1d(phases, moving)),
        numerics=dict(particle_spacing=DX, dt_max=END / 20),
        time=dict(end=END, snapshot_interval=END / 4),
    )
    if phases in ("solid", "both"):
        case["phases"]["solid"] = dict(density=RHO["solid"])
        if friction and draw(st.booleans()):
            case["phases"]["solid"]["basal"] = dict(law="coulomb", friction_angle_deg=draw(st.floats(0.0, 45.0)))
    if phases in ("fluid", "both"):
        case["phases"]["fluid"] = dict(density=RHO["fluid"])
    if phases == "both" and (drag == "always" or (drag == "maybe" and draw(st.booleans()))):
        case["drag"] = dict(law="anderson", terminal_velocity=10.0 ** draw(st.floats(-5.0, 0.0)), exponent=1.0)
    return case


def _run(case):
    run = run_dict(case)
    assert run.stats.status == "complete", run.stats.message
    assert run.stats.steps >= 20, run.stats.steps
    assert run.last.time == pytest.approx(END)
    return run


# ------------------------------------------------------ run properties
@RUNS
@given(random_case())
def test_random_regions_keep_mass_and_stay_finite(case):
    """Every particle keeps its volume exactly (no erosion: mass of each phase
    conserved to the bit), no particle appears or disappears, every field is
    finite and every height positive, at every snapshot."""
    run = _run(case)
    first = run.snapshots[0].phases
    assert set(first) == set(case["phases"])
    for snap in run.snapshots:
        for k, f in snap.phases.items():
            assert np.array_equal(f["volume"], first[k]["volume"])
            for name, a in f.items():
                assert np.isfinite(a).all(), (snap.time, k, name)
            assert f["height"].min() > 0.0 and f["flow_depth"].min() > 0.0


def _momentum(snap, phase=None):
    return sum(RHO[k] * float(np.sum(f["volume"] * f["velocity"][:, 0]))
               for k, f in snap.phases.items() if phase in (None, k))


def _scale(snap):
    """M sqrt(g h_max): the total mass times the fastest wave speed (kg m/s per m)."""
    mass = sum(RHO[k] * float(f["volume"].sum()) for k, f in snap.phases.items())
    return mass * math.sqrt(G * max(float(f["flow_depth"].max()) for f in snap.phases.values()))


@RUNS
@given(random_case(phases=("solid", "fluid", "both", "both"), friction=False, drag="never", moving=True),
       st.sampled_from(["conservative", "consistent"]))
def test_mixture_momentum_without_drag(case, cross):
    """Flat frictionless bed, no walls, no drag: the own-phase pressure and
    viscosity sums are pairwise antisymmetric, and so are the cross-phase
    terms in their conservative form (numerics.cross_gradient), so the
    mixture momentum is kept to round-off: asserted 1e-13 of M sqrt(g h_max)
    (measured <= 3e-16). The consistent cross gradient (the default without
    drag) is not pairwise antisymmetric: measured up to 2.6e-3 of the scale
    over the examples drawn here, asserted 5e-3 (as the 2D V9 test)."""
    case["numerics"]["cross_gradient"] = cross
    run = _run(case)
    p0, scale = _momentum(run.snapshots[0]), _scale(run.snapshots[0])
    two = len(case["phases"]) == 2
    tol = 5e-3 if (two and cross == "consistent") else 1e-13
    for snap in run.snapshots[1:]:
        assert abs(_momentum(snap) - p0) <= tol * scale


@RUNS
@given(random_case(phases=("both",), friction=False, drag="always", moving=True))
def test_mixture_momentum_with_drag(case):
    """With Anderson drag (the default cross gradient is then conservative),
    the pressure forces still conserve the mixture momentum pairwise but the
    local drag step keeps it only to the interpolation error: each particle
    relaxes towards the mixture velocity formed with the *interpolated*
    velocity of the other phase, which is not pair by pair reciprocal (README,
    "Drag and friction in one local implicit step"). Measured over random
    cases: up to 6.9e-3 of M sqrt(g h_max) over the examples drawn here
    (0.1 s), 1.5e-2 over 0.2 s in a wider sample (where blocks of different
    composition meet; in a uniform layer with slip it is 2.8e-3 of the
    momentum the phases exchange); asserted 2e-2. It grows as dt shrinks
    (tests/test_stability.py::test_drag_step_converges_in_dt)."""
    run = _run(case)
    p0, scale = _momentum(run.snapshots[0]), _scale(run.snapshots[0])
    for snap in run.snapshots[1:]:
        assert abs(_momentum(snap) - p0) <= 2e-2 * scale


@st.composite
def heaps(draw):
    """A parabolic solid heap flatter than its friction angle: surface slope
    at most 2 H / R, plus the plane's tan(theta), times a margin of 1.2-3 =
    tan(phi)."""
    H = draw(st.floats(0.02, 1.0))
    R = draw(st.floats(1.0, 5.0))
    theta = draw(st.sampled_from([0.0, 0.0, 5.0, 10.0, 20.0]))
    margin = draw(st.floats(1.2, 3.0))
    tan_phi = margin * (2.0 * H / R + math.tan(math.radians(theta)))  # at most 7.1: phi < 82 deg
    return H, R, theta, math.degrees(math.atan(tan_phi))


@settings(max_examples=8, deadline=None, derandomize=True, database=None)
@given(heaps())
def test_coulomb_heap_flatter_than_friction_stays_at_rest(heap):
    """V7 as a property: a heap flatter than the friction angle (on a flat bed
    or a plane of up to 20 deg) stays exactly at rest for 1 s: every velocity
    exactly zero and every position unchanged to the bit. dx = 0.05 m, 40-190
    particles, 24-140 steps."""
    H, R, theta, phi = heap
    case = dict(
        dimension=1,
        phases=dict(solid=dict(density=RHO["solid"], basal=dict(law="coulomb", friction_angle_deg=phi))),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=2.0 * R), h_s=H, h_w=0.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=DX),
        time=dict(end=1.0, snapshot_interval=0.5),
    )
    if theta:
        case["bed"] = dict(type="inclined_plane", angle_deg=theta)
    run = run_dict(case)
    assert run.stats.status == "complete" and run.stats.steps >= 5
    first = run.snapshots[0].phases["solid"]
    for snap in run.snapshots[1:]:
        f = snap.phases["solid"]
        assert np.all(f["velocity"] == 0.0)
        assert np.array_equal(f["position"], first["position"])


# ------------------------------------------------------ schema properties
def _base_case():
    return dict(
        dimension=1,
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0)),
                    fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=1.0), height=1.0, porosity=0.5)],
        numerics=dict(particle_spacing=0.1),
        time=dict(end=1.0),
    )


def _set(case, path, value):
    d = case
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value
    return case


#: (path in the case dict, strategy of invalid values, the field's dotted name in the message)
INVALID = {
    "spacing": (("numerics", "particle_spacing"), st.floats(max_value=0.0, allow_infinity=True, allow_nan=False),
                "numerics.particle_spacing"),
    "friction": (("phases", "solid", "basal", "friction_angle_deg"),
                 st.floats(min_value=90.0, allow_nan=False) | st.floats(max_value=-1e-9, allow_nan=False),
                 "phases.solid.basal.coulomb.friction_angle_deg"),
    "porosity": (("initial", 0, "porosity"), st.floats(min_value=1.0, exclude_min=True, allow_nan=False)
                 | st.floats(max_value=0.0, exclude_max=True, allow_nan=False), "initial.0.porosity"),
    "slope": (("bed",), st.floats(min_value=90.0, allow_nan=False).map(
        lambda a: dict(type="inclined_plane", angle_deg=a)), "bed.inclined_plane.angle_deg"),
    "cfl": (("numerics", "cfl"), st.floats(min_value=1.4, exclude_min=True, allow_nan=False)
            | st.floats(max_value=0.0, allow_nan=False), "numerics.cfl"),
    "nan": (("numerics", "particle_spacing"), st.just(float("nan")), "numerics.particle_spacing"),
}


def _get(tree, path):
    for p in path:
        tree = tree[p]
    return tree


def test_base_case_is_valid():
    """The cases the schema properties spoil are valid as given (else they
    would pass vacuously), and each field they spoil is read as given."""
    base = _base_case()
    read = Case.model_validate(base).model_dump()
    for name, (path, _values, _dotted) in INVALID.items():
        if path == ("bed",):
            continue
        try:
            given = _get(base, path)
        except KeyError:  # not in the base case: the schema's default (numerics.cfl 1.0 with rk4)
            given = DEFAULT_CFL[DEFAULT_INTEGRATOR]
        assert _get(read, path) == given, name
    steep = Case.model_validate(_set(_base_case(), ("bed",), dict(type="inclined_plane", angle_deg=89.9)))
    assert steep.bed.angle_deg == 89.9


@pytest.mark.parametrize("name", sorted(INVALID))
def test_invalid_values_are_rejected_naming_the_field(name):
    """Random invalid values of a field (spacing <= 0 or -inf, friction >= 90
    or < 0 deg, porosity outside [0, 1], a plane of >= 90 deg, CFL outside
    (0, 1.4] (the default rk4's stability limit), NaN) always raise a pydantic ValidationError whose message names
    the field by its dotted path (and only that field is in error)."""
    path, values, dotted = INVALID[name]

    @SCHEMA
    @given(values)
    def check(value):
        with pytest.raises(ValidationError) as err:
            Case.model_validate(_set(_base_case(), path, value))
        assert dotted in str(err.value)
        locs = {".".join(str(p) for p in e["loc"]) for e in err.value.errors()}
        assert locs == {dotted}, locs

    check()


@pytest.mark.parametrize("path", [("numerics", "particle_spacing"), ("phases", "solid", "density"), ("gravity",),
                                  ("initial", 0, "height"), ("time", "end")])
def test_infinite_values_are_rejected(path):
    """+inf wherever a field is only bounded below (gt=0 / ge=0) is refused
    (allow_inf_nan=False on every model): before, an infinite height crashed
    the run, infinite gravity failed at the first step and an infinite
    spacing or density ran to 'complete'."""
    with pytest.raises(ValidationError) as err:
        Case.model_validate(_set(_base_case(), path, math.inf))
    assert ".".join(str(p) for p in path) in str(err.value)
