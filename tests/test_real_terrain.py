"""Real ground (issue 12): the five real DTMs beside the repository, set up as
a user has them, hold the bounds that physics guarantees.

The data are not shipped (``../shared/data``: the AvaFrame paths kot, wog,
gar, hit as ESRI ASCII grids without a CRS file, bed.crs EPSG:31287, with
their release polygons and ``thickness`` attribute; Ryggfonn's GeoTIFF with a
release thickness raster); every test here skips with the reason where they
are absent.

A dry granular mass (density 2000 kg/m^3, porosity 0, Coulomb phi on the
total normal stress, bed.smoothing auto) runs to rest or off the DTM, and:

* energy: no particle's head v^2/2g + z exceeds its source head by more
  than 0.05 m (numerics/energy_line.py); a lone frictionless particle keeps
  its start head to 0.05 m + 0.5 % of its drop, an integration error that
  falls 20x when the bed step limit is halved;
* mass: final + removed volume = release volume to 1e-9, and a run whose
  mass runs past the DTM's edge ends well (status left_dtm);
* every snapshot field is finite;
* the energy line: with the curvature term off, where the flow comes to rest
  on the DTM, the centre of mass's travel angle is within 1.5 deg of phi;
  with it on, within -1.5 / +3 deg (missed with curvature on by kot, gar and
  hit at phi 25, hit at 35 and Ryggfonn at 15, by 0.4-1.8 deg: strict
  xfails in the matrix, with the measured numbers).

The default set runs every DTM at phi 35 (the mass stays on all of them) at
10 m spacing, kot at 5 m (and at 2.5 m where its flow meets a gully wall),
and the lone particles, in about 60 s. ``DEBRISFLOW_REAL_TERRAIN=full``
adds the matrix of benchmarks/real_terrain.py at 5 m: phi 15, 25, 35, curvature
on and off, on every DTM (about 15 min; its table is
benchmarks/results/real_terrain.md).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from debrisflow.io.layout import SUCCESS
from debrisflow.verification.runner import run_dict

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
DTMS = ("kot", "wog", "gar", "hit", "ryggfonn")
FULL = os.environ.get("DEBRISFLOW_REAL_TERRAIN", "") == "full"
EXCESS_TOL = 0.05  # m of head
BAND = {False: (-1.5, 1.5), True: (-1.5, 3.0)}  # travel angle - phi (deg), curvature off / on
MASS_TOL = 1e-9


def _needs(name):
    folder = DATA / ("ryggfonn" if name == "ryggfonn" else f"avaframe/{name}")
    return pytest.mark.skipif(not folder.is_dir(), reason=f"the real DTM {folder} is not beside the repository")


def _case(name, phi, curvature, spacing, end=400.0):
    """The case a user writes for the DTM ``name`` as it is distributed."""
    if name == "ryggfonn":
        bed = dict(type="dtm", file=str(DATA / "ryggfonn" / "dtm.tif"))
        region = dict(shape="raster", thickness=str(DATA / "ryggfonn" / "release_thickness.asc"))
    else:
        folder = DATA / "avaframe" / name
        bed = dict(type="dtm", file=str(folder / "dtm.asc"), crs="EPSG:31287")
        region = dict(shape="polygons", file=str(folder / "release.shp"))
    return dict(
        dimension=2,
        bed=dict(bed, curvature=curvature),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=float(phi)),
                               basal_normal_stress="total")),
        initial=[dict(region=region, porosity=0.0)],
        numerics=dict(particle_spacing=float(spacing)),
        time=dict(end=end, snapshot_interval=end / 4),
    )


_RUNS = {}


def _run(name, phi, curvature, spacing):
    key = (name, phi, curvature, spacing)
    if key not in _RUNS:
        _RUNS[key] = run_dict(_case(name, phi, curvature, spacing))
    return _RUNS[key]


def _check_bounds(run):
    """Status, energy, mass and finiteness: what every run must hold."""
    st = run.stats
    assert st.status in SUCCESS, st.message
    excess = st.energy["excess"]
    assert excess["head_m"] <= EXCESS_TOL, excess
    release = float(run.snapshots[0].phases["solid"]["volume"].sum())
    final = float(run.last.phases["solid"]["volume"].sum())
    removed = float(st.removed_volume.get("solid", 0.0))
    assert abs(final + removed - release) <= MASS_TOL * release, (final, removed, release)
    for snap in run.snapshots:
        for field, a in snap.phases["solid"].items():
            if isinstance(a, np.ndarray) and a.dtype.kind == "f":
                assert np.isfinite(a).all(), (snap.time, field)
    return removed


class EnergyLineMiss(AssertionError):
    """The travel angle outside its band (the one failure a known miss may show)."""


def _check_angle(run, phi, curvature):
    """The centre of mass's travel angle - phi within the band, where the
    mass came to rest on the DTM; returns the difference (None if mass left)."""
    if run.stats.removed_volume.get("solid", 0.0) > 0.0:
        assert run.stats.energy["centre_of_mass_deg"] is None  # no angle for a mass that left
        return None
    d = run.stats.energy["centre_of_mass_deg"] - phi
    lo, hi = BAND[curvature]
    if not lo <= d <= hi:
        raise EnergyLineMiss(f"travel angle - phi = {d:+.2f} deg outside [{lo:+g}, {hi:+g}]")
    return d


DEFAULT = [pytest.param(n, 35.0, False, 10.0, marks=_needs(n), id=f"{n}-phi35-off-10m") for n in DTMS]
DEFAULT += [pytest.param("kot", 35.0, c, 5.0, marks=_needs("kot"), id=f"kot-phi35-{'on' if c else 'off'}-5m")
            for c in (False, True)]
_IN_DEFAULT = {("kot", 35.0, c) for c in (False, True)}
_FULL_ONLY = pytest.mark.skipif(not FULL, reason="the full real-terrain matrix runs with DEBRISFLOW_REAL_TERRAIN=full "
                                                 "(about 15 min)")
# Measured misses of the curvature-on band (benchmarks/results/real_terrain.md):
# the concave paths' centripetal friction at 60-80 m/s, which a lone particle
# from the release's centroid on kot shows as well (+2.88 deg on, -0.27 off),
# plus about 1.5 deg of the flow's spreading (centre of mass against its energy
# line). Strict: a fix shows as XPASS and the entry goes.
KNOWN_MISSES = {("kot", 25.0, True): "+4.45 deg", ("gar", 25.0, True): "+3.44 deg",
                ("hit", 25.0, True): "+3.78 deg", ("hit", 35.0, True): "+3.88 deg",
                ("ryggfonn", 15.0, True): "+4.81 deg",
                # +2.99 with the seeding lattice at absolute multiples of the spacing, +3.03 with it at the
                # DTM's cell corner (issue 13): on the band's edge, moved by where the particles sit
                ("gar", 35.0, True): "+3.03 deg"}


def _marks(n, phi, c):
    marks = [_needs(n), _FULL_ONLY]
    if (n, phi, c) in KNOWN_MISSES:
        marks.append(pytest.mark.xfail(strict=True, raises=EnergyLineMiss,
                                       reason=f"travel angle - phi {KNOWN_MISSES[n, phi, c]} (band -1.5/+3)"))
    return marks


MATRIX = [pytest.param(n, phi, c, 5.0, marks=_marks(n, phi, c), id=f"full-{n}-phi{phi:g}-{'on' if c else 'off'}-5m")
          for n in DTMS for phi in (15.0, 25.0, 35.0) for c in (False, True) if (n, phi, c) not in _IN_DEFAULT]


@_needs("kot")
def test_flow_meeting_a_gully_wall_keeps_the_energy_bound():
    """kot at 2.5 m spacing, phi 25, curvature on: at t = 21-22 s the flow
    meets a gully wall at 45 m/s where the flow-scale bed gives a centripetal
    load of 24 g. With all of it in the pressure the pressure fed on the
    particles' own speeds and one particle ran away (164 m/s against 102 m/s
    of free fall, an excess of 843 m of head; 3,900 m/s in another run); the
    pressure now keeps at most g cos of centripetal gravity and friction all
    of it (numerics/surface.py). Measured: excess 0, travel angle - phi
    +4.82 deg (a known miss of the curvature-on band, not asserted here)."""
    run = _run("kot", 25.0, True, 2.5)
    removed = _check_bounds(run)
    assert removed == 0.0 and run.stats.energy["centre_of_mass_deg"] > 25.0


@pytest.mark.parametrize("name, phi, curvature, spacing", DEFAULT + MATRIX)
def test_real_dtm_bounds_and_energy_line(name, phi, curvature, spacing):
    run = _run(name, phi, curvature, spacing)
    removed = _check_bounds(run)
    d = _check_angle(run, phi, curvature)
    assert (d is None) == (removed > 0.0), (d, removed)  # an angle exactly where the mass stayed


def _lone_particle(name, end=120.0):
    """A frictionless 4 m x 4 m x 1 cm release (one particle) at the highest
    point of the DTM's release area, run until it leaves the DTM or ``end``."""
    c = _case(name, 0.0, False, 5.0, end=end)
    probe = run_dict(dict(c, time=dict(end=1e-9)))  # the release's particles, to pick the highest
    z = probe.snapshots[0].phases["solid"]["elevation"]
    x, y = probe.snapshots[0].phases["solid"]["position"][int(np.argmax(z)), :2]
    c["initial"] = [dict(region=dict(shape="rectangle", x_min=x - 2.0, x_max=x + 2.0, y_min=y - 2.0, y_max=y + 2.0),
                         height=0.01, porosity=0.0)]
    run = run_dict(c)
    assert run.stats.particles == {"solid": 1} and run.stats.status in SUCCESS, run.stats.message
    return run


