"""Whole runs on a DTM bed (``bed: {type: dtm, file: ...}``): the exact
checks of MODEL.md on terrain (V6 on a flat DTM, V8 energy line on a ramp),
mass leaving the DTM or reaching NODATA, the raster outputs of
``api.run_case``, the erosion mass balance, and the messages for bad inputs.

Every DTM and case file is written into pytest's tmp_path. Resolutions and
tolerances are stated per test; the measured values (for the code as of this
file, NUMBA_NUM_THREADS=1) are in the docstrings. The whole file runs in
about 20 s on one core.
"""

import json
import math

import numpy as np
import pytest

from debrisflow.api import load_case, run_case
from debrisflow.config.loader import CaseError
from debrisflow.terrain import generated, inclined_plane, load_dtm, write_geotiff
from debrisflow.verification.exact import paraboloid, relative_l1
from debrisflow.verification.runner import run_dict

G = 9.81
RHO_S, RHO_W = 2000.0, 1000.0
NODATA = -9999.0


# ------------------------------------------------------------------ helpers
def _flat(X, Y):
    return np.zeros_like(X)


def _ramp(theta_deg=30.0, L=5.0):
    """A plane of angle theta for x << 0 turning smoothly into a flat bed for
    x >> 0: Z = tan(theta) L log(1 + exp(-x/L)) (curvature radius ~ L)."""
    t = math.tan(math.radians(theta_deg))
    return lambda X, Y: t * L * np.logaddexp(0.0, -X / L)


def _com(phase):
    """Volume-weighted centre of mass (x, y) and mean bed elevation under the particles."""
    V = phase["volume"]
    return (V @ phase["position"]) / V.sum(), float(V @ phase["elevation"]) / V.sum()


def _case_yaml(path, bed, region, *, dimension=2, heights="h_s: 1.0\n    h_w: 0.0", solid="{density: 2000}",
               spacing=1.0, time="{end: 0.5}", extra=""):
    path.write_text(f"""dimension: {dimension}
bed: {bed}
phases:
  solid: {solid}
initial:
  - region: {region}
    {heights}
numerics: {{particle_spacing: {spacing}}}
time: {time}
{extra}""")
    return path


# ------------------------------------------------------------------ 1. V6 on a flat DTM
def _v6_case(bed):
    """The case of tests/test_verification_2d.py::v6_run, on the given bed."""
    return dict(
        dimension=2,
        bed=bed,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=1.0), h_s=0.0, h_w=1.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=0.025),
        time=dict(end=0.5),
    )


@pytest.fixture(scope="module")
def v6_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("v6")
    # Z = 0 on [-4, 4]^2 (0.5 m cells): covers the spread (R(0.5 s) = 2.43 m) and the kernel tails
    write_geotiff(d / "flat.tif", generated(_flat, (-4.0, 4.0), (-4.0, 4.0), 0.5))
    dtm = run_dict(_v6_case(dict(type="dtm", file="flat.tif")), d)
    flat = run_dict(_v6_case(dict(type="horizontal")), d)
    return dtm, flat


def test_v6_paraboloid_on_flat_dtm(v6_runs):
    """V6 radial paraboloid (fluid only, frictionless, h0 = 1 m, R0 = 1 m) on a
    flat DTM raster (Z = 0, 0.5 m cells over [-4, 4]^2 m), particle spacing
    0.025 m (5,153 particles, the flat-bed V6 case): at t = 0.5 s the relative
    L1 error of the bed-normal depth against h0 (R0/R)^2 (1 - r^2/R^2),
    R^2 = R0^2 + 2 g h0 t^2, measured 3.74e-3, asserted <= 1e-2 with at most
    20,000 particles. No particle left the DTM and the sampled bed elevation
    is 0 everywhere."""
    run, _ = v6_runs
    snap = run.last
    assert run.stats.status == "complete"
    assert snap.time == pytest.approx(0.5)
    f = snap.phases["fluid"]
    assert 4000 <= f["volume"].size <= 20_000
    assert run.stats.removed == {"fluid": 0}
    assert np.all(f["elevation"] == 0.0)
    r = np.hypot(f["position"][:, 0], f["position"][:, 1])
    he, _, R = paraboloid(r, snap.time)
    assert R == pytest.approx(math.sqrt(1.0 + 2 * G * 0.25))
    err = relative_l1(f["height"], he, f["volume"])
    assert err <= 1.0e-2
    assert r.max() > 0.95 * R  # the flow did spread (from R0 = 1 m to ~2.4 m)


