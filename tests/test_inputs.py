"""Input rasters and polygons brought onto the DTM grid (debrisflow.io.inputs)."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from affine import Affine

from debrisflow.io.inputs import check_release, read_on_grid
from debrisflow.io.vectors import inside, polygons_on_grid, read_polygons
from debrisflow.terrain import Terrain, TerrainError, generated, inclined_plane, load_dtm, write_geotiff

RYGGFONN = Path(__file__).resolve().parents[2] / "shared" / "data" / "ryggfonn"
F = "initial[0].region.thickness"
X0, Y0 = 500_000.0, 6_870_000.0  # UTM 32N, 62 deg N on the central meridian


def _dtm(dx=5.0, nx=40, ny=30):
    """A 10 deg plane in UTM coordinates; cell edges at X0 + k dx, Y0 + k dx."""
    return generated(inclined_plane(10.0), (X0 + dx / 2, X0 + (nx - 0.5) * dx),
                     (Y0 + dx / 2, Y0 + (ny - 0.5) * dx), dx)


def _tif(path, data, transform, crs="EPSG:32632", nodata=None):
    import rasterio

    data = np.asarray(data, dtype=np.float32)
    with rasterio.open(path, "w", driver="GTiff", height=data.shape[0], width=data.shape[1], count=1,
                       dtype="float32", crs=crs, transform=transform, nodata=nodata) as dst:
        dst.write(data, 1)
    return path


def _asc(path, data, xll, yll, cs, nodata=-9999, prj=None):
    rows = "\n".join(" ".join(f"{v:g}" for v in r) for r in np.asarray(data))
    path.write_text(f"ncols {data.shape[1]}\nnrows {data.shape[0]}\nxllcorner {xll}\nyllcorner {yll}\n"
                    f"cellsize {cs}\nNODATA_value {nodata}\n{rows}\n")
    if prj is not None:
        path.with_suffix(".prj").write_text(prj)
    return path


def _blob(nx, ny, dx, x0, y0, cx, cy, r):
    """A paraboloid thickness 2 (1 - d^2/r^2) m on a grid with top-left corner (x0, y0)."""
    x = x0 + dx * (np.arange(nx) + 0.5)
    y = y0 - dx * (np.arange(ny) + 0.5)
    X, Y = np.meshgrid(x, y)
    d2 = ((X - cx) ** 2 + (Y - cy) ** 2) / r**2
    return np.where(d2 < 1, 2.0 * (1 - d2), 0.0), X, Y


def _factor(warning):
    return float(re.search(r"rescaled by ([0-9.]+)", warning).group(1))


# ------------------------------------------------------------------ rasters
def test_same_grid_read_as_is(tmp_path):
    dtm = _dtm()
    th = np.zeros(dtm.shape)
    th[10:14, 5:9] = 1.5
    p = write_geotiff(tmp_path / "t.tif", dtm, th)
    out, warns = read_on_grid(p, dtm, F)
    assert warns == [] and out.shape == dtm.shape
    assert np.array_equal(out, th)
    assert check_release(out, dtm, F, p) == pytest.approx(16 * 1.5 * 25.0, rel=1e-12)


def test_missing_file_and_not_a_raster(tmp_path):
    with pytest.raises(TerrainError, match=r"gone\.tif: initial\[0\]\.region\.thickness: no such file"):
        read_on_grid(tmp_path / "gone.tif", _dtm(), F)
    p = tmp_path / "junk.tif"
    p.write_text("no raster here")
    with pytest.raises(TerrainError, match=r"junk\.tif: .*not a raster"):
        read_on_grid(p, _dtm(), F)
    with pytest.raises(TerrainError, match=r"kind 'volume' unknown; allowed: thickness, porosity, depth"):
        read_on_grid(p, _dtm(), F, kind="volume")


def test_asc_without_prj_assumes_the_dtm_crs(tmp_path):
    """A CRS-less raster is taken in the DTM's CRS: silently on the DTM's own
    cells (plainly made on that grid), with a warning naming it elsewhere."""
    from rasterio.crs import CRS

    dtm = _dtm()
    th = np.zeros(dtm.shape)
    th[3, 4] = 2.0
    p = _asc(tmp_path / "rel.asc", th, X0, Y0, 5.0)
    out, warns = read_on_grid(p, dtm, F)
    assert warns == []
    assert out[3, 4] == 2.0 and out.sum() == 2.0
    off = _asc(tmp_path / "off.asc", th, X0 + 2.5, Y0, 5.0)  # half a cell off the DTM's cells: resampled
    _, warns_off = read_on_grid(off, dtm, F)
    crs_warn = [w for w in warns_off if "no CRS" in w]  # (the other says how it was resampled)
    assert len(crs_warn) == 1 and "off.asc" in crs_warn[0] and "initial[0].region.thickness" in crs_warn[0]
    assert "not on the DTM's cells" in crs_warn[0] and "EPSG:32632" in crs_warn[0]
    q = _asc(tmp_path / "rel2.asc", th, X0, Y0, 5.0, prj=CRS.from_epsg(32632).to_wkt(version="WKT1_ESRI"))
    out2, warns2 = read_on_grid(q, dtm, F)
    assert warns2 == [] and np.array_equal(out, out2)
    # neither has a CRS (a hand-built Terrain): taken as the same, resampled planar (3 m cells onto 5 m)
    bare = Terrain(z=dtm.z, x0=dtm.x0, y0=dtm.y0, dx=dtm.dx)
    r = _asc(tmp_path / "r3.asc", th[:10, :10], X0 + 1.0, Y0, 3.0)
    out3, warns3 = read_on_grid(r, bare, F)
    assert "neither the raster nor the DTM has a CRS" in warns3[0] and out3.sum() * 25 == pytest.approx(2.0 * 9)


def _other_zone_raster(tmp_path, dtm):
    """A 5 m thickness raster in UTM 33N over the DTM, a 1 m block inside it."""
    from rasterio.warp import transform_bounds

    from debrisflow.io.inputs import dtm_bounds

    b = transform_bounds("EPSG:32632", "EPSG:32633", *dtm_bounds(dtm))
    x0, y1 = math.floor(b[0]) - 20, math.ceil(b[3]) + 20
    data = np.zeros((int((y1 - b[1]) / 5) + 10, int((b[2] - x0) / 5) + 10))
    data[15:25, 20:30] = 1.0  # 100 cells, 2500 m3, well inside the DTM
    return _tif(tmp_path / "zone33.tif", data, Affine(5, 0, x0, 0, -5, y1), crs="EPSG:32633"), 2500.0


def test_other_crs_is_an_error_unless_reproject(tmp_path):
    dtm = _dtm()
    p, vol = _other_zone_raster(tmp_path, dtm)
    with pytest.raises(TerrainError) as e:
        read_on_grid(p, dtm, F)
    msg = str(e.value)
    assert "zone33.tif" in msg and F in msg and "EPSG:32633" in msg and "EPSG:32632" in msg
    assert "reproject" in msg
    out, warns = read_on_grid(p, dtm, F, reproject=True)
    assert any("reprojected from EPSG:32633 to the DTM's EPSG:32632" in w for w in warns)
    # scale factors of the two zones differ by ~0.1% here: volume to 1%
    assert out.sum() * 25.0 == pytest.approx(vol, rel=1e-2)
    assert check_release(out, dtm, F, p) == pytest.approx(vol, rel=1e-2)


@pytest.mark.parametrize("src_dx, method", [(2.0, "average"), (10.0, "bilinear"), (4.0, "average")])
def test_resampling_conserves_volume(tmp_path, src_dx, method):
    """A paraboloid blob (radius 30 m) on a grid of another cell size and origin
    onto the 5 m DTM: warning from what to what; volume equal to the source's to
    1e-9 (the rescale), the resampler itself within 3% (the rescale factor),
    the centroid within a fifth of a DTM cell."""
    dtm = _dtm()
    ox, oy = X0 + 3.3, Y0 + 30 * 5.0 - 1.7
    n = int(160 / src_dx)
    blob, X, Y = _blob(n, int(140 / src_dx), src_dx, ox, oy, X0 + 95.0, Y0 + 70.0, 30.0)
    p = _tif(tmp_path / "blob.tif", blob, Affine(src_dx, 0, ox, 0, -src_dx, oy))
    out, warns = read_on_grid(p, dtm, F)
    assert len(warns) == 1
    w = warns[0]
    assert "blob.tif" in w and F in w and f"cells of {src_dx:g} m" in w and "cells of 5 m" in w and method in w
    v_src = blob.astype(np.float32).sum(dtype=np.float64) * src_dx**2  # as stored
    assert out.sum() * 25.0 == pytest.approx(v_src, rel=1e-9)
    assert abs(_factor(w) - 1) < 0.03
    xc, yc = dtm.cell_centres()
    Xd, Yd = np.meshgrid(xc, yc)
    assert abs((out * Xd).sum() / out.sum() - (blob * X).sum() / blob.sum()) < 1.0
    assert abs((out * Yd).sum() / out.sum() - (blob * Y).sum() / blob.sum()) < 1.0
    assert out.min() >= 0


def test_partial_overlap_keeps_the_volume_inside(tmp_path):
    """A uniform 1 m raster of 3 m cells straddling the DTM's east edge
    (x0 + 200 m): the volume on the DTM is the overlap's, 1 m x 30 m x 45 m."""
    dtm = _dtm()
    left = X0 + 170.0
    p = _tif(tmp_path / "edge.tif", np.ones((15, 20)), Affine(3.0, 0, left, 0, -3.0, Y0 + 100.0))
    out, warns = read_on_grid(p, dtm, F)
    assert len(warns) == 1 and "cells of 3 m" in warns[0]
    assert out.sum() * 25.0 == pytest.approx(1.0 * (X0 + 200.0 - left) * 45.0, rel=1e-9)
    assert check_release(out, dtm, F, p) == pytest.approx(1350.0, rel=1e-9)