def _drop(excess):
    """The drop (m) from the source head of the worst particle when it was worst."""
    return excess["free_fall_speed_m_s"] ** 2 / (2.0 * 9.81)


@pytest.mark.parametrize("name", [pytest.param(n, marks=_needs(n)) for n in ("kot", "ryggfonn")])
def test_lone_frictionless_particle_keeps_its_energy(name):
    """The point-mass bound of issue 12, item 1, on real ground: one particle
    without friction (so the curvature term, which only loads the friction,
    plays no part) runs from the top of the release area down the DTM; its
    head v^2/2g + z never exceeds its start head by more than the stated
    tolerance, 0.05 m + 0.5 % of its drop (its speed within 0.25 % of
    free fall from its start). Measured: kot 0.11 m at 129 m/s (drop 854 m,
    0.013 %), Ryggfonn 0.45 m at 60 m/s (drop 181 m, 0.25 %, over the
    catching dam). The excess is the time integration's error on the bed's
    bends (next test), not a gain the model makes."""
    run = _lone_particle(name)
    assert max(r.phases["solid"]["max_speed"] for r in run.monitor) > 20.0
    excess = run.stats.energy["excess"]
    assert excess["head_m"] <= EXCESS_TOL + 0.005 * _drop(excess), excess


@_needs("ryggfonn")
def test_lone_particle_energy_error_falls_with_the_bed_step(monkeypatch):
    """The same particle on Ryggfonn with the bed step limit
    (engine.BED_STEP: a step carries no particle beyond that fraction of the
    bed's feature length) halved: the excess falls from 0.45 m to 0.022 m
    (20x; 0.0014 m at a quarter), as an integration error does, and more
    than the second order's 4x (asserted). The default stays 0.25: halving
    it costs 35 % more steps on a flow (kot, phi 25) for a travel angle that
    moves by 0.02 deg."""
    from debrisflow import engine

    e1 = _lone_particle("ryggfonn").stats.energy["excess"]["head_m"]
    monkeypatch.setattr(engine, "BED_STEP", engine.BED_STEP / 2)
    e2 = _lone_particle("ryggfonn").stats.energy["excess"]["head_m"]
    assert e1 > 0.0 and e2 <= e1 / 4.0, (e1, e2)