def test_v6_flat_dtm_equals_horizontal_bed(v6_runs):
    """On a flat DTM the terrain formulation (metric G = I, cos = 1, q = 0)
    reduces to the horizontal-bed equations: the same V6 case run on
    ``bed: horizontal`` gives, at every snapshot, the same particles with
    positions, velocities, heights and volumes equal to 1e-9 (m, m/s, m, m^3;
    measured: identical, difference 0)."""
    dtm, flat = v6_runs
    assert len(dtm.snapshots) == len(flat.snapshots) == 11
    for a, b in zip(dtm.snapshots, flat.snapshots):
        assert a.time == b.time
        fa, fb = a.phases["fluid"], b.phases["fluid"]
        assert fa["volume"].size == fb["volume"].size
        for key in ("position", "velocity", "height", "volume"):
            assert np.abs(fa[key] - fb[key]).max() <= 1e-9, (a.time, key)
    moved = np.abs(dtm.last.phases["fluid"]["position"] - dtm.snapshots[0].phases["fluid"]["position"]).max()
    assert moved > 1.0  # not vacuous: the particles moved by metres


# ------------------------------------------------------------------ 2. V8 energy line
MU = math.tan(math.radians(20.0))


def _v8_case(curvature):
    return dict(
        dimension=2,
        bed=dict(type="dtm", file="ramp.tif", curvature=curvature),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=20.0),
                               basal_normal_stress="total")),
        initial=[dict(region=dict(shape="rectangle", x_min=-60.0, x_max=-50.0, y_min=-5.0, y_max=5.0),
                      h_s=1.0, h_w=0.0)],
        numerics=dict(particle_spacing=1.0),
        time=dict(end=60.0, stop={}),
    )


@pytest.fixture(scope="module")
def v8_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("v8")
    write_geotiff(d / "ramp.tif", generated(_ramp(30.0, 5.0), (-80.0, 60.0), (-20.0, 20.0), 1.0))
    return {c: run_dict(_v8_case(c), d) for c in (False, True)}


def _travel(run):
    """(horizontal travel of the centre of mass, H = drop of the mean bed
    elevation under it) from the first to the last snapshot (m)."""
    (x0, z0), (x1, z1) = _com(run.snapshots[0].phases["solid"]), _com(run.last.phases["solid"])
    return float(np.hypot(*(x1 - x0))), z0 - z1


def test_v8_energy_line_on_ramp(v8_runs):
    """V8 energy line: a 10 m x 10 m x 1 m solid block (Coulomb 20 deg,
    basal_normal_stress total, no fluid) released at x in [-60, -50] m on a
    30 deg plane that turns smoothly into a flat bed, Z = tan(30) L
    log(1 + exp(-x/L)), L = 5 m (DTM of 1 m cells), ``curvature: false``,
    particle spacing 1 m (100 particles), run until at rest (time.stop
    defaults). The centre of mass travels horizontally H / mu, H the drop of
    the volume-weighted bed elevation under it, mu = tan 20 deg: measured
    travel 88.01 m against H / mu = 87.23 m, ratio 1.0089 (at rest at
    t = 14 s, 31 steps; with numerics.dt_max 0.1 instead of the default 0.5,
    140 steps and 0.9961: the stopping distance's error is of order v dt),
    asserted within 5%."""
    run = v8_runs[False]
    assert run.stats.status == "stopped_at_rest"
    assert run.stats.removed == {"solid": 0}
    assert run.last.phases["solid"]["volume"].size == 100 + run.stats.splits.get("solid", 0)
    assert np.all(run.last.phases["solid"]["speed"] <= 0.01)
    travel, H = _travel(run)
    assert H > 30.0  # the mass came down the slope (released at Z ~ 31.8 m)
    assert abs(travel / (H / MU) - 1.0) <= 0.05


