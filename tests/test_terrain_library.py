"""Generated terrains (debrisflow.terrain_library): geometry checked with numbers
from the DTM's own finite differences, releases, walls, the registry."""

import math

import numpy as np
import pytest
from rasterio.crs import CRS

from debrisflow import terrain_library as tl
from debrisflow.io.inputs import check_release
from debrisflow.io.vectors import polygons_on_grid
from debrisflow.terrain import Terrain, TerrainError

COARSE = {"plane": 5.0, "plane_to_flat": 2.0, "bump_lake": 0.5, "smooth_bump": 0.5, "usgs_flume": 0.5,
          "sham_tseng_like": 5.0, "rough_slope": 10.0}


def _deg(t):
    return np.degrees(np.arctan(t))


def _bed_volume(ter: Terrain, rel: tl.Release) -> float:
    """sum over cells whose centre is in the polygon of h sqrt(1 + |grad Z|^2) dx^2."""
    th = polygons_on_grid([([rel.vertices], rel.thickness)], ter, "initial[0]")
    return float((th * np.sqrt(1 + ter.zx**2 + ter.zy**2)).sum()) * ter.dx**2


@pytest.mark.parametrize("name", sorted(tl.GENERATORS))
def test_every_generator_builds_a_finite_projected_terrain(name):
    ter = tl.build(name, COARSE[name])
    assert isinstance(ter, Terrain) and ter.dx == COARSE[name]
    assert np.isfinite(ter.z).all() and np.isfinite(ter.zx).all()
    assert CRS.from_wkt(ter.crs).to_epsg() == 32632
    assert (name in tl.WALLS) == (len(tl.walls(name)) > 0)