def test_aligned_subgrid_copied_exactly(tmp_path):
    """The DTM's 5 m cells, another extent: copied without interpolation, 0 elsewhere."""
    dtm = _dtm()
    sub = (np.arange(12.0).reshape(3, 4) / 10).astype(np.float32)
    top_left = (X0 + 5 * 7, Y0 + 150 - 5 * 4)  # DTM row 4, column 7
    p = _tif(tmp_path / "sub.tif", sub, Affine(5, 0, top_left[0], 0, -5, top_left[1]))
    out, warns = read_on_grid(p, dtm, F)
    assert np.array_equal(out[4:7, 7:11], sub) and out.sum() == pytest.approx(sub.sum())
    assert len(warns) == 1 and "without resampling" in warns[0] and "covers only 12 of its 1200" in warns[0]


def test_nodata_counts_as_zero(tmp_path):
    dtm = _dtm()
    th = np.full(dtm.shape, 0.5)
    th[2:5, 2:5] = -9999.0
    p = write_geotiff(tmp_path / "nd.tif", dtm, th)
    out, _ = read_on_grid(p, dtm, F)
    assert (out[2:5, 2:5] == 0).all() and out.sum() == pytest.approx(0.5 * (1200 - 9))


def test_negative_thickness_and_depth_are_errors(tmp_path):
    dtm = _dtm()
    th = np.zeros(dtm.shape)
    th[1, 1:4] = [-0.5, -0.25, -0.1]
    p = write_geotiff(tmp_path / "neg.tif", dtm, th)
    with pytest.raises(TerrainError) as e:
        read_on_grid(p, dtm, F)
    m = str(e.value)
    assert "neg.tif" in m and F in m and "3 cells have negative thickness" in m and "-0.5" in m and ">= 0" in m
    with pytest.raises(TerrainError, match=r"erosion\.depth: 3 cells have negative erodible depth \(minimum -0\.5"):
        read_on_grid(p, dtm, "erosion.depth", kind="depth")