def test_v8_curvature_shortens_travel(v8_runs):
    """The same block with ``curvature: true``: the centripetal load
    cos(theta) U^T Hess(Z) U of the concave transition raises g_n and so the
    friction, and the centre of mass stops shorter. Measured travel 80.02 m
    against 88.01 m without the term (ratio 0.909; H / mu 87.18 m, so
    travel / (H / mu) = 0.918); a point-mass estimate of the extra loss
    mu v^2 dtheta (v^2 ~ 190 m^2/s^2 at the bend, dtheta = 30 deg) gives
    ~10 m. Asserted: shorter by 5% to 20% of the travel without curvature."""
    flat_travel, _ = _travel(v8_runs[False])
    run = v8_runs[True]
    assert run.stats.status == "stopped_at_rest"
    assert run.stats.removed == {"solid": 0}
    travel, H = _travel(run)
    assert H > 30.0
    assert 0.80 * flat_travel <= travel <= 0.95 * flat_travel


# ------------------------------------------------------------------ 3. mass leaving the DTM
def _slide_case(dtm_file, end):
    """A 10 m x 8 m x 1 m solid block (Coulomb 20 deg) on a 30 deg plane
    falling towards +x, spacing 0.5 m (320 particles)."""
    return dict(
        dimension=2,
        bed=dict(type="dtm", file=dtm_file),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=20.0))),
        initial=[dict(region=dict(shape="rectangle", x_min=3.0, x_max=13.0, y_min=-4.0, y_max=4.0),
                      h_s=1.0, h_w=0.0)],
        numerics=dict(particle_spacing=0.5),
        time=dict(end=end),
    )


def _assert_removed_accounted(run):
    """initial volume = final volume + removed volume (1e-9 relative), and
    the message says how many particles and how much volume."""
    first, last = run.snapshots[0].phases["solid"], run.last.phases["solid"]
    n_removed = run.stats.removed["solid"]
    v_removed = run.stats.removed_volume["solid"]
    assert n_removed > 0 and v_removed > 0.0
    assert first["volume"].size + run.stats.splits.get("solid", 0) == last["volume"].size + n_removed
    V0, V1 = first["volume"].sum(), last["volume"].sum()
    assert abs(V0 - (V1 + v_removed)) <= 1e-9 * V0
    msg = run.stats.message
    assert "left the DTM or reached NODATA" in msg
    assert f"{n_removed} solid particles ({v_removed:.4g} m^3)" in msg
    return n_removed, v_removed, V0


def test_mass_running_off_the_dtm_edge(tmp_path):
    """A 30 deg plane DTM (1 m cells) that ends mid-slope at x = 30 m; the
    block (320 particles, 92.26 m^3) slides off it within 6 s. Measured: 244
    particles (70.35 m^3) removed, 76 left; initial volume = final + removed
    volume to 0 (asserted 1e-9 relative); the status message names the count
    and the volume. Every remaining particle is on the DTM."""
    write_geotiff(tmp_path / "edge.tif", generated(inclined_plane(30.0), (0.0, 30.0), (-10.0, 10.0), 1.0))
    run = run_dict(_slide_case("edge.tif", 6.0), tmp_path)
    assert run.stats.status == "complete"
    n, v, V0 = _assert_removed_accounted(run)
    assert n >= 100 and v >= 0.25 * V0  # a good part of the mass went over the edge
    last = run.last.phases["solid"]
    assert load_dtm(tmp_path / "edge.tif").sample(last["position"][:, 0], last["position"][:, 1])["inside"].all()