@pytest.mark.parametrize("name", sorted(tl.RELEASES))
def test_every_release_lies_on_its_terrain(name):
    ter = tl.build(name, COARSE[name])
    rel = tl.release(name)
    th = polygons_on_grid([([rel.vertices], rel.thickness)], ter, "initial[0]")
    assert check_release(th, ter, "initial[0]", name) > 0
    x, y = rel.vertices[:, 0], rel.vertices[:, 1]
    assert rel.plan_area == pytest.approx(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    case = rel.as_case()
    assert case["region"]["shape"] == "polygon" and len(case["region"]["vertices"]) == 4


def test_plane():
    ter = tl.plane(cell_size=2.0, angle_deg=25.0, length=60.0, width=20.0)
    assert np.allclose(_deg(-ter.zx), 25.0, atol=1e-9) and np.abs(ter.zy).max() < 1e-12
    xs, _ = ter.cell_centres()
    assert np.allclose(ter.z[0], (60.0 - xs) * math.tan(math.radians(25.0)))
    assert ter.shape == (10, 30)


def test_plane_to_flat_sharp_kink_and_arc():
    """R = 0: 30 deg for x < 0, flat for x > 0 (cells one away from the kink).
    R = 20 m: curvature Z_xx / (1 + Z_x^2)^1.5 = 1/R on the arc to 1e-3,
    slope continuous (neighbouring Z_x differ by at most Z_xx dx = dx/R (1 + tan^2 30)^1.5
    + 1%, against tan 30 / 2 = 0.29 for the kink's central difference)."""
    dx = 0.5
    sharp = tl.plane_to_flat(cell_size=dx, angle_deg=30.0, slope_length=40.0, flat_length=30.0, width=4.0)
    xs, _ = sharp.cell_centres()
    zx = sharp.zx[1]
    assert np.allclose(_deg(-zx[xs < -dx]), 30.0, atol=1e-9) and np.allclose(zx[xs > dx], 0.0, atol=1e-12)
    assert sharp.z[1][xs > 0].max() == 0.0
    assert np.nanmax(sharp.z) == pytest.approx(40.0 * 0.5, abs=dx)  # H = L sin 30
    R = 20.0
    ter = tl.plane_to_flat(cell_size=dx, angle_deg=30.0, slope_length=40.0, flat_length=30.0, width=4.0,
                           transition_radius=R)
    a = R * math.tan(math.radians(15.0))
    zx, zxx = ter.zx[1], ter.zxx[1]
    arc = (xs > -a * math.cos(math.radians(30)) + dx) & (xs < a - dx)
    assert arc.sum() > 15
    assert np.allclose(zxx[arc] / (1 + zx[arc] ** 2) ** 1.5, 1 / R, rtol=1e-3)
    assert np.abs(np.diff(zx)).max() <= dx / R * (4 / 3) ** 1.5 * 1.01
    assert np.abs(np.diff(sharp.zx[1])).max() > 0.28
    assert np.allclose(_deg(-zx[xs < -a - dx]), 30.0, atol=1e-9) and np.allclose(zx[xs > a + dx], 0, atol=1e-12)
    rel = tl.plane_to_flat_release(angle_deg=30.0, slope_length=40.0, flat_length=30.0, width=20.0,
                                   transition_radius=R)
    wide = tl.plane_to_flat(cell_size=dx, angle_deg=30.0, slope_length=40.0, flat_length=30.0, width=20.0,
                            transition_radius=R)
    assert rel.info["z_c"] == pytest.approx(-rel.info["x_c"] * math.tan(math.radians(30)))
    assert rel.volume == pytest.approx(_bed_volume(wide, rel), rel=0.05)  # 8 x 7.3 cells


def test_smooth_bump():
    """0.2 m at its centre (a cell centre), 0.2/e at one radius, slope at most 0.2 sqrt(2/e)/1.5 = 0.11."""
    ter = tl.smooth_bump(cell_size=0.1)
    xs, ys = ter.cell_centres()
    i, j = int(np.argmin(np.abs(ys))), int(np.argmin(np.abs(xs - 10.0)))
    assert ter.z[i, j] == pytest.approx(0.2, abs=1e-12)
    j1 = int(np.argmin(np.abs(xs - 11.5)))
    assert ter.z[i, j1] == pytest.approx(0.2 / np.e, rel=1e-9)
    slope = np.hypot(ter.zx, ter.zy)
    assert slope.max() == pytest.approx(0.2 * np.sqrt(2 / np.e) / 1.5, rel=2e-2)


def test_bump_lake():
    """Z = max(0, 0.2 - 0.05 r^2) around (10, 0): 0.2 at the centre cell, 0 from
    r = 2 m; the lake's surface Z + h = 0.5 everywhere."""
    ter = tl.bump_lake(cell_size=0.25)
    xs, ys = ter.cell_centres()
    i, j = np.unravel_index(np.argmax(ter.z), ter.shape)
    assert (xs[j], ys[i]) == (10.0, 0.0) and ter.z[i, j] == pytest.approx(0.2, abs=1e-15)
    X, Y = np.meshgrid(xs, ys)
    r = np.hypot(X - 10, Y)
    assert (ter.z[r >= 2.0] == 0).all() and (ter.z[r < 1.9] > 0).all()
    assert xs[0] == 0 and xs[-1] == 25 and ys[0] == 5 and ys[-1] == -5
    h = tl.bump_lake_water(ter)
    assert np.allclose(ter.z + h, 0.5) and h.min() == pytest.approx(0.3)
    hn = tl.bump_lake_water(ter, measured="bed_normal")
    assert (hn <= h).all() and hn[i, j] == pytest.approx(0.3)


def test_usgs_flume_geometry():
    """At 0.25 m cells, from the DTM's finite differences: 31 deg on the chute,
    2.5 deg on the pad, curvature 1/10 m^-1 on the transition (to 1e-3); the
    walls 2 m apart, ending where the pad begins, the back wall 4.7 m up the
    bed from the gate; the hopper holds 10 m3 (bed-normal h times bed area)."""
    ter = tl.usgs_flume(cell_size=0.25)
    g = tl._UsgsFlume(**tl._bind("usgs_flume", {}))
    xs, ys = ter.cell_centres()
    zx, zxx = ter.zx[ter.shape[0] // 2], ter.zxx[ter.shape[0] // 2]
    assert np.abs(ter.zy).max() < 1e-9
    chute = (xs > g.x_back) & (xs < g.x_arc - 0.25)
    assert chute.sum() > 280 and np.allclose(_deg(-zx[chute]), 31.0, atol=1e-6)
    pad = xs > g.x_pad + 0.25
    assert pad.sum() > 150 and np.allclose(_deg(-zx[pad]), 2.5, atol=1e-6)
    arc = (xs > g.x_arc + 0.25) & (xs < g.x_pad - 0.25)
    assert arc.sum() >= 16
    assert np.allclose(zxx[arc] / (1 + zx[arc] ** 2) ** 1.5, 0.1, rtol=1e-3)
    assert ys.max() - ys.min() + 0.25 == pytest.approx(30.0) and xs.max() > g.x_pad + 39.5
    # walls
    (wall,) = tl.usgs_flume_walls()
    assert wall.shape == (4, 2)
    assert wall[3, 1] - wall[0, 1] == pytest.approx(2.0) and wall[2, 1] - wall[1, 1] == pytest.approx(2.0)
    assert wall[0, 0] == wall[3, 0] == pytest.approx(g.x_pad) and wall[1, 0] == wall[2, 0]
    # the walls end where the arc ends: 2.5 deg a metre beyond (the spline through the cells rings
    # by 0.27^k k cells past the curvature's jump), > 7 deg a metre before (8.2 on the arc)
    s = ter.sample(np.array([wall[0, 0] + 1.0, wall[0, 0] - 1.0]), np.array([0.0, 0.0]))
    assert _deg(-s["zx"][0]) == pytest.approx(2.5, abs=2e-3) and _deg(-s["zx"][1]) > 7.0
    xb = wall[1, 0]
    assert math.hypot(xb, float(g.z(xb) - g.z(0.0))) == pytest.approx(4.7, rel=1e-12)
    assert float(g.z(g.x_pad)) == 0.0 and float(g.z(0.0)) == pytest.approx(41.592, abs=1e-3)
    # hopper contents
    rel = tl.usgs_flume_release()
    assert rel.volume == pytest.approx(10.0) and rel.thickness == pytest.approx(10 / 9.4)
    assert rel.porosity == pytest.approx(1 - 0.62)
    fine = tl.usgs_flume(cell_size=0.1, pad_length=2.0, pad_width=4.0)
    # cell centres inside: 40 of 40.29 cells along the hopper -> 0.7% short
    assert _bed_volume(fine, rel) == pytest.approx(10.0, rel=0.01)
    assert rel.vertices[:, 1].min() >= wall[0, 1] and rel.vertices[:, 0].min() >= xb


def test_sham_tseng_like_geometry():
    """At 5 m cells: the release (20 m x 16 m at x = 20..40) holds 600 m3 +- 1%
    (bed-normal thickness times bed area, summed on 1 m cells); thalweg slopes from the
    DTM: 35-40 deg on the source, 25-30 deg in the channel (x 80..300 m), 2-6 deg
    on the fan beyond x = 420 m; a 3 m deep channel; drop and distance from the
    source to the fan apex; energy-line reach at 24 deg on the fan, 20 and 30
    deg inside the domain; downhill everywhere (no pit to stop in)."""
    ter = tl.sham_tseng_like(cell_size=5.0)
    xs, _ = ter.cell_centres()
    s = ter.sample(xs[1:-1], np.zeros(xs.size - 2))
    slope = _deg(-s["zx"])
    x = xs[1:-1]
    assert ((slope[(x >= 20) & (x <= 40)] > 35) & (slope[(x >= 20) & (x <= 40)] < 40)).all()
    assert ((slope[(x >= 80) & (x <= 300)] > 25) & (slope[(x >= 80) & (x <= 300)] < 30)).all()
    assert ((slope[x >= 420] > 2) & (slope[x >= 420] < 6)).all()
    assert (ter.zx < 0).all()  # every cell falls towards +x
    g = tl._ShamTseng(**tl._bind("sham_tseng_like", {}))
    k = np.nonzero(slope < 8.0)[0][0]  # the fan begins where the DTM's thalweg is below 8 deg
    x_fan = x[k]
    drop = float(ter.sample(np.array([30.0]), np.array([0.0]))["z"][0] - s["z"][k])
    assert 300 < x_fan - 30 < 500 and 150 < drop < 250
    assert float(g.z(200.0, 60.0) - g.z(200.0, 0.0)) == pytest.approx(3.0, abs=1e-6)
    rel = tl.sham_tseng_release()
    assert rel.volume == 600.0 and rel.plan_area == 320.0 and 0.1 < rel.thickness < 5
    one = tl.sham_tseng_like(cell_size=1.0)  # cell edges on whole metres: the rectangle is 320 whole cells
    assert _bed_volume(one, rel) == pytest.approx(600.0, rel=0.01)
    assert one.sample(np.array([200.0]), np.array([0.0]))["zyy"][0] == pytest.approx(6 * 3 / 144, rel=0.03)
    # the analytic gradient (used for the bed area) is the one the DTM's central differences
    # converge to at second order (away from the bank edge |y| = b, where Z is C2 only)
    errs = []
    for ter_ in (one, tl.sham_tseng_like(cell_size=2.0)):
        X, Y = np.meshgrid(*ter_.cell_centres())
        gx, gy = g.gradient(X, Y)
        away = (np.abs(np.abs(Y) - 12.0) > 3.0)[2:-2, 2:-2]
        errs.append([np.abs(gx - ter_.zx)[2:-2, 2:-2][away].max(), np.abs(gy - ter_.zy)[2:-2, 2:-2][away].max()])
    (ex1, ey1), (ex2, ey2) = errs
    assert ex1 < 2e-3 and ey1 < 8e-3  # dx^2/6 max|Z_yyy| = 0.007 at 1 m
    assert ex2 / ex1 > 3.5 and ey2 / ey1 > 3.5
    assert 24 < rel.info["slope_deg_at_centre"] < 40
    r24, r20, r30 = rel.info["reach_24"], rel.info["reach_20"], rel.info["reach_30"]
    assert rel.info["fan_apex_x"] < r24 < r20 < 650 and 40 < r30 < r24


def test_build_errors_name_the_field_and_the_choices():
    with pytest.raises(TerrainError, match=r"bed\.generated\.name: 'flume' is not a known terrain; known: bump_lake, "
                                           r"plane, plane_to_flat, rough_slope, sham_tseng_like, smooth_bump, usgs_flume"):
        tl.build("flume", 1.0)
    with pytest.raises(TerrainError, match=r"bed\.generated\.parameters: 'angle' is not a parameter of terrain "
                                           r"'plane'; its parameters: angle_deg \(default 30\.0\), length"):
        tl.build("plane", 1.0, angle=20)
    with pytest.raises(TerrainError, match=r"parameters\.angle_deg: 95 is not allowed; an angle 0 < angle_deg < 90"):
        tl.build("plane", 1.0, angle_deg=95)
    with pytest.raises(TerrainError, match=r"parameters\.length: True is not allowed; a number is required"):
        tl.build("plane", 1.0, length=True)
    with pytest.raises(TerrainError, match=r"parameters\.pad_slope_deg: 40 is not allowed; an angle 0 < "
                                           r"pad_slope_deg < 31"):
        tl.build("usgs_flume", 1.0, pad_slope_deg=40)
    with pytest.raises(TerrainError, match=r"cell_size: 0.001 gives .* cells; at most"):
        tl.build("sham_tseng_like", 0.001)
    with pytest.raises(TerrainError, match=r"cell_size: -1 is not allowed"):
        tl.build("plane", -1)
    with pytest.raises(TerrainError, match=r"terrain 'plane' has no suggested release; terrains with one: "
                                           r"plane_to_flat, rough_slope, sham_tseng_like, usgs_flume"):
        tl.release("plane")
    with pytest.raises(TerrainError, match=r"'thick' is not a parameter of terrain 'usgs_flume'"):
        tl.release("usgs_flume", thick=2.0)
    assert tl.release("sham_tseng_like", volume=300.0, cell_size=5.0).volume == 300.0
    assert tl.walls("plane") == [] and len(tl.walls("usgs_flume", channel_width=3.0)) == 1


def test_rough_slope_is_one_ground_on_any_cells():
    """Z is a function of (x, y): the 5 m and 2.5 m grids agree at the common
    cell centres; slope 45 deg at the top, flat on the runout; gullies and
    noise of the stated sizes."""
    a, b = tl.rough_slope(cell_size=5.0), tl.rough_slope(cell_size=2.5)
    xa, ya = a.cell_centres()
    s = b.sample(np.repeat(xa[None, :], len(ya), 0).ravel(), np.repeat(ya[:, None], len(xa), 1).ravel())
    assert np.allclose(s["z"], a.z.ravel(), atol=0.2)  # the spline through 2.5 m cells of noise down to 5 m
    smooth = tl.rough_slope(cell_size=5.0, gully_depth=0.0, noise_rms=0.0)
    zx = smooth.zx[smooth.shape[0] // 2]
    assert _deg(-zx[1]) == pytest.approx(45.0, abs=0.5) and np.abs(zx[xa > 1010.0]).max() < 1e-9
    rough = a.z - smooth.z
    assert 1.2 < rough[:, xa > 1000.0].std() < 1.8  # noise_rms 1.5 (no gullies on the runout)
    assert rough[:, xa < 500.0].min() < -4.0  # gullies 4 m deep on the slope


def test_rough_slope_bad_parameters():
    with pytest.raises(TerrainError, match=r"bed\.generated\.parameters\.noise_rms: -1\.0 is not allowed; a number "
                                           r">= 0 is required"):
        tl.rough_slope(noise_rms=-1.0)
    with pytest.raises(TerrainError, match=r"noise_shortest: 200\.0 is not allowed; at most noise_longest"):
        tl.rough_slope(noise_shortest=200.0)
    with pytest.raises(TerrainError, match=r"seed: 1\.5 is not allowed; an integer >= 0 is required"):
        tl.rough_slope(seed=1.5)
