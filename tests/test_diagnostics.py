"""Exact-answer tests of debrisflow.diagnostics."""

import math

import numpy as np
import pytest

from debrisflow import diagnostics as dg


def ramp_1d(n=11, dx=1.0):
    """Lattice x_i = i dx with heights falling linearly (exact in binary):
    h_i = (n - 1 - i) / 8, volumes V_i = h_i dx."""
    x = np.arange(n, dtype=float) * dx
    h = (n - 1 - np.arange(n)) / 8.0
    return x.reshape(-1, 1), h, h * dx


def test_front_interpolates_a_linear_ramp():
    x, h, v = ramp_1d()
    # h_7 = 3/8, h_8 = 2/8: the 5/16 contour lies half-way, at x = 7.5
    rear, front = dg.fronts(x, h, v, [1.0], 5.0 / 16.0)
    assert front == 7.5
    # the first particle (h = 1.25) is above the threshold: rear at its column edge
    assert rear == -0.5


def test_front_is_independent_of_particle_order_and_of_1d_shape():
    x, h, v = ramp_1d()
    perm = np.random.default_rng(1).permutation(h.size)
    assert dg.fronts(x[perm], h[perm], v[perm], [1.0], 5.0 / 16.0) == (-0.5, 7.5)
    assert dg.fronts(x[perm, 0], h[perm], v[perm], np.array([1.0]), 5.0 / 16.0) == (-0.5, 7.5)


def test_front_on_the_threshold_exactly_and_between_particles():
    x, h, v = ramp_1d()
    # threshold equal to h_7: particle 7 is "wet", partner h_8 < thr -> front at x_7
    assert dg.fronts(x, h, v, [1.0], 3.0 / 8.0)[1] == 7.0
    # quarter of the way from 3 (h = 7/8) to 4 (h = 6/8)
    assert dg.fronts(x, h, v, [1.0], 27.0 / 32.0)[1] == 3.25


def test_uniform_column_has_fronts_at_the_column_edges():
    dx = 0.25
    x = (np.arange(8) + 0.5) * dx + 3.0  # a column [3, 5]
    h = np.full(8, 2.0)
    assert dg.fronts(x.reshape(-1, 1), h, h * dx, [1.0], 0.01) == (3.0, 5.0)


def test_triangle_both_crossings_and_negative_direction():
    x = np.arange(9, dtype=float).reshape(-1, 1)
    h = np.array([0, 1, 2, 3, 4, 3, 2, 1, 0], dtype=float) / 4.0
    v = h.copy()
    # contour 3/8 between x=1 (1/4) and x=2 (1/2): x = 1.5; mirrored at 6.5
    assert dg.fronts(x, h, v, [1.0], 3.0 / 8.0) == (1.5, 6.5)
    # towards -x the coordinates are s = -x: front at s = -1.5, rear at s = -6.5
    assert dg.fronts(x, h, v, [-1.0], 3.0 / 8.0) == (-6.5, -1.5)
    # a non-unit direction is normalised
    assert dg.fronts(x, h, v, [-3.0], 3.0 / 8.0) == (-6.5, -1.5)


def test_thin_particles_behind_a_leading_lump_are_not_the_front():
    # a thin film far ahead does not count: the front is the contour of the lump
    x = np.array([0.0, 1.0, 2.0, 3.0, 10.0, 11.0]).reshape(-1, 1)
    h = np.array([1.0, 1.0, 1.0, 0.5, 0.001, 0.001])
    rear, front = dg.fronts(x, h, h, [1.0], 0.75)
    assert front == 2.5  # between x=2 (h=1) and x=3 (h=0.5)
    assert rear == -0.5


def test_no_particle_reaches_threshold_or_empty():
    x, h, v = ramp_1d()
    r, f = dg.fronts(x, h, v, [1.0], 10.0)
    assert math.isnan(r) and math.isnan(f)
    r, f = dg.fronts(np.empty((0, 2)), np.empty(0), np.empty(0), [1.0, 0.0], 0.01)
    assert math.isnan(r) and math.isnan(f)
    r, f = dg.fronts(np.empty((0, 1)), np.empty(0), np.empty(0), [1.0], 0.01)
    assert math.isnan(r) and math.isnan(f)


def test_2d_front_is_the_extreme_wet_particle():
    gx, gy = np.meshgrid(np.arange(5.0), np.arange(3.0), indexing="ij")
    pos = np.column_stack([gx.ravel(), gy.ravel()])
    h = (4.0 - pos[:, 0]) / 4.0  # 1 at x = 0 down to 0 at x = 4
    v = h.copy()
    assert dg.fronts(pos, h, v, [1.0, 0.0], 0.5) == (0.0, 2.0)
    # direction (0.6, 0.8): s = 0.6 x + 0.8 y over wet particles (x <= 2)
    rear, front = dg.fronts(pos, h, v, [0.6, 0.8], 0.5)
    assert rear == 0.0
    assert front == pytest.approx(0.6 * 2 + 0.8 * 2, abs=1e-15)
    with pytest.raises(ValueError):
        dg.fronts(pos, h, v, [1.0], 0.5)  # direction of the wrong length


def test_kinetic_energy_and_max_speed():
    vel = np.array([[3.0, 4.0], [0.0, 1.0]])
    assert dg.kinetic_energy(vel, np.array([2.0, 4.0]), 1000.0) == 0.5 * 1000.0 * (2 * 25 + 4 * 1)
    assert dg.max_speed(vel) == 5.0
    assert dg.kinetic_energy(np.array([-2.0, 1.0]), np.array([1.0, 1.0]), 2.0) == 5.0  # 1D, shape (N,)
    assert dg.max_speed(np.array([-2.0, 1.0])) == 2.0
    assert dg.kinetic_energy(np.empty((0, 2)), np.empty(0), 1000.0) == 0.0
    assert dg.max_speed(np.empty((0, 1))) == 0.0


def test_phase_summary_has_the_monitor_keys():
    x, h, v = ramp_1d()
    vel = np.full((h.size, 1), 2.0)
    out = dg.phase_summary({"position": x, "height": h, "volume": v, "velocity": vel}, 1000.0, [1.0], 5.0 / 16.0)
    assert out == {
        "front": 7.5,
        "rear": -0.5,
        "max_speed": 2.0,
        "volume": float(v.sum()),
        "kinetic_energy": 0.5 * 1000.0 * 4.0 * float(v.sum()),
    }


def test_runout_direction_defaults():
    assert dg.runout_direction(1).tolist() == [1.0]
    assert dg.runout_direction(2).tolist() == [1.0, 0.0]
    assert dg.runout_direction(1, bed_type="inclined_plane", bed_direction_deg=180.0).tolist() == [-1.0]
    u = dg.runout_direction(2, bed_type="inclined_plane", bed_direction_deg=90.0)
    assert u == pytest.approx([0.0, 1.0], abs=1e-15)
    assert dg.runout_direction(2, explicit=[3.0, 4.0]).tolist() == [0.6, 0.8]
    with pytest.raises(ValueError):
        dg.runout_direction(2, explicit=[1.0])
    with pytest.raises(ValueError):
        dg.runout_direction(1, explicit=[0.0])