def test_mass_reaching_nodata_is_removed(tmp_path):
    """The same block on a longer 30 deg plane (x 0..100 m, y -20..20 m, 1 m
    cells) with a NODATA patch in its path: cells with centres x in [25, 30],
    y in [-3, 3] set to the raster's nodata value (-9999), 5 s. Measured: 116
    particles (33.45 m^3) removed, 204 left, balance to 1.5e-16 (asserted
    1e-9 relative). Without the patch the same run removes none (the front
    reaches x = 47 m, |y| <= 10.7 m), so the removals are the NODATA ones;
    no remaining particle sits over or next to NODATA."""
    plane = generated(inclined_plane(30.0), (0.0, 100.0), (-20.0, 20.0), 1.0)
    write_geotiff(tmp_path / "full.tif", plane)
    z = plane.z.copy()
    xc, yc = plane.cell_centres()
    z[np.ix_((yc >= -3.0) & (yc <= 3.0), (xc >= 25.0) & (xc <= 30.0))] = NODATA
    write_geotiff(tmp_path / "hole.tif", plane, values=z, nodata=NODATA)
    hole = load_dtm(tmp_path / "hole.tif")
    assert np.isnan(hole.z).sum() == 7 * 6  # the patch is read back as NODATA

    run = run_dict(_slide_case("hole.tif", 5.0), tmp_path)
    assert run.stats.status == "complete"
    n, v, V0 = _assert_removed_accounted(run)
    assert n >= 50
    last = run.last.phases["solid"]
    assert hole.sample(last["position"][:, 0], last["position"][:, 1])["inside"].all()
    assert last["position"][:, 0].max() > 35.0  # the rest flowed around and past the patch

    ref = run_dict(_slide_case("full.tif", 5.0), tmp_path)
    assert ref.stats.removed == {"solid": 0}
    assert "left the DTM" not in ref.stats.message


def test_whole_mass_off_the_dtm_ends_well(tmp_path):
    """The block on the 30 deg plane that ends at x = 30 m, run through the
    command line for 60 s: every particle goes over the edge (within about
    7 s). A flow that runs out beyond the DTM is a result, not a failure:
    status left_dtm, exit 0, snapshots.h5 complete (no partial file), the
    report's removed volume equal to the release raster's (1e-6, float32) and finite
    rasters."""
    import h5py
    import rasterio
    from typer.testing import CliRunner

    from debrisflow.cli import app

    write_geotiff(tmp_path / "edge.tif", generated(inclined_plane(30.0), (0.0, 30.0), (-10.0, 10.0), 1.0))
    case = _case_yaml(
        tmp_path / "case.yaml", "{type: dtm, file: edge.tif}",
        "{shape: rectangle, x_min: 3, x_max: 13, y_min: -4, y_max: 4}",
        solid="{density: 2000, basal: {law: coulomb, friction_angle_deg: 20}}", spacing=0.5,
        time="{end: 60}", extra="output: {plots: false}\n")
    res = CliRunner().invoke(app, ["run", str(case), "--output", str(tmp_path / "out"), "--quiet"])
    assert res.exit_code == 0, res.output
    out = tmp_path / "out"
    assert not (out / "snapshots.partial.h5").exists()
    with h5py.File(out / "snapshots.h5") as f:
        assert f.attrs["status"] == "left_dtm"
    report = json.loads((out / "report.json").read_text())
    run = report["run"]
    assert run["status"] == "left_dtm" and "runs out beyond the DTM" in run["message"]
    assert run["end_time_s"] < 60.0
    release = report["terrain"]["release"]["volume_m3"]
    assert abs(run["removed_volume"]["solid"] - release) <= 1e-6 * release  # float32 raster
    for p in (out / "rasters").glob("*.tif"):
        with rasterio.open(p) as src:
            a = src.read(1, masked=True)
            assert np.isfinite(a.compressed()).all(), p.name