def test_porosity_range_and_bilinear(tmp_path):
    dtm = _dtm()
    n = np.full(dtm.shape, 0.4)
    n[0, 0], n[5, 5] = 1.2, -0.1
    p = write_geotiff(tmp_path / "por.tif", dtm, n)
    with pytest.raises(TerrainError) as e:
        read_on_grid(p, dtm, "initial[0].region.porosity_file", kind="porosity")
    m = str(e.value)
    assert "por.tif" in m and "porosity_file" in m and "2 cells" in m and "max 1.2" in m and "min -0.1" in m
    assert "[0, 1]" in m
    # a valid linear porosity field on a 10 m grid over part of the DTM: bilinear keeps a linear field
    xs = X0 + 10 * (np.arange(10) + 0.5)
    lin = np.tile(0.2 + 0.002 * (xs - X0), (8, 1))
    q = _tif(tmp_path / "por10.tif", lin, Affine(10, 0, X0, 0, -10, Y0 + 150))
    out, warns = read_on_grid(q, dtm, "initial[0].region.porosity_file", kind="porosity")
    assert "bilinear" in warns[0] and "cells of 10 m" in warns[0]
    xc, _ = dtm.cell_centres()
    inner = (xc > X0 + 5) & (xc < X0 + 95)
    assert np.allclose(out[3:12][:, inner], 0.2 + 0.002 * (xc[inner] - X0), atol=1e-6)
    assert np.isnan(out[-1]).all()  # the raster covers y >= Y0 + 70 only: NaN (not given) below


