"""V3 (Mangeney granular dam break, MODEL.md) on a 22 deg plane given as a DTM.

The DTM formulation (numerics/surface.py) reduces on a plane to the
slope-aligned Savage-Hutter equations; the checks run releases in the slope
frame (``bed: inclined_plane``) and on a DTM raster of that plane and compare
them with the exact solution along the centre line at t = 5 s.

The issue's check: a release 120 m along the slope and 160 m across, h0 = 1 m,
at most 20,000 particles (dx = 0.95 m: 19,656), relative L1 error of the
bed-normal thickness along the centre line (|y| < 3 m) at most 1e-2. Mangeney's
solution is that of a semi-infinite reservoir, so the line is taken from the
front back to 5 m behind where the rear edge's rarefaction has reached
(c0 t = 15.3 m into the block at 5 s; behind it the real block thins, and its
rear, sliding back, feels friction the other way): 95 m of the 120 m.
Measured: 8.4e-3 (1.10e-2 / 8.4e-3 / 6.8e-3 at dx = 1.4 / 0.95 / 0.7 m,
9,006 / 19,656 / 36,411 particles; unchanged with dt_max 0.03 s instead of the
0.1 s that sets the step). Over the front's fan alone (from 5 m behind its
tail) the error is 4.1e-2 (5.5e-2 / 4.1e-2 / 3.4e-2): in 1D the same window
gives 2.0e-2 at dx = 1 m with the cubic spline and the 2D kernel (Wendland
C2, eta 2) the same 5.1e-2 / 2.8e-2 / 1.5e-2 at dx 1 / 0.5 / 0.25 as the 2D
runs: it is the fan's resolution, not the terrain formulation (README, known
limitations).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from debrisflow.terrain import generated, inclined_plane, write_geotiff
from debrisflow.verification.exact import mangeney, relative_l1
from debrisflow.verification.runner import run_dict

TH, DELTA, H0, END = 22.0, 21.0, 1.0, 5.0
DX = 1.0
LENGTH, WIDTH = 40.0, 40.0  # release along and across the slope (m)


def _case(bed, x_min):
    return dict(
        dimension=2, bed=bed,
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=DELTA),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="rectangle", x_min=x_min, x_max=0.0, y_min=-WIDTH / 2, y_max=WIDTH / 2),
                      h_s=H0, h_w=0.0)],
        # splitting off: these runs compare the two terrain formulations, and a
        # split is a threshold decision on plan (DTM) or slope (plane) areas
        numerics=dict(particle_spacing=DX, threads=1, splitting=dict(enabled=False)),
        time=dict(end=END, snapshot_times=[END]))


def _centre_line_error(snap, s):
    """Relative L1 of the bed-normal height along |y| < 3 m over the dam-break
    fan (from 5 m behind the rarefaction's tail to the front), and the 1 cm front."""
    f = snap.phases["solid"]
    y = f["position"][:, 1]
    g = 9.81
    c = math.cos(math.radians(TH))
    m = g * math.sin(math.radians(TH)) - g * c * math.tan(math.radians(DELTA))
    c0 = math.sqrt(g * H0 * c)
    he, _ = mangeney(s, snap.time, TH, DELTA, H0)
    band = np.abs(y) < 3.0
    window = band & (s - 0.5 * m * snap.time**2 > -c0 * snap.time - 5.0)
    front = s[band & (f["height"] > 0.01)].max()
    return relative_l1(f["height"], he, f["volume"], window), front


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("v3dtm")
    write_geotiff(d / "plane22.tif", generated(inclined_plane(TH), (-60.0, 50.0), (-40.0, 40.0), 1.0))
    c = math.cos(math.radians(TH))
    dtm = run_dict(_case({"type": "dtm", "file": "plane22.tif"}, -LENGTH * c), base_dir=d)
    plane = run_dict(_case({"type": "inclined_plane", "angle_deg": TH}, -LENGTH))
    e_dtm = _centre_line_error(dtm.last, dtm.last.phases["solid"]["position"][:, 0] / c)
    e_plane = _centre_line_error(plane.last, plane.last.phases["solid"]["surface_position"][:, 0])
    return dtm, plane, e_dtm, e_plane


def test_v3_on_a_dtm_plane_matches_the_slope_frame(runs):
    """Same release, same dx: the DTM run's centre-line error is within 15 % of
    the slope-frame run's and its 1 cm front within 1 m (the two differ only in
    the kernel being round on the map rather than on the slope)."""
    dtm, plane, (l1_dtm, front_dtm), (l1_plane, front_plane) = runs
    assert dtm.stats.status == "complete" and plane.stats.status == "complete"
    assert abs(l1_dtm - l1_plane) <= 0.15 * l1_plane, (l1_dtm, l1_plane)
    assert abs(front_dtm - front_plane) <= 1.0, (front_dtm, front_plane)


def test_v3_on_a_dtm_plane_error(runs):
    """The small release at dx = 1 m (1,480 particles), over the front's fan:
    relative L1 <= 5e-2 (measured 4.2e-2)."""
    _, _, (l1_dtm, _), _ = runs
    assert l1_dtm <= 5.0e-2
    assert l1_dtm > 1.0e-3  # a far smaller error would mean the window is empty


BIG_LENGTH, BIG_WIDTH, BIG_DX = 120.0, 160.0, 0.95


@pytest.mark.slow
def test_v3_issue_release_on_a_dtm_within_one_percent(tmp_path):
    """The issue's V3: 120 m x 160 m on a 22 deg DTM plane, <= 20,000
    particles, relative L1 along the centre line <= 1e-2 at t = 5 s
    (measured 8.4e-3; over the front's fan alone 4.1e-2, asserted 5e-2).
    See the module docstring for the window."""
    c = math.cos(math.radians(TH))
    write_geotiff(tmp_path / "plane22.tif",
                  generated(inclined_plane(TH), (-135.0, 60.0), (-95.0, 95.0), 1.0))
    case = dict(
        dimension=2, bed={"type": "dtm", "file": "plane22.tif"},
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=DELTA),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="rectangle", x_min=-BIG_LENGTH * c, x_max=0.0, y_min=-BIG_WIDTH / 2,
                                  y_max=BIG_WIDTH / 2), h_s=H0, h_w=0.0)],
        numerics=dict(particle_spacing=BIG_DX), time=dict(end=END, snapshot_times=[END]))
    run = run_dict(case, base_dir=tmp_path)
    assert run.stats.status == "complete"
    f = run.last.phases["solid"]
    assert f["volume"].size <= 20_000
    s = f["position"][:, 0] / c
    g = 9.81
    m = g * math.sin(math.radians(TH)) - g * c * math.tan(math.radians(DELTA))
    c0 = math.sqrt(g * H0 * c)
    t = run.last.time
    xi = s - 0.5 * m * t * t  # position in the frame that moves with the plateau
    he, _ = mangeney(s, t, TH, DELTA, H0)
    band = np.abs(f["position"][:, 1]) < 3.0
    line = band & (xi > -BIG_LENGTH + c0 * t + 5.0)
    fan = band & (xi > -c0 * t - 5.0)
    assert line.sum() > 500 and fan.sum() > 100
    assert relative_l1(f["height"], he, f["volume"], line) <= 1.0e-2
    assert relative_l1(f["height"], he, f["volume"], fan) <= 5.0e-2