# ------------------------------------------------------------------ 4. rasters through api.run_case
def test_rasters_round_trip_through_run_case(tmp_path):
    """``api.run_case`` on a YAML case: the V8 block (100 particles, spacing
    1 m, curvature off) on the ramp DTM (x -80..70 m, y -30..30 m, 1 m cells,
    wide enough that hardly any particle's kernel reaches past the edge: the
    accumulator's off-grid volume at most 1e-9 of the volume), run to rest.

    * every GeoTIFF of rasters/ has the DTM's CRS and transform (equal);
    * deposit_thickness.tif summed times the cell area equals the volume of
      the final snapshot's particles slower than output.deposit_speed (all of
      them, at rest): measured 115.3301 m^3 both, asserted 1e-6 relative
      (float32 raster);
    * report.json ``terrain``: travel angle in (0, 90) deg (measured 18.86
      deg, below atan(mu) = 20 deg since the farthest deposit cell lies
      beyond the centre of mass), deposit.volume_m3 equal to the raster sum
      (1e-9) and to the particle volume (1e-6 relative)."""
    import h5py
    import rasterio

    write_geotiff(tmp_path / "ramp.tif", generated(_ramp(30.0, 5.0), (-80.0, 70.0), (-30.0, 30.0), 1.0))
    case = _case_yaml(
        tmp_path / "case.yaml", "{type: dtm, file: ramp.tif, curvature: false}",
        "{shape: rectangle, x_min: -60, x_max: -50, y_min: -5, y_max: 5}",
        solid="{density: 2000, basal: {law: coulomb, friction_angle_deg: 20}, basal_normal_stress: total}",
        time="{end: 60, stop: {}}", extra="output: {plots: false, deposit_speed: 0.01}\n")
    loaded = load_case(case)
    res = run_case(loaded, output=tmp_path / "out", progress=False)
    assert res.status == "stopped_at_rest", res.message
    out = tmp_path / "out"
    # a kernel tail may graze the edge at some step (measured 1.3e-10 m^3 of 115 m^3)
    assert res.stats.outputs["rasters"].summary()["off_grid_volume_max_m3"] <= 1e-9 * 115.0

    with rasterio.open(tmp_path / "ramp.tif") as src:
        crs, transform = src.crs, src.transform
    tifs = sorted((out / "rasters").glob("*.tif"))
    names = {p.stem for p in tifs}
    assert {"elevation", "release_thickness", "deposit_thickness", "max_flow_depth", "max_velocity",
            "max_pressure", "arrival_time"} <= names
    for p in tifs:
        with rasterio.open(p) as src:
            assert src.crs == crs, p.name
            assert src.transform == transform, p.name
            assert src.shape == (61, 151), p.name
    with rasterio.open(out / "rasters" / "deposit_thickness.tif") as src:
        dep = src.read(1, masked=True).astype(np.float64)
        cell = abs(src.transform.a * src.transform.e)
    dep_volume = float(dep.sum()) * cell

    with h5py.File(out / "snapshots.h5", "r") as f:
        groups = [g for g in f["snapshots"].values() if "time" in g.attrs]
        last = max(groups, key=lambda g: g.attrs["time"])
        V = last["solid"]["volume"][()]
        speed = last["solid"]["speed"][()]
    slow = speed < loaded.case.output.deposit_speed
    assert slow.sum() == V.size >= 100  # 100 released, more where the front split
    v_slow = float(V[slow].sum())
    assert v_slow > 100.0
    assert abs(dep_volume - v_slow) <= 1e-6 * v_slow

    report = json.loads((out / "report.json").read_text())
    terrain = report["terrain"]
    alpha = terrain["runout"]["travel_angle_deg"]
    assert alpha is not None and 0.0 < alpha < 90.0
    assert alpha < 20.0  # the farthest deposit point outruns the centre of mass's energy line
    assert terrain["deposit"]["volume_m3"] == pytest.approx(dep_volume, rel=1e-9)
    assert terrain["deposit"]["volume_m3"] == pytest.approx(v_slow, rel=1e-6)