def test_no_overlap_and_empty_release(tmp_path):
    dtm = _dtm()
    far = _tif(tmp_path / "far.tif", np.ones((4, 4)), Affine(5, 0, X0 + 10_000, 0, -5, Y0))
    with pytest.raises(TerrainError, match=r"far\.tif: initial\[0\]\.region\.thickness: the raster .* does not "
                                           r"overlap the DTM"):
        read_on_grid(far, dtm, F)
    with pytest.raises(TerrainError, match=r"far\.tif: .*lies entirely outside the DTM"):
        check_release(np.ones(dtm.shape), dtm, F, far)
    with pytest.raises(TerrainError, match=r"no DTM cell has thickness > 0"):
        check_release(np.zeros(dtm.shape), dtm, F, "initial[0].region")
    with pytest.raises(TerrainError, match=r"shape \(2, 2\)"):
        check_release(np.zeros((2, 2)), dtm, F, "x")


def test_release_on_nodata_is_an_error():
    dtm = _dtm()
    z = dtm.z.copy()
    z[10:12, 20] = np.nan
    holed = Terrain(z=z, x0=dtm.x0, y0=dtm.y0, dx=dtm.dx, crs=dtm.crs)
    th = np.zeros(dtm.shape)
    th[9:13, 18:22] = 1.0
    with pytest.raises(TerrainError) as e:
        check_release(th, holed, F, "rel.tif")
    m = str(e.value)
    x, y = dtm.x0 + 20 * 5, dtm.y0 - 10 * 5
    assert "rel.tif" in m and "2 cells with thickness > 0 lie on NODATA" in m and f"x = {x:.2f}, y = {y:.2f}" in m


@pytest.mark.skipif(not (RYGGFONN / "release_thickness.asc").is_file(),
                    reason="the Ryggfonn data (../shared/data/ryggfonn) is not beside the repository")
def test_ryggfonn_release_on_its_dtm():
    """508 cells up to 1 m (edge cells partly covered), on the DTM's grid and CRS
    (from the .prj): no warning; volume sum(h) dx^2 = 11,158 m3 (README: about 11,160)."""
    dtm = load_dtm(RYGGFONN / "dtm.tif")
    p = RYGGFONN / "release_thickness.asc"
    th, warns = read_on_grid(p, dtm, F)
    assert warns == []
    assert np.count_nonzero(th > 0) == 508 and th.max() == 1.0
    assert check_release(th, dtm, F, p) == pytest.approx(11158.0, abs=1.0)
    # a window of the DTM around the release: the raster's cells copied, no warning
    from rasterio.windows import Window

    win = load_dtm(RYGGFONN / "dtm.tif", window=Window(280, 520, 60, 50))
    part, warns = read_on_grid(p, win, F)
    assert warns == [] and np.array_equal(part, th[520:570, 280:340]) and np.count_nonzero(part) > 100


