"""Release polygons from real vector files (debrisflow.io.vectors: pyogrio +
shapely) and ``bed.crs`` for a DTM without a CRS of its own.

Every file is written into pytest's tmp_path with pyogrio.raw.write (GDAL's
own drivers): ESRI Shapefile, GeoPackage, GeoJSON. The last tests read the
four real AvaFrame paths of ../shared/data/avaframe (skipped, with the reason,
where that folder is absent). The file runs in a few seconds (one short run).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from pyogrio.raw import write

from debrisflow.api import load_case, run_case
from debrisflow.config.loader import CaseError
from debrisflow.io.vectors import inside, missing_parts, polygons_on_grid, read_polygons, thicknesses
from debrisflow.setup import lower
from debrisflow.terrain import TerrainError, TerrainWindow, generated, inclined_plane, load_dtm, write_geotiff

AVAFRAME = Path(__file__).resolve().parents[2] / "shared" / "data" / "avaframe"
X0, Y0 = 500_000.0, 6_870_000.0  # UTM 32N (EPSG:32632, the generated terrains' CRS)
F = "initial[0].region"
FORMATS = {"shp": "ESRI Shapefile", "gpkg": "GPKG", "geojson": "GeoJSON"}


def _dtm(dx=5.0, nx=40, ny=30):
    """A 10 deg plane, cells X0..X0 + 200 m, Y0..Y0 + 150 m, EPSG:32632."""
    return generated(inclined_plane(10.0), (X0 + dx / 2, X0 + (nx - 0.5) * dx),
                     (Y0 + dx / 2, Y0 + (ny - 0.5) * dx), dx)


def _write(path, geoms, crs="EPSG:32632", layer=None, append=False, **attrs):
    """Features (shapely geometries) with the given attributes (lists; None
    or NaN is null) into ``path``; the driver from its extension."""
    path = Path(path)
    fields, data, masks = [], [], []
    for name, values in attrs.items():
        fields.append(name)
        null = np.array([v is None or (isinstance(v, float) and math.isnan(v)) for v in values])
        if all(isinstance(v, str) or v is None for v in values):
            data.append(np.array(["" if v is None else v for v in values], dtype=object))
        else:
            data.append(np.array([np.nan if n else v for v, n in zip(values, null)], dtype=np.float64))
        masks.append(null)
    wkb = np.array([shapely.to_wkb(g) for g in geoms], dtype=object)
    with warnings.catch_warnings():  # crs=None (a shapefile without .prj) is meant here
        warnings.filterwarnings("ignore", "'crs' was not provided")
        write(path, wkb, data, fields, field_mask=masks if fields else None, layer=layer, append=append,
              driver=FORMATS[path.suffix[1:]], crs=crs,
              geometry_type="Unknown" if path.suffix != ".shp" else "MultiPolygon")
    return path


def _box(x, y, w, h=None):
    return shapely.box(X0 + x, Y0 + y, X0 + x + w, Y0 + y + (w if h is None else h))


def _holed():
    """A 60 m square with a 20 m square hole: 3,200 m2."""
    return shapely.Polygon(_box(20, 20, 60).exterior.coords, [_box(40, 40, 20).exterior.coords])


def _multi():
    """Two squares of 30 m and 20 m: 1,300 m2."""
    return shapely.MultiPolygon([_box(100, 10, 30), _box(150, 10, 20)])


def _message(exc_info) -> str:
    return str(exc_info.value)


# ------------------------------------------------------------------ formats
@pytest.mark.parametrize("ext", sorted(FORMATS))
def test_every_format_reads_holes_multipolygons_and_null_thickness(tmp_path, ext):
    """The same two features in each format: a polygon with a hole (thickness
    1.5 m) and a multipolygon whose thickness is null (it takes the region's
    height, here 0.5 m). Areas exact (m2), the hole empty; on the 5 m DTM
    cells the areas are whole cells, so the cell counts are exact."""
    p = _write(tmp_path / f"rel.{ext}", [_holed(), _multi()], thickness=[1.5, None])
    polys = read_polygons(p, F, _dtm())
    assert [p.thickness for p in polys] == [1.5, None]
    assert [p.geometry.area for p in polys] == [3200.0, 1300.0]
    assert len(shapely.get_parts(polys[1].geometry)) == 2
    hole = inside(polys[0].geometry, [X0 + 50, X0 + 30], [Y0 + 50, Y0 + 30])
    assert list(hole) == [False, True]  # in the hole, in the ring
    assert list(thicknesses(polys, 0.5, p, F)) == [1.5, 0.5]
    th = polygons_on_grid(polys, _dtm(), F, default_thickness=0.5)
    assert (th == 1.5).sum() * 25 == 3200 and (th == 0.5).sum() * 25 == 1300


def test_thickness_attribute_named_absent_text_and_constant(tmp_path):
    """thickness_attribute picks a numeric attribute; numeric text counts; a
    layer without `thickness` gives every feature the region's height; a
    missing name, non-numeric text, a negative value and a null without a
    height are each one error naming the file, the field, the value and what
    is allowed."""
    dtm = _dtm()
    p = _write(tmp_path / "rel.gpkg", [_box(10, 10, 20), _box(50, 10, 20)], depth_m=[2.0, 3.0],
               label=["2.5", "x"], thickness=[-1.0, 1.0])
    assert [q.thickness for q in read_polygons(p, F, dtm, thickness_attribute="depth_m")] == [2.0, 3.0]
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm, thickness_attribute="label")
    m = _message(e)
    assert "rel.gpkg" in m and f"{F}.thickness_attribute" in m and "feature 1 (FID 2)" in m
    assert "label = 'x'" in m and "a number >= 0 (m) is required" in m
    with pytest.raises(TerrainError, match=r"rel\.gpkg: initial\[0\]\.region\.thickness_attribute: feature 0 "
                                           r"\(FID 1\) has thickness = -1\.0; a number >= 0 \(m\) is required"):
        read_polygons(p, F, dtm)  # `thickness` is taken by default when the layer has it
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm, thickness_attribute="depth")
    m = _message(e)
    assert "rel.gpkg" in m and f"{F}.thickness_attribute" in m and "no attribute 'depth'" in m
    assert "its attributes: depth_m, label, thickness" in m

    q = _write(tmp_path / "plain.shp", [_box(10, 10, 20)], name=["a"])
    polys = read_polygons(q, F, dtm)
    assert [r.thickness for r in polys] == [None]
    assert list(thicknesses(polys, 0.8, q, F)) == [0.8]
    with pytest.raises(TerrainError) as e:
        thicknesses(polys, None, q, f"{F}.thickness_attribute")
    m = _message(e)
    assert "plain.shp" in m and f"{F}.thickness_attribute" in m and "feature 0 (FID 0) has no thickness" in m
    assert "give every feature a thickness >= 0 (m) or the region's height" in m


# ------------------------------------------------------------------ CRS
def test_crs_of_the_file_must_be_the_dtms(tmp_path):
    """Another projected CRS, a lon/lat CRS, lon/lat numbers without a CRS:
    each one error naming the file, the field, both CRSs (or the numbers) and
    what to do; a shapefile without .prj in metres is read with a warning."""
    dtm = _dtm()
    p = _write(tmp_path / "utm33.shp", [_box(10, 10, 20)], crs="EPSG:32633", thickness=[1.0])
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm)
    m = _message(e)
    assert "utm33.shp" in m and f"{F}.file" in m and "CRS EPSG:32633 differs from the DTM's EPSG:32632" in m
    assert "ogr2ogr -t_srs EPSG:32632" in m

    deg = shapely.box(9.0, 61.9, 9.001, 61.901)
    q = _write(tmp_path / "wgs84.gpkg", [deg], crs="EPSG:4326", thickness=[1.0])
    with pytest.raises(TerrainError, match=r"wgs84\.gpkg: initial\[0\]\.region\.file: CRS EPSG:4326 \(lon/lat "
                                           r"degrees\) differs from the DTM's EPSG:32632"):
        read_polygons(q, F, dtm)
    r = _write(tmp_path / "noprj.shp", [deg], crs=None, thickness=[1.0])
    assert not r.with_suffix(".prj").exists()
    with pytest.raises(TerrainError) as e:
        read_polygons(r, F, dtm)
    m = _message(e)
    assert "noprj.shp" in m and f"{F}.file" in m and "(x 9..9.001, y 61.9..61.901)" in m
    assert "seem to be lon/lat degrees" in m and "the file must be in the DTM's CRS" in m

    ok = _write(tmp_path / "metres.shp", [_box(10, 10, 20)], crs=None, thickness=[1.0])
    warns = []
    assert len(read_polygons(ok, F, dtm, warnings=warns)) == 1
    assert len(warns) == 1 and "metres.shp" in warns[0] and "states no CRS" in warns[0] and "EPSG:32632" in warns[0]


def _asc(path, dtm, corner=True, prj=None):
    """The terrain as an ESRI ASCII grid (origin as xllcorner or xllcenter), no .prj unless given."""
    rows = "\n".join(" ".join(f"{v:.4f}" for v in r) for r in dtm.z)
    h = 0.0 if corner else 0.5 * dtm.dx
    key = "corner" if corner else "center"
    x_ll, y_ll = dtm.x0 - 0.5 * dtm.dx + h, dtm.y0 + 0.5 * dtm.dx - dtm.shape[0] * dtm.dx + h
    path.write_text(f"ncols {dtm.shape[1]}\nnrows {dtm.shape[0]}\nxll{key} {x_ll!r}\nyll{key} {y_ll!r}\n"
                    f"cellsize {dtm.dx!r}\nNODATA_value -9999\n{rows}\n")
    if prj is not None:
        path.with_suffix(".prj").write_text(prj)
    return path


@pytest.mark.parametrize("corner", [True, False], ids=["xllcorner", "xllcenter"])
def test_bed_crs_for_an_asc_without_prj(tmp_path, corner):
    """bed.crs gives a CRS-less DTM its CRS (both origin keywords, the same
    cells); without it, one error saying to set bed.crs; a raster with its
    own, other CRS and bed.crs is one error naming both."""
    from rasterio.crs import CRS

    dtm = _dtm()
    p = _asc(tmp_path / "dtm.asc", dtm, corner)
    t = load_dtm(p, crs="EPSG:31287")
    assert CRS.from_wkt(t.crs).to_epsg() == 31287
    assert (t.x0, t.y0, t.dx) == pytest.approx((dtm.x0, dtm.y0, dtm.dx), abs=1e-6)
    assert np.allclose(t.z, dtm.z, atol=1e-4)
    win = TerrainWindow(path=p, crs="EPSG:31287")
    assert CRS.from_wkt(win.crs).to_epsg() == 31287
    with pytest.raises(TerrainError) as e:
        load_dtm(p)
    m = _message(e)
    assert "dtm.asc" in m and "bed.file has no CRS" in m and "set bed.crs" in m and "EPSG:31287" in m

    write_geotiff(tmp_path / "utm.tif", dtm)  # EPSG:32632 of its own
    with pytest.raises(TerrainError) as e:
        load_dtm(tmp_path / "utm.tif", crs="EPSG:31287")
    m = _message(e)
    assert "utm.tif" in m and "bed.crs EPSG:31287" in m and "differs from the raster's own CRS EPSG:32632" in m
    assert "drop bed.crs or make it the raster's" in m
    assert CRS.from_wkt(load_dtm(tmp_path / "utm.tif", crs="EPSG:32632").crs).to_epsg() == 32632


def _case(path, bed, region, heights="porosity: 0.0", extra="", spacing=2.0, fluid=""):
    path.write_text(f"""dimension: 2