# ------------------------------------------------------------------ 5. erosion mass balance
def _erosion_case(erosion):
    c = dict(
        dimension=2,
        bed=dict(type="dtm", file="ramp.tif"),
        phases=dict(solid=dict(density=RHO_S, basal=dict(law="coulomb", friction_angle_deg=20.0)),
                    fluid=dict(density=RHO_W)),
        drag=dict(law="anderson", terminal_velocity=0.03, exponent=1),
        initial=[dict(region=dict(shape="rectangle", x_min=-60.0, x_max=-50.0, y_min=-5.0, y_max=5.0),
                      height=1.0, porosity=0.4)],
        numerics=dict(particle_spacing=1.0),
        time=dict(end=6.0),
    )
    if erosion is not None:
        c["erosion"] = erosion
    return c


@pytest.fixture(scope="module")
def erosion_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("erosion")
    write_geotiff(d / "ramp.tif", generated(_ramp(30.0, 5.0), (-80.0, 70.0), (-30.0, 30.0), 1.0))
    er = dict(law="growth_rate", growth_rate=0.01, erodible_depth=0.2, bed_porosity=0.3)
    runs = {"on": run_dict(_erosion_case(er), d), "zero": run_dict(_erosion_case({**er, "growth_rate": 0.0}), d),
            "off": run_dict(_erosion_case(None), d)}
    return d, runs


def test_erosion_mass_balance(erosion_runs, tmp_path):
    """A two-phase block (h = 1 m, n = 0.4, 100 + 100 particles at 1 m,
    Coulomb 20 deg, Anderson drag V_T = 0.03 m/s) down the 30 deg ramp for
    6 s with erosion growth_rate E = 0.01 1/m, erodible_depth 0.2 m,
    bed_porosity n_b = 0.3. Measured: 87.24 m^3 entrained (initial 115.33),
    solid 61.065, fluid 26.171 m^3; deepest erosion 0.11 m.

    * each phase's particle volume gained equals stats.eroded_volume of the
      phase to 1e-9 relative (measured 5e-16);
    * their sum equals the erosion_depth raster volume (sum * cell area):
      in memory to 1e-9 relative (measured 2e-16), the written GeoTIFF
      (float32) to 1e-6;
    * the split is (1 - n_b) : n_b: fluid share 0.3 within 1e-6 (measured
      0.30000000015: the phases move together, so hardly a cell has only
      one of them)."""
    import rasterio

    _, runs = erosion_runs
    run = runs["on"]
    assert run.stats.status == "complete"
    assert run.stats.removed == {"solid": 0, "fluid": 0}
    first, last = run.snapshots[0].phases, run.last.phases
    eroded = run.stats.eroded_volume
    for k in ("solid", "fluid"):
        gain = last[k]["volume"].sum() - first[k]["volume"].sum()
        assert eroded[k] > 5.0, k  # not vacuous: metres cubed entrained
        assert abs(gain - eroded[k]) <= 1e-9 * eroded[k], k
    total = eroded["solid"] + eroded["fluid"]
    acc = run.stats.outputs["rasters"]
    depth = acc.rasters()["erosion_depth"][0]
    assert 0.0 < np.nanmax(depth) <= 0.2 + 1e-12
    assert abs(np.nansum(depth) * acc.area - total) <= 1e-9 * total
    path = acc.write(tmp_path)
    tif = next(p for p in path if p.stem == "erosion_depth")
    with rasterio.open(tif) as src:
        written = float(src.read(1, masked=True).astype(np.float64).sum()) * abs(src.transform.a * src.transform.e)
    assert abs(written - total) <= 1e-6 * total
    assert abs(eroded["fluid"] / total - 0.3) <= 1e-6
    assert abs(eroded["solid"] / total - 0.7) <= 1e-6


