"""Seeding a raster release does not depend on the coordinates' origin (issue 13).

A paraboloid release (the Thacker bowl's initial mass: h = h0 (1 - r^2/R^2),
R = 5 m, h0 = 1 m) on a raster of 0.4 m cells, seeded at particle spacing
0.55 m (not a multiple of the cells) on a flat DTM of 1 m cells: once in local
coordinates, once moved with its rasters to UTM-like coordinates
(500000, 5000000). The particles, relative to the DTM, are the same to 1e-6 m,
and in both the released volume equals the raster's to 1e-10 (relative) and
its centre of mass the raster's to 1e-3 of a spacing. (The lattice used to
sit at absolute multiples of the spacing: 6.1 mm off at a 1.27 cm spacing in
UTM coordinates.)
"""

import numpy as np
import pytest
import rasterio
from rasterio.transform import from_origin

from debrisflow.api import load_case
from debrisflow.setup import lower
from debrisflow.terrain import LOCAL_CRS, generated, write_geotiff

SPACING = 0.55
R, H0, CELL = 5.0, 1.0, 0.4


def _case(folder, ox, oy):
    folder.mkdir()
    write_geotiff(folder / "flat.tif", generated(lambda X, Y: 0.0 * X, (ox - 15.0, ox + 15.0),
                                                 (oy - 15.0, oy + 15.0), 1.0))
    n = int(2 * 7.0 / CELL)
    left, top = ox - 7.0 + 0.13, oy + 7.0 - 0.07  # not on the DTM's cell edges either
    xc = left + CELL * (np.arange(n) + 0.5)
    yc = top - CELL * (np.arange(n) + 0.5)
    X, Y = np.meshgrid(xc - ox, yc - oy)
    h = np.clip(H0 * (1.0 - (X**2 + Y**2) / R**2), 0.0, None)
    with rasterio.open(folder / "release.tif", "w", driver="GTiff", width=n, height=n, count=1, dtype="float64",
                       crs=LOCAL_CRS, transform=from_origin(left, top, CELL, CELL)) as dst:
        dst.write(h, 1)
    (folder / "case.yaml").write_text(f"""dimension: 2
bed: {{type: dtm, file: flat.tif, curvature: false}}
phases:
  solid: {{density: 2000}}
initial:
  - region: {{shape: raster, thickness: release.tif}}
    porosity: 0.0
numerics: {{particle_spacing: {SPACING}}}
time: {{end: 1.0}}
""")
    volume = float(h.sum()) * CELL**2
    com = np.array([(h * (X + ox)).sum(), (h * (Y + oy)).sum()]) / h.sum()
    return folder / "case.yaml", volume, com


@pytest.mark.parametrize("offset", [(0.0, 0.0), (500000.0, 5000000.0)])
def test_released_volume_and_centre_of_mass_match_the_raster(tmp_path, offset):
    path, volume, com = _case(tmp_path / "case", *offset)
    loaded = load_case(path)
    solid = lower(loaded.case, loaded.directory).phases["solid"]
    V = solid.V
    assert V.sum() == pytest.approx(volume, rel=1e-10)
    released = V @ solid.pos[:, :2] / V.sum()
    assert np.abs(released - com).max() < 1e-3 * SPACING


def test_the_same_particles_wherever_the_origin(tmp_path):
    local, _, _ = _case(tmp_path / "local", 0.0, 0.0)
    utm, _, _ = _case(tmp_path / "utm", 500000.0, 5000000.0)
    a = [lower(c.case, c.directory).phases["solid"] for c in (load_case(local), load_case(utm))]
    assert a[0].n == a[1].n > 200
    assert np.abs(a[1].pos[:, :2] - np.array([500000.0, 5000000.0]) - a[0].pos[:, :2]).max() < 1e-6
    assert np.allclose(a[0].V, a[1].V, rtol=1e-9)


