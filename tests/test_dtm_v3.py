"""V3 (Mangeney granular dam break, MODEL.md) on a 22 deg plane given as a DTM.

The DTM formulation (numerics/surface.py) reduces on a plane to the
slope-aligned Savage-Hutter equations; the check runs the same release in the
slope frame (``bed: inclined_plane``) and on a DTM raster of that plane and
compares both with the exact solution along the centre line at t = 5 s.

Measured (tests below, 2D, Wendland C2, eta 2): a 40 m x 40 m release (the
centre line is outside the reach of the side and rear rarefactions until
t = 5 s) at dx = 1 m (1,480 particles): relative L1 along the centre line
4.2e-2 on the DTM and 4.1e-2 in the slope frame. The issue's target, 1e-2
with at most 20,000 particles for a 120 m x 160 m release (dx ~ 0.95 m), is
NOT reached: the thin front of a 2D flow stretched along one direction loses
its neighbours along the flow (l grows as h^-1/2 while the spacing grows as
h^-1), which stalls the 1 cm contour (17 m instead of 32.5 m at dx = 1 m);
in 1D the same dx gives 2.0e-2. Anisotropic kernels are the known cure
(README, known limitations).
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
        numerics=dict(particle_spacing=DX, threads=1), time=dict(end=END, snapshot_times=[END]))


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
    """At dx = 1 m (1,480 particles): relative L1 <= 5e-2 along the centre line
    (measured 4.2e-2; the issue's 1e-2 needs the anisotropic kernels of the
    known limitations)."""
    _, _, (l1_dtm, _), _ = runs
    assert l1_dtm <= 5.0e-2
    assert l1_dtm > 1.0e-3  # a far smaller error would mean the window is empty