def test_erosion_with_zero_growth_rate_changes_nothing(erosion_runs):
    """The same run with growth_rate 0 entrains nothing (eroded volume 0,
    erosion_depth 0 everywhere) and ends in the same state as the run with
    erosion off: positions, velocities, heights and volumes of both phases
    equal to 1e-12 (measured: identical)."""
    _, runs = erosion_runs
    zero, off = runs["zero"], runs["off"]
    assert zero.stats.status == off.stats.status == "complete"
    assert zero.stats.eroded_volume == {"solid": 0.0, "fluid": 0.0}
    assert np.nanmax(zero.stats.outputs["rasters"].rasters()["erosion_depth"][0]) == 0.0
    assert len(zero.snapshots) == len(off.snapshots)
    for k in ("solid", "fluid"):
        a, b = zero.last.phases[k], off.last.phases[k]
        assert a["volume"].size == b["volume"].size
        for key in ("position", "velocity", "height", "volume"):
            assert np.abs(a[key] - b[key]).max() <= 1e-12, (k, key)
    n0 = off.snapshots[0].phases["solid"]["volume"].size  # split particles keep their rows
    moved = np.abs(off.last.phases["solid"]["position"][:n0] - off.snapshots[0].phases["solid"]["position"]).max()
    assert moved > 10.0  # not vacuous: the flow ran tens of metres


# ------------------------------------------------------------------ 6. bad inputs
@pytest.fixture()
def bad_dir(tmp_path):
    """A 20 deg plane DTM (x 0..40, y -10..10 m, 1 m cells) and the same with
    NODATA over the cells with centres x in [3, 12], y in [-4, 4]; a DTM in
    EPSG:4326."""
    import rasterio
    from affine import Affine

    plane = generated(inclined_plane(20.0), (0.0, 40.0), (-10.0, 10.0), 1.0)
    write_geotiff(tmp_path / "plane.tif", plane)
    z = plane.z.copy()
    xc, yc = plane.cell_centres()
    z[np.ix_((yc >= -4.0) & (yc <= 4.0), (xc >= 3.0) & (xc <= 12.0))] = NODATA
    write_geotiff(tmp_path / "hole.tif", plane, values=z, nodata=NODATA)
    with rasterio.open(tmp_path / "geo.tif", "w", driver="GTiff", height=20, width=20, count=1, dtype="float32",
                       crs="EPSG:4326", transform=Affine(1e-4, 0, 10.0, 0, -1e-4, 60.0), nodata=NODATA) as dst:
        dst.write(np.zeros((20, 20), dtype=np.float32), 1)
    return tmp_path


def _error(case_path, out):
    with pytest.raises(CaseError) as info:
        run_case(load_case(case_path), output=out, progress=False)
    return str(info.value)


RECT = "{shape: rectangle, x_min: 5, x_max: 10, y_min: -2, y_max: 2}"


def test_missing_dtm_file(bad_dir):
    """bed.file names a raster that does not exist: one CaseError naming the
    case file, the missing raster and 'no such file'."""
    case = _case_yaml(bad_dir / "missing.yaml", "{type: dtm, file: nope.tif}", RECT)
    msg = _error(case, bad_dir / "out")
    assert str(case) in msg
    assert str(bad_dir / "nope.tif") in msg
    assert "no such file" in msg


def test_geographic_dtm(bad_dir):
    """A DTM in EPSG:4326: one CaseError naming the case file, the raster,
    its CRS, that it is geographic and that a projected CRS in metres is
    required."""
    case = _case_yaml(bad_dir / "geographic.yaml", "{type: dtm, file: geo.tif}", RECT)
    msg = _error(case, bad_dir / "out")
    assert str(case) in msg and str(bad_dir / "geo.tif") in msg
    assert "EPSG:4326" in msg and "geographic" in msg and "projected" in msg


@pytest.mark.parametrize("name, dtm", [("missing", "nope.tif"), ("geographic", "geo.tif")])
def test_dtm_messages_name_the_case_field(bad_dir, name, dtm):
    """The field of a bad DTM is ``bed.file`` (what the user wrote), not an
    internal name such as ``terrain.dtm``."""
    case = _case_yaml(bad_dir / f"{name}.yaml", f"{{type: dtm, file: {dtm}}}", RECT)
    msg = _error(case, bad_dir / "out")
    assert "bed.file" in msg
    assert "terrain.dtm" not in msg