# ------------------------------------------------------------------ polygons
# GeoJSON through io/vectors.py (pyogrio + shapely); shapefile, GeoPackage and
# the CRS rules for every format are in tests/test_vectors.py.
def _gj(tmp_path, obj, name="rel.geojson"):
    p = tmp_path / name
    p.write_text(json.dumps(obj))
    return p


def _square(x0, y0, s):
    return [[x0, y0], [x0 + s, y0], [x0 + s, y0 + s], [x0, y0 + s], [x0, y0]]


def test_polygons_with_holes_multipolygons_and_thickness(tmp_path):
    dtm = _dtm()
    a = X0 + 20.0, Y0 + 20.0
    fc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"thickness": 2.0},
         "geometry": {"type": "Polygon", "coordinates": [_square(*a, 60), _square(a[0] + 20, a[1] + 20, 20)]}},
        {"type": "Feature", "properties": {"thickness": None},
         "geometry": {"type": "MultiPolygon", "coordinates": [[_square(X0 + 100, Y0 + 10, 30)],
                                                              [_square(X0 + 150, Y0 + 10, 20)]]}},
    ]}
    polys = read_polygons(_gj(tmp_path, fc), "initial[1].region", dtm)
    assert [p.geometry.geom_type for p in polys] == ["Polygon", "MultiPolygon"]
    assert [len(p.geometry.interiors) for p in polys[:1]] == [1]
    assert [p.thickness for p in polys] == [2.0, None]
    assert [p.geometry.area for p in polys] == [60 * 60 - 20 * 20, 30 * 30 + 20 * 20]
    ins = inside(polys[0].geometry, np.array([a[0] + 10, a[0] + 30, a[0] + 70]),
                 np.array([a[1] + 10, a[1] + 30, a[1] + 10]))
    assert list(ins) == [True, False, False]  # in the ring, in the hole, outside
    th = polygons_on_grid(polys, dtm, "initial[1].region", default_thickness=0.5)
    assert (th == 2.0).sum() * 25 == pytest.approx(60 * 60 - 20 * 20)
    assert (th == 0.5).sum() * 25 == pytest.approx(30 * 30 + 20 * 20)
    with pytest.raises(TerrainError, match=r"initial\[1\]\.region: feature 1 \(FID 1\) has no thickness"):
        polygons_on_grid(polys, dtm, "initial[1].region")


def test_geojson_crs_member(tmp_path):
    dtm = _dtm()
    poly = {"type": "Polygon", "coordinates": [_square(X0 + 10, Y0 + 10, 20)]}
    ok = dict(poly, crs={"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32632"}})
    assert len(read_polygons(_gj(tmp_path, ok), "f", dtm)) == 1
    bad = dict(poly, crs={"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32633"}})
    with pytest.raises(TerrainError) as e:
        read_polygons(_gj(tmp_path, bad, "z33.geojson"), "initial[0].region", dtm)
    m = str(e.value)
    assert "z33.geojson" in m and "initial[0].region.file" in m and "EPSG:32633" in m and "EPSG:32632" in m
    assert "must be in the DTM's CRS" in m


def test_geojson_in_degrees_is_an_error_but_local_metres_are_fine(tmp_path):
    dtm = _dtm()
    deg = {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon",
                                                             "coordinates": [_square(9.0, 61.9, 0.001)]}}
    with pytest.raises(TerrainError, match=r"lonlat\.geojson: initial\[0\]\.region\.file: .*seem to be lon/lat "
                                           r"degrees.*must be in the DTM's CRS"):
        read_polygons(_gj(tmp_path, deg, "lonlat.geojson"), "initial[0].region", dtm)
    local = generated(inclined_plane(20.0), (0.5, 99.5), (0.5, 49.5), 1.0)  # coordinates 0..100 m
    small = {"type": "Polygon", "coordinates": [_square(10.0, 10.0, 5.0)]}
    assert len(read_polygons(_gj(tmp_path, small), "f", local)) == 1