bed: {bed}
phases:
  solid: {{density: 2000, basal: {{law: coulomb, friction_angle_deg: 30}}}}
  {fluid}
initial:
  - region: {region}
    {heights}
    thickness_measured: vertical
numerics: {{particle_spacing: {spacing}}}
time: {{end: 0.2}}
output: {{plots: false}}
{extra}""")
    return path


def test_bed_crs_in_the_case_and_the_vector_crs_checked_against_it(tmp_path):
    """Validation: bed.crs must be a projected CRS in metres, for a DTM file.
    Setup: the release's CRS is checked against bed.crs (a shapefile in
    EPSG:32632 on a DTM declared EPSG:31287 is one error naming both)."""
    _asc(tmp_path / "dtm.asc", _dtm())
    _write(tmp_path / "rel.shp", [_box(40, 40, 20)], thickness=[1.0])  # .prj EPSG:32632
    for crs, allowed in (("EPSG:4326", "geographic (degrees)"), ("EPSG:99999", "not a CRS PROJ knows")):
        c = _case(tmp_path / "bad.yaml", f"{{type: dtm, file: dtm.asc, crs: '{crs}'}}",
                  "{shape: polygons, file: rel.shp}")
        with pytest.raises(CaseError) as e:
            load_case(c)
        m = str(e.value)
        assert "bad.yaml" in m and f"bed.crs = '{crs}'" in m and allowed in m
        assert "allowed: a projected CRS in metres" in m
    c = _case(tmp_path / "gen.yaml", "{type: dtm, generated: {name: plane, cell_size: 1.0}, crs: 'EPSG:31287'}",
              "{shape: polygons, file: rel.shp}")
    with pytest.raises(CaseError, match="'crs' is the CRS of a DTM 'file'"):
        load_case(c)
    c = _case(tmp_path / "other.yaml", "{type: dtm, file: dtm.asc, crs: 'EPSG:31287'}",
              "{shape: polygons, file: rel.shp}")
    loaded = load_case(c)
    with pytest.raises(TerrainError) as e:
        lower(loaded.case, loaded.directory)
    m = str(e.value)
    assert "rel.shp" in m and "initial[0].region.file" in m
    assert "CRS EPSG:32632 differs from the DTM's EPSG:31287" in m


# ------------------------------------------------------------------ layers, bad geometry, missing parts
def test_layers_of_a_geopackage(tmp_path):
    """One layer is read: the named one, or the file's only one; several
    without a name, or a name the file lacks, is an error listing them."""
    dtm = _dtm()
    p = _write(tmp_path / "two.gpkg", [_box(10, 10, 20)], layer="snow", thickness=[1.0])
    _write(p, [_box(50, 10, 20), _box(90, 10, 20)], layer="debris", append=True, thickness=[2.0, 3.0])
    assert [q.thickness for q in read_polygons(p, F, dtm, layer="debris")] == [2.0, 3.0]
    assert [q.thickness for q in read_polygons(p, F, dtm, layer="snow")] == [1.0]
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm)
    m = _message(e)
    assert "two.gpkg" in m and f"{F}.layer" in m and "the file has 2 layers (snow, debris)" in m
    assert "name the one with the release polygons" in m
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm, layer="rock")
    m = _message(e)
    assert "two.gpkg" in m and f"{F}.layer" in m and "no layer 'rock'; the file has: snow, debris" in m


def test_invalid_and_misplaced_polygons(tmp_path):
    """A self-intersecting ring (a bow tie) is an error with shapely's reason
    and where, not repaired; lines are not releases; a polygon off the DTM
    is an error with both extents."""
    dtm = _dtm()
    bow = shapely.Polygon([(X0 + 10, Y0 + 10), (X0 + 30, Y0 + 30), (X0 + 30, Y0 + 10), (X0 + 10, Y0 + 30)])
    assert not bow.is_valid
    p = _write(tmp_path / "bow.gpkg", [_box(50, 50, 10), bow], thickness=[1.0, 1.0])
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, dtm)
    m = _message(e)
    assert "bow.gpkg" in m and f"{F}.file" in m and "feature 1 (FID 2) is not a valid polygon (Self-intersection[" in m
    assert "500020 6870020" in m and "fix it in the GIS" in m
    line = _write(tmp_path / "line.geojson", [shapely.LineString([(X0, Y0), (X0 + 10, Y0 + 10)])], thickness=[1.0])
    with pytest.raises(TerrainError, match=r"line\.geojson: initial\[0\]\.region\.file: feature 0 \(FID 0\) has "
                                           r"geometry 'LineString'; allowed: Polygon, MultiPolygon"):
        read_polygons(line, F, dtm)
    away = _write(tmp_path / "away.shp", [_box(5000, 0, 20)], thickness=[1.0])
    with pytest.raises(TerrainError) as e:
        read_polygons(away, F, dtm)
    m = _message(e)
    assert "away.shp" in m and f"{F}.file" in m and "feature 0 (FID 0)" in m and "lies entirely outside the DTM" in m


def test_shapefile_parts_missing(tmp_path):
    """A shapefile without its .dbf (attributes) or .shx (index): one error
    naming what is missing, at setup and before a batch starts."""
    p = _write(tmp_path / "rel.shp", [_box(40, 40, 20)], thickness=[1.0])
    assert missing_parts(p) == []
    p.with_suffix(".dbf").unlink()
    with pytest.raises(TerrainError) as e:
        read_polygons(p, F, _dtm())
    m = _message(e)
    assert "rel.shp" in m and f"{F}.file" in m and "the shapefile's rel.dbf missing beside it" in m
    assert missing_parts(tmp_path / "x.gpkg") == []

    from debrisflow.batch import missing_inputs

    write_geotiff(tmp_path / "dtm.tif", _dtm())
    loaded = load_case(_case(tmp_path / "c.yaml", "{type: dtm, file: dtm.tif}", "{shape: polygons, file: rel.shp}"))
    assert missing_inputs(loaded) == [
        f"initial[0].region.file = 'rel.shp': the shapefile's rel.dbf is missing beside it ({tmp_path / 'rel.dbf'})"]


# ------------------------------------------------------------------ whole runs
def test_shapefile_release_on_asc_without_prj_runs(tmp_path):
    """End to end through the case file and api.run_case: a 30 deg plane
    written as an .asc without .prj (bed.crs EPSG:31287, 2 m cells, 200 m x
    120 m), a shapefile release in EPSG:31287 of a 20 m x 16 m rectangle and a
    10 m square hole, thickness 1.2 m from the attribute (vertical), spacing 2
    m (lattice points at odd metres, none on an edge: a point on an edge is
    outside), 0.2 s. The particles' volume equals area x thickness (220 m2 x
    1.2 m) within 3 % (the lattice's calibration), the run completes with no
    warning about CRSs and writes its rasters in EPSG:31287."""
    import rasterio
    from rasterio.crs import CRS

    x0, y0 = 200_000.0, 380_000.0  # MGI / Austria Lambert metres
    plane = generated(inclined_plane(30.0), (x0 + 1.0, x0 + 199.0), (y0 + 1.0, y0 + 119.0), 2.0,
                      crs="EPSG:31287")
    _asc(tmp_path / "dtm.asc", plane)
    rel = shapely.Polygon(shapely.box(x0 + 40, y0 + 52, x0 + 60, y0 + 68).exterior.coords,
                          [shapely.box(x0 + 44, y0 + 54, x0 + 54, y0 + 64).exterior.coords])
    _write(tmp_path / "release.shp", [rel], crs="EPSG:31287", thickness=[1.2])
    c = _case(tmp_path / "case.yaml", "{type: dtm, file: dtm.asc, crs: 'EPSG:31287'}",
              "{shape: polygons, file: release.shp}")
    loaded = load_case(c)
    setup = lower(loaded.case, loaded.directory)
    V = setup.phases["solid"].V.sum()
    assert V == pytest.approx(rel.area * 1.2, rel=0.03) and rel.area == 220.0
    assert setup.warnings == []
    res = run_case(loaded, output=tmp_path / "out", progress=False)
    assert res.ok, res.message
    with rasterio.open(tmp_path / "out" / "rasters" / "max_flow_depth.tif") as r:
        assert CRS.from_user_input(r.crs).to_epsg() == 31287


# ------------------------------------------------------------------ the real AvaFrame paths
@pytest.mark.skipif(not AVAFRAME.is_dir(), reason=f"the AvaFrame data ({AVAFRAME}) is not beside the repository")
@pytest.mark.parametrize("name", ["kot", "wog", "gar", "hit"])
def test_avaframe_paths_set_up_as_a_user_has_them(tmp_path, name):
    """Each real path as shipped by AvaFrame: dtm.asc without a CRS file
    (xllcorner for kot, xllcenter for the others), bed.crs EPSG:31287, the
    release.shp with its .prj (EPSG:31287) and `thickness` attribute
    (1.0 m, gar 1.2 m), read through case validation and setup (no run).
    Spacing 2.5 m, thickness taken as vertical: the particles' volume is the
    polygon's area x thickness within 3 % (measured 0.1 %); no warning.
    Without bed.crs the DTM is one error saying to set it."""
    d = AVAFRAME / name
    c = _case(tmp_path / "case.yaml", f"{{type: dtm, file: '{d / 'dtm.asc'}', crs: 'EPSG:31287'}}",
              f"{{shape: polygons, file: '{d / 'release.shp'}'}}", spacing=2.5)
    loaded = load_case(c)
    setup = lower(loaded.case, loaded.directory)
    polys = read_polygons(d / "release.shp", F, None)
    assert len(polys) == 1 and polys[0].thickness in (1.0, 1.2)
    expected = polys[0].geometry.area * polys[0].thickness
    assert setup.phases["solid"].V.sum() == pytest.approx(expected, rel=0.03)
    assert setup.warnings == []
    no_crs = tmp_path / "nocrs.yaml"
    no_crs.write_text(c.read_text().replace(", crs: 'EPSG:31287'", ""))
    with pytest.raises(TerrainError, match=r"dtm\.asc: bed\.file has no CRS .*set bed\.crs"):
        lower(load_case(no_crs).case, tmp_path)


def test_region_heights_with_a_thickness_attribute(tmp_path):
    """`porosity` alone takes every thickness from the file, split into the
    phases by it; with a `height` too, the attribute wins where it has a value
    (the height fills the nulls), said in a warning; `geojson` is an alias of
    `polygons`. Volumes (vertical thickness, 1 m spacing, squares on whole
    metres so the lattice's half-metre points are all inside or outside)
    within 3 % of area x thickness x phase fraction."""
    write_geotiff(tmp_path / "dtm.tif", _dtm())
    _write(tmp_path / "rel.geojson", [_box(20, 20, 20), _box(60, 20, 10)], crs=None, thickness=[2.0, None])
    bed = "{type: dtm, file: dtm.tif}"
    fluid = "fluid: {density: 1000}"
    only = load_case(_case(tmp_path / "a.yaml", bed, "{shape: geojson, file: rel.geojson}", "porosity: 0.25",
                           spacing=1.0, fluid=fluid))
    with pytest.raises(TerrainError) as e:
        lower(only.case, only.directory)
    m = str(e.value)
    assert "rel.geojson" in m and f"{F}.thickness_attribute" in m and "feature 1 (FID 1) has no thickness" in m

    both = load_case(_case(tmp_path / "b.yaml", bed, "{shape: polygons, file: rel.geojson}",
                           "height: 1.0\n    porosity: 0.25", spacing=1.0, fluid=fluid))
    s = lower(both.case, both.directory)
    total = 400 * 2.0 + 100 * 1.0
    assert s.phases["solid"].V.sum() == pytest.approx(0.75 * total, rel=0.03)
    assert s.phases["fluid"].V.sum() == pytest.approx(0.25 * total, rel=0.03)
    assert len(s.warnings) == 2 and all("rel.geojson" in w for w in s.warnings)
    assert "states no CRS" in s.warnings[0]  # a GeoJSON without a crs member (RFC 7946), in metres
    assert "1 of 2 feature(s) take their thickness attribute, not the region's height 1 m" in s.warnings[1]

    rect = _case(tmp_path / "r.yaml", bed, "{shape: rectangle, x_min: 0, x_max: 1, y_min: 0, y_max: 1}",
                 "porosity: 0.25")
    with pytest.raises(CaseError, match="'height' and 'porosity' go together"):
        load_case(rect)
