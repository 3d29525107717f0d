"""Terrain: DTM reading and checks, derivatives, sampling (MODEL.md section 3)."""

import math
from pathlib import Path

import numpy as np
import pytest

from debrisflow.terrain import (Terrain, TerrainError, generated, inclined_plane, load_dtm, slope_cos,
                                write_geotiff)

RYGGFONN = Path(__file__).resolve().parents[2] / "shared" / "data" / "ryggfonn"


def test_plane_round_trip_and_exact_gradient(tmp_path):
    """A 22 deg plane falling towards 30 deg, written as a GeoTIFF and read back:
    same transform and CRS, gradient exactly -tan(22)(cos 30, sin 30) everywhere
    (edges included), curvatures zero, cos(theta) = cos(22)."""
    ter = generated(inclined_plane(22.0, 30.0), (0.0, 200.0), (-50.0, 100.0), 5.0)
    path = write_geotiff(tmp_path / "plane.tif", ter)
    back = load_dtm(path)
    assert back.transform == ter.transform
    assert back.shape == ter.shape
    t = math.tan(math.radians(22.0))
    a = math.radians(30.0)
    # float32 storage of elevations up to ~100 m: gradients to ~1e-5
    assert np.allclose(back.zx, -t * math.cos(a), atol=2e-5)
    assert np.allclose(back.zy, -t * math.sin(a), atol=2e-5)
    for d2 in (back.zxx, back.zxy, back.zyy):
        assert np.abs(d2).max() < 2e-5
    assert np.allclose(slope_cos(back.zx, back.zy), math.cos(math.radians(22.0)), atol=1e-6)


def test_quadratic_bowl_second_derivatives_exact():
    """Z = 0.01 x^2 + 0.02 x y - 0.03 y^2: central differences are exact for
    quadratics, one-sided ones too at the edges (in float64)."""
    ter = generated(lambda X, Y: 0.01 * X**2 + 0.02 * X * Y - 0.03 * Y**2, (-20, 20), (-10, 10), 1.0)
    X, Y = np.meshgrid(*ter.cell_centres())
    assert np.allclose(ter.zx, 0.02 * X + 0.02 * Y, atol=1e-9)
    assert np.allclose(ter.zy, 0.02 * X - 0.06 * Y, atol=1e-9)
    assert np.allclose(ter.zxx, 0.02, atol=1e-9)
    assert np.allclose(ter.zxy, 0.02, atol=1e-9)
    assert np.allclose(ter.zyy, -0.06, atol=1e-9)


def test_sampling_bilinear_and_outside():
    ter = generated(inclined_plane(10.0), (0.0, 10.0), (0.0, 10.0), 1.0)
    s = ter.sample(np.array([2.5, 7.25, -1.0, 10.5]), np.array([3.5, 0.5, 5.0, 5.0]))
    t = math.tan(math.radians(10.0))
    assert np.allclose(s["z"][:2], [-t * 2.5, -t * 7.25])
    assert np.allclose(s["zx"][:2], -t)
    assert list(s["inside"]) == [True, True, False, False]
    assert np.isnan(s["z"][2:]).all()


def test_nodata_is_outside(tmp_path):
    ter = generated(inclined_plane(15.0), (0.0, 20.0), (0.0, 20.0), 1.0)
    z = ter.z.copy()
    z[5:8, 5:8] = np.nan
    path = write_geotiff(tmp_path / "holes.tif", Terrain(z=z, x0=ter.x0, y0=ter.y0, dx=ter.dx, crs=ter.crs))
    back = load_dtm(path)
    assert np.isnan(back.z[5:8, 5:8]).all() and np.isfinite(back.z).sum() == z.size - 9
    # derivatives next to the hole are one-sided, still the plane's
    assert np.allclose(back.zx[np.isfinite(back.z)], -math.tan(math.radians(15.0)), atol=1e-5)
    x, y = back.cell_centres()
    s = back.sample(np.array([x[6], x[15]]), np.array([y[6], y[15]]))
    assert list(s["inside"]) == [False, True]


def _raster(tmp_path, crs, transform):
    import rasterio

    p = tmp_path / "bad.tif"
    with rasterio.open(p, "w", driver="GTiff", height=4, width=4, count=1, dtype="float32", crs=crs,
                       transform=transform) as dst:
        dst.write(np.zeros((4, 4), np.float32), 1)
    return p


def test_bad_dtms_give_one_clear_message(tmp_path):
    from affine import Affine

    with pytest.raises(TerrainError, match="no such file"):
        load_dtm(tmp_path / "missing.tif")
    with pytest.raises(TerrainError, match="geographic"):
        load_dtm(_raster(tmp_path, "EPSG:4326", Affine(0.001, 0, 10, 0, -0.001, 60)))
    with pytest.raises(TerrainError, match="square cells"):
        load_dtm(_raster(tmp_path, "EPSG:32632", Affine(5, 0, 0, 0, -10, 0)))
    with pytest.raises(TerrainError, match="rotated"):
        load_dtm(_raster(tmp_path, "EPSG:32632", Affine(5, 1, 0, 1, -5, 0)))
    p = tmp_path / "text.tif"
    p.write_text("not a raster")
    with pytest.raises(TerrainError, match="not a raster"):
        load_dtm(p)


@pytest.mark.skipif(not (RYGGFONN / "dtm.tif").is_file(),
                    reason="the Ryggfonn DTM (../shared/data/ryggfonn/dtm.tif) is not beside the repository")
def test_ryggfonn_dtm_and_release_grid():
    """The real 5 m DTM (459 x 633 cells, 566-1619 m) and its release grid read
    on the same grid; the release is 508 cells of 1 m (12,700 m^2)."""
    dtm = load_dtm(RYGGFONN / "dtm.tif")
    assert dtm.shape == (633, 459) and dtm.dx == 5.0
    assert 560 < np.nanmin(dtm.z) < 570 and 1615 < np.nanmax(dtm.z) < 1625
    rel = load_dtm(RYGGFONN / "release_thickness.asc")
    assert rel.transform == dtm.transform
    assert np.count_nonzero(np.nan_to_num(rel.z) > 0) == 508
    slope = np.degrees(np.arctan(np.hypot(dtm.zx, dtm.zy)))
    assert 30 < np.nanmax(slope) < 90