def test_geojson_bad_inputs(tmp_path):
    dtm = _dtm()
    f = "initial[0].region"
    p = tmp_path / "broken.geojson"
    p.write_text('{"type": "Polygon",\n "coordinates": [}')
    with pytest.raises(TerrainError, match=r"broken\.geojson: initial\[0\]\.region\.file: not a vector file "
                                           r"pyogrio \(GDAL\) can read"):
        read_polygons(p, f, dtm)
    line = {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}
    with pytest.raises(TerrainError, match=r"\.region\.file: feature 0 \(FID 0\) has geometry 'LineString'; "
                                           r"allowed: Polygon, MultiPolygon"):
        read_polygons(_gj(tmp_path, line), f, dtm)
    neg = {"type": "Feature", "properties": {"thickness": -1},
           "geometry": {"type": "Polygon", "coordinates": [_square(X0 + 10, Y0 + 10, 20)]}}
    with pytest.raises(TerrainError, match=r"\.region\.thickness_attribute: feature 0 \(FID 0\) has thickness = -1; "
                                           r"a number >= 0 \(m\) is required"):
        read_polygons(_gj(tmp_path, neg), f, dtm)
    away = {"type": "Polygon", "coordinates": [_square(X0 + 5000, Y0, 20)]}
    with pytest.raises(TerrainError, match=r"feature 0 \(FID 0\) \(.*\) lies entirely outside the DTM"):
        read_polygons(_gj(tmp_path, away), f, dtm)
    two = {"type": "Polygon", "coordinates": [[[X0, Y0], [X0 + 1, Y0], [X0, Y0]]]}
    with pytest.raises(TerrainError, match=r"feature 0 \(FID 0\) is not a valid polygon \(Too few points"):
        read_polygons(_gj(tmp_path, two), f, dtm)
    with pytest.raises(TerrainError, match=r"has geometry 'Point'; allowed: Polygon, MultiPolygon"):
        read_polygons(_gj(tmp_path, {"type": "Point", "coordinates": [0, 0]}), f, dtm)
    with pytest.raises(TerrainError, match=r"none\.geojson: initial\[0\]\.region\.file: no such file"):
        read_polygons(tmp_path / "none.geojson", f, dtm)


def test_release_raster_is_checked_where_the_case_file_says(tmp_path, monkeypatch):
    """The release raster's placement check opened its path relative to the
    current directory: a valid case was refused ('lies entirely outside the
    DTM') when another file of the same name, elsewhere on the map, sat in the
    directory the run was started from. It now checks the file it reads, the
    one beside the case file."""
    from debrisflow.verification.runner import run_dict

    case_dir, cwd = tmp_path / "case", tmp_path / "elsewhere"
    case_dir.mkdir()
    cwd.mkdir()
    terrain = generated(inclined_plane(20.0), (0.0, 100.0), (0.0, 50.0), 1.0)
    write_geotiff(case_dir / "dtm.tif", terrain)
    th = np.zeros(terrain.shape)
    th[10:20, 10:20] = 1.0
    write_geotiff(case_dir / "rel.tif", terrain, th)
    far = Terrain(terrain.z, terrain.x0 + 1e5, terrain.y0, terrain.dx, terrain.crs)
    write_geotiff(cwd / "rel.tif", far, th)  # the same name, 100 km away
    monkeypatch.chdir(cwd)
    run = run_dict(dict(
        dimension=2, bed=dict(type="dtm", file="dtm.tif"),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="raster", thickness="rel.tif"), porosity=0.0)],
        numerics=dict(particle_spacing=2.0), time=dict(end=0.05)), case_dir)
    assert run.stats.status == "complete"
    # 100 m^2 x 1 m measured normal to the 20 deg bed (thickness_measured default): 100 / cos 20 deg vertically
    volume = float(run.snapshots[0].phases["solid"]["volume"].sum())
    assert volume == pytest.approx(100.0 / math.cos(math.radians(20.0)), rel=1e-6)