def test_release_entirely_outside_the_dtm(bad_dir):
    """A release rectangle at x 100..110 m on a DTM covering x 0..40 m: one
    CaseError naming the case file, initial[0], 'off the DTM', the DTM file
    and the extent it covers."""
    case = _case_yaml(bad_dir / "outside.yaml", "{type: dtm, file: plane.tif}",
                      "{shape: rectangle, x_min: 100, x_max: 110, y_min: -2, y_max: 2}")
    msg = _error(case, bad_dir / "out")
    assert str(case) in msg and str(bad_dir / "plane.tif") in msg
    assert "initial[0]" in msg and "whole release lies off the DTM" in msg
    assert "x 0.0..40.0" in msg and "y -10.0..10.0" in msg


def test_release_over_nodata(bad_dir):
    """A release over the NODATA cells: entirely (x 5..10 m) and partly
    (x 5..20 m, 32 of 60 points). Each one CaseError naming the case file,
    initial[0] and NODATA (the whole-release one also the DTM file)."""
    whole = _case_yaml(bad_dir / "nodata.yaml", "{type: dtm, file: hole.tif}", RECT)
    msg = _error(whole, bad_dir / "out")
    assert str(whole) in msg and str(bad_dir / "hole.tif") in msg
    assert "initial[0]" in msg and "whole release lies over NODATA cells" in msg
    part = _case_yaml(bad_dir / "nodata_part.yaml", "{type: dtm, file: hole.tif}",
                      "{shape: rectangle, x_min: 5, x_max: 20, y_min: -2, y_max: 2}")
    msg = _error(part, bad_dir / "out")
    assert str(part) in msg
    assert "initial[0]" in msg and "32 of 60 release points lie over NODATA cells" in msg


def test_release_next_to_nodata_message(bad_dir):
    """Release x 12.5..20 m at spacing 0.5 m: every point is on a valid cell
    (the NODATA cells end at x = 12.5 m), but the points at x = 12.75 m are
    within half a cell of NODATA, where the bed's slope is undefined: the
    message says that, not that they lie over NODATA."""
    case = _case_yaml(bad_dir / "adjacent.yaml", "{type: dtm, file: hole.tif}",
                      "{shape: rectangle, x_min: 12.5, x_max: 20, y_min: -2, y_max: 2}", spacing=0.5)
    msg = _error(case, bad_dir / "out")
    assert "NODATA" in msg and "over NODATA" not in msg and "within half a cell of NODATA" in msg


def test_dtm_bed_in_1d_case(bad_dir):
    """``bed: {type: dtm}`` in a 1D case: a schema error at load_case naming
    the case file, the line of ``bed`` and 'needs dimension: 2'."""
    case = _case_yaml(bad_dir / "dtm1d.yaml", "{type: dtm, file: plane.tif}", "{shape: interval, x_min: 5, x_max: 10}",
                      dimension=1)
    with pytest.raises(CaseError) as info:
        load_case(case)
    msg = str(info.value)
    assert str(case) in msg
    assert "line 2" in msg and "bed type 'dtm' needs dimension: 2" in msg


def test_raster_region_on_horizontal_bed(bad_dir):
    """A raster region on a horizontal bed: a schema error at load_case naming
    the case file, initial[0] (with its line) and that a raster region needs
    bed type 'dtm'."""
    case = _case_yaml(bad_dir / "rasterflat.yaml", "{type: horizontal}", "{shape: raster, thickness: plane.tif}",
                      heights="porosity: 0.0")
    with pytest.raises(CaseError) as info:
        load_case(case)
    msg = str(info.value)
    assert str(case) in msg
    assert "line 6" in msg and "initial[0]: a 'raster' region needs bed type 'dtm'" in msg