def test_a_release_raster_finer_than_the_spacing_gives_no_slivers(tmp_path):
    """A disk of radius 3 m, 1 m thick, on a raster of 0.07 m cells (off the
    DTM's 0.2 m cells), seeded at 0.5 m: each particle takes the raster's mean
    over its own cell, and a particle whose cell is less than half covered is
    left out. The smallest particle volume is 0.18 of the median (0.035 when
    particles took the thickness of the cell under their centre) and the
    smallest smoothing length 0.71 of the median (0.43): no sliver sets the
    time step. The volume is the raster's; the centre of mass to 1e-3 spacing."""
    from debrisflow.verification.runner import run_file

    folder = tmp_path / "fine"
    folder.mkdir()
    write_geotiff(folder / "dtm.tif", generated(lambda X, Y: 0.0 * X, (-10.0, 10.0), (-10.0, 10.0), 0.2))
    cell, left, top = 0.07, -5.03, 5.01
    n = int(10 / cell)
    X, Y = np.meshgrid(left + cell * (np.arange(n) + 0.5), top - cell * (np.arange(n) + 0.5))
    h = np.where(X**2 + Y**2 <= 9.0, 1.0, 0.0)
    with rasterio.open(folder / "rel.tif", "w", driver="GTiff", width=n, height=n, count=1, dtype="float64",
                       crs=LOCAL_CRS, transform=from_origin(left, top, cell, cell)) as dst:
        dst.write(h, 1)
    (folder / "case.yaml").write_text("""dimension: 2
bed: {type: dtm, file: dtm.tif}
phases:
  solid: {density: 2000, basal: {law: coulomb, friction_angle_deg: 30}}
initial:
  - region: {shape: raster, thickness: rel.tif}
    porosity: 0.0
numerics: {particle_spacing: 0.5}
time: {end: 0.1}
""")
    loaded = load_case(folder / "case.yaml")
    solid = lower(loaded.case, loaded.directory).phases["solid"]
    assert solid.V.min() >= 0.15 * np.median(solid.V)
    assert solid.V.sum() == pytest.approx(float(h.sum()) * cell**2, rel=1e-9)
    com = np.array([(h * X).sum(), (h * Y).sum()]) / h.sum()
    assert np.abs(solid.V @ solid.pos[:, :2] / solid.V.sum() - com).max() < 1e-3 * 0.5
    first = run_file(folder / "case.yaml").snapshots[0].phases["solid"]["smoothing_length"]
    assert first.min() >= 0.6 * np.median(first)


def test_release_area_and_highest_point_come_from_the_input(tmp_path):
    """A raster release of 40 m x 40 m (2 m thick) on a 5 m DTM sloping at
    0.3: the report's release area, volume and highest release point R are
    the input raster's at every particle spacing (1,600 m^2, 3,200 m^3; the
    particles' splat gave 15,550 / 11,850 / 11,150 m^2 for Ryggfonn's 9,550 m^2
    at 5 / 2.5 / 1.25 m), and R is the centre of the highest cell with mass."""
    import json

    from debrisflow.api import run_case

    folder = tmp_path / "area"
    folder.mkdir()
    write_geotiff(folder / "dtm.tif", generated(lambda X, Y: -0.3 * X, (0.0, 300.0), (-100.0, 100.0), 5.0))
    with rasterio.open(folder / "dtm.tif") as src:
        profile, z = src.profile, src.read(1)
    xc = 5.0 * np.arange(z.shape[1])  # the cell centres of generated()
    yc = 100.0 - 5.0 * np.arange(z.shape[0])
    X, Y = np.meshgrid(xc, yc)
    rel = np.where((X >= 40) & (X < 80) & (Y >= -20) & (Y < 20), 2.0, 0.0).astype(np.float32)
    with rasterio.open(folder / "rel.tif", "w", **{**profile, "nodata": None}) as dst:
        dst.write(rel, 1)
    found = []
    for spacing in (5.0, 2.5):
        (folder / "case.yaml").write_text(f"""dimension: 2
bed: {{type: dtm, file: dtm.tif, curvature: false}}
phases:
  solid: {{density: 2000, basal: {{law: coulomb, friction_angle_deg: 35}}}}
initial:
  - region: {{shape: raster, thickness: rel.tif}}
    porosity: 0.0
    thickness_measured: vertical
numerics: {{particle_spacing: {spacing}}}
time: {{end: 0.5}}
output: {{plots: false}}
""")
        res = run_case(load_case(folder / "case.yaml"), output=folder / f"out{spacing}", progress=False)
        assert res.ok, res.message
        terrain = json.loads((folder / f"out{spacing}" / "report.json").read_text())["terrain"]
        found.append((terrain["release"]["area_m2"], terrain["release"]["volume_m3"],
                      terrain["runout"]["release_point"]))
    for area, volume, point in found:
        assert area == pytest.approx(1600.0) and volume == pytest.approx(3200.0, rel=1e-6)
        assert point["x_m"] == pytest.approx(40.0) and point["z_m"] == pytest.approx(-12.0)  # the upslope cells
    assert found[0][2] == found[1][2]
