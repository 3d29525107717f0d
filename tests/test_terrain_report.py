"""The terrain section of the report on a synthetic DTM run with known answers.

Terrain: the plane z = 300 - 0.5 x - 0.1 y (m), cells of DX = 5 m, x in
[0, 400], y in [0, 100], one NODATA cell at (400, 0). Threshold 0.01 m.

* release 2 m thick on x in [20, 40], y in [40, 60] (25 cells: 625 m^2,
  1250 m^3); highest point R = (20, 40), z = 286 m;
* deposit 1 m on x in [300, 320], y in [45, 55] (15 cells: 375 m^2) plus a
  0.004 m film at (325, 50) (below the threshold: in the volume, 375.1 m^3,
  not the area); farthest point D = (320, 55), z = 134.5 m;
* L = hypot(300, 15), dZ = 151.5 m; alpha = atan(dZ / L);
* flow-path polyline R -> (30, 50) -> (170, 50) -> (310, 50) -> D (the
  centres of mass of the snapshots): on a plane each segment's surface
  length is exactly hypot(ds, dz).
"""

import json
import math

import h5py
import numpy as np
import pytest
import yaml

from debrisflow import terrain as tr
from debrisflow.io import SnapshotWriter, open_results
from debrisflow.postprocess.report import build_report, write_reports
from debrisflow.postprocess.terrain_report import Raster, path_length, terrain_summary
from debrisflow.records import MonitorRow, RunStats, Snapshot

DX, THR = 5.0, 0.01
COMS = [(30.0, 50.0), (170.0, 50.0), (310.0, 50.0)]
SNAP_TIMES = [0.0, 10.0, 30.0]
R, D = (20.0, 40.0), (320.0, 55.0)
RUN_STATS = {"status": "complete", "removed": {"solid": 3}, "removed_volume": {"solid": 1.5},
             "eroded_volume": {"solid": 120.0, "fluid": 45.0}}


def plane(x, y):
    return 300.0 - 0.5 * x - 0.1 * y


def box(X, Y, x0, x1, y0, y1):
    return (X >= x0 - 1e-9) & (X <= x1 + 1e-9) & (Y >= y0 - 1e-9) & (Y <= y1 + 1e-9)


def write_rasters(folder, phases=True, erosion=True):
    t = tr.generated(plane, (0.0, 400.0), (0.0, 100.0), DX)
    t.z[-1, -1] = np.nan  # a NODATA cell
    X, Y = np.meshgrid(*t.cell_centres())
    folder.mkdir(parents=True, exist_ok=True)
    release = np.where(box(X, Y, 20, 40, 40, 60), 2.0, 0.0)
    deposit = np.where(box(X, Y, 300, 320, 45, 55), 1.0, 0.0)
    deposit[box(X, Y, 325, 325, 50, 50)] = 0.004
    corridor = box(X, Y, 20, 320, 40, 60)
    depth = np.where(corridor, 1.5, np.nan)
    depth[release > 0] = 3.0
    depth[box(X, Y, 330, 330, 50, 50)] = 0.005
    arrival = np.where(corridor, (X - 20.0) / 10.0, np.nan)
    rasters = {"elevation": None, "release_thickness": release, "deposit_thickness": deposit,
               "max_flow_depth": depth, "max_velocity": np.where(corridor, 0.05 * (X - 20.0), np.nan),
               "max_pressure": np.where(corridor, 2.0e4, np.nan), "arrival_time": arrival}
    if erosion:
        rasters["erosion_depth"] = np.where(box(X, Y, 100, 150, 45, 55), 0.2, 0.0)
    if phases:
        rasters.update(deposit_thickness_solid=0.6 * deposit, max_flow_depth_solid=0.7 * depth,
                       max_flow_depth_fluid=0.3 * depth, max_pressure_solid=np.where(corridor, 1.5e4, np.nan))
    for name, values in rasters.items():
        tr.write_geotiff(folder / f"{name}.tif", t, values)
    return t


def particles(c, offsets, volumes, t):
    pos = np.asarray(c) + np.asarray(offsets, dtype=float)
    n = len(volumes)
    return {"position": pos, "velocity": np.tile([1.0, 0.0], (n, 1)), "height": np.full(n, 1.0),
            "flow_depth": np.full(n, 1.5), "porosity": np.full(n, 0.3), "volume": np.asarray(volumes, float),
            "smoothing_length": np.full(n, 2.0), "elevation": plane(pos[:, 0], pos[:, 1])}


def dtm_run(out, rasters=True, **kw):
    """A 2D two-phase run on the plane: snapshots whose volume-weighted centre
    of mass is COMS[k] (an unweighted mean would be off by 0.5 m in x), a time
    series of the front (distance from R), run statistics, and the rasters."""
    case = {"title": "synthetic DTM", "dimension": 2, "output": {"front_threshold": THR},
            "phases": {"solid": {"density": 2000.0}, "fluid": {"density": 1000.0}}}
    attrs = {"dimension": 2, "case_yaml": yaml.safe_dump(case), "solid_density": 2000.0, "fluid_density": 1000.0,
             "coordinates": "map", "height_convention": "vertical"}
    with SnapshotWriter(out / "snapshots.h5", attrs) as w:
        for t in np.arange(0.0, 30.01, 5.0):
            front = 10.0 * t
            w.write_monitor(MonitorRow(time=t, dt=0.01, step=int(100 * t), kinetic_energy=1.0,
                                       phases={"solid": {"front": front, "max_speed": 1.0},
                                               "fluid": {"front": front + 2.0, "max_speed": 1.0}}))
            if t in SNAP_TIMES:
                c = COMS[SNAP_TIMES.index(t)]
                w.write_snapshot(Snapshot(t, {"solid": particles(c, [[-1, 0], [2, 0]], [1.0, 0.5], t),
                                              "fluid": particles(c, [[0, -3], [0, 3]], [0.2, 0.2], t)}))
        w.finish(RunStats(status="complete", end_time=30.0))
    with h5py.File(out / "snapshots.h5", "a") as f:  # the DTM-run statistics (removed and eroded volumes)
        f.attrs["run_stats"] = json.dumps(RUN_STATS)
    if rasters:
        write_rasters(out / "rasters", **kw)
    return open_results(out)


def surface_length(points):
    p = np.asarray(points)
    d = np.diff(p, axis=0)
    dz = np.diff(plane(p[:, 0], p[:, 1]))
    return float(np.sum(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + dz**2))), float(np.sum(np.hypot(d[:, 0], d[:, 1])))


def test_terrain_summary_numbers_equal_the_constructed_ones(tmp_path):
    dtm_run(tmp_path)
    s = terrain_summary(tmp_path, THR, observed_travel_angle_deg=24.0)
    json.dumps(s, allow_nan=False)
    assert s["cell_size_m"] == DX and s["threshold_m"] == THR and "32632" in s["crs"]
    run = s["runout"]
    assert run["release_point"] == {"x_m": 20.0, "y_m": 40.0, "z_m": 286.0}
    assert run["deposit_point"] == {"x_m": 320.0, "y_m": 55.0, "z_m": 134.5}
    L = math.hypot(300.0, 15.0)
    assert run["horizontal_m"] == pytest.approx(L, rel=1e-12)
    assert run["drop_m"] == pytest.approx(151.5, rel=1e-12)
    alpha = math.degrees(math.atan(151.5 / L))
    assert run["travel_angle_deg"] == pytest.approx(alpha, rel=1e-12)
    assert run["observed_travel_angle_deg"] == 24.0
    assert run["travel_angle_difference_deg"] == pytest.approx(alpha - 24.0, rel=1e-12)
    along, horizontal = surface_length([R, *COMS, D])
    assert run["path_source"] == "snapshots" and run["path_points"] == 5
    assert run["along_path_m"] == pytest.approx(along, rel=1e-10)  # bilinear is exact on a plane
    assert run["along_path_horizontal_m"] == pytest.approx(horizontal, rel=1e-12)
    cell = DX * DX
    assert s["release"] == {"area_m2": 25 * cell, "volume_m3": pytest.approx(1250.0), "max_thickness_m": 2.0}
    assert s["deposit"]["area_m2"] == 15 * cell
    assert s["deposit"]["volume_m3"] == pytest.approx((15 + 0.004) * cell, rel=1e-6)  # float32 rasters
    assert s["inundated_area_m2"] == 61 * 5 * cell  # the 0.005 m cell is below the threshold
    assert s["maxima"] == {"flow_depth_m": 3.0, "velocity_m_s": pytest.approx(15.0),
                           "pressure_pa": 2.0e4, "arrival_time_s": 30.0}
    assert s["erosion"] == {"area_m2": 33 * cell, "volume_m3": pytest.approx(0.2 * 33 * cell, rel=1e-6),
                            "max_depth_m": pytest.approx(0.2)}
    assert s["run"] == {"removed_particles": {"solid": 3}, "removed_volume_m3": {"solid": 1.5},
                        "eroded_volume_m3": {"solid": 120.0, "fluid": 45.0}}
    solid, fluid = s["phases"]["solid"], s["phases"]["fluid"]
    assert solid["deposit_volume_m3"] == pytest.approx(0.6 * (15 + 0.004) * cell, rel=1e-6)
    assert fluid["deposit_volume_m3"] == pytest.approx(0.4 * (15 + 0.004) * cell, rel=1e-6)  # total - solid
    assert solid["inundated_area_m2"] == 61 * 5 * cell and solid["max_flow_depth_m"] == pytest.approx(2.1)
    assert fluid["max_flow_depth_m"] == pytest.approx(0.9) and fluid["max_pressure_pa"] is None
    assert solid["max_pressure_pa"] == 1.5e4


def test_without_snapshots_or_optional_rasters(tmp_path):
    write_rasters(tmp_path / "rasters", phases=False, erosion=False)
    s = terrain_summary(tmp_path, THR)
    run = s["runout"]
    assert run["path_source"] == "straight" and run["path_points"] == 2
    assert run["along_path_m"] == pytest.approx(surface_length([R, D])[0], rel=1e-10)
    assert run["observed_travel_angle_deg"] is None and run["travel_angle_difference_deg"] is None
    assert s["erosion"] is None and s["phases"] == {}
    assert s["run"] == {"removed_particles": {}, "removed_volume_m3": {}, "eroded_volume_m3": {}}
    assert terrain_summary(tmp_path, 5.0)["runout"]["release_point"] is None  # nothing 5 m thick
    (tmp_path / "rasters" / "elevation.tif").unlink()
    with pytest.raises(ValueError, match="elevation.tif"):
        terrain_summary(tmp_path, THR)


def test_path_length_follows_the_surface():
    """A V-shaped valley z = 0.5 |x| sampled on cell centres with a node on the
    kink: across it the surface length is 2 hypot(50, 25), not the 100 m chord;
    where the elevation is NODATA only the horizontal length counts."""
    x = np.arange(-50.0, 50.01, DX)
    z = np.tile(0.5 * np.abs(x), (5, 1))
    r = Raster(values=z, x0=-50.0, y0=10.0, dx=DX)
    pts = np.array([[-50.0, 5.0], [50.0, 5.0]])
    assert path_length(pts, r)[0] == pytest.approx(2 * math.hypot(50.0, 25.0), rel=1e-12)
    diag = np.array([[-40.0, 10.0], [-10.0, 0.0]])  # one flank only: a plane
    assert path_length(diag, r)[0] == pytest.approx(math.sqrt(30.0**2 + 10.0**2 + 15.0**2), rel=1e-12)
    r.values = np.full_like(z, np.nan)
    assert path_length(pts, r) == pytest.approx((100.0, 100.0), rel=1e-14)
    assert r.sample(np.array([200.0]), np.array([0.0]))[0] != r.sample(np.array([200.0]), np.array([0.0]))[0]


def test_report_gets_a_terrain_section_and_table(tmp_path):
    res = dtm_run(tmp_path)
    rep = build_report(res, observed_travel_angle_deg=24.0)
    alpha = math.degrees(math.atan(151.5 / math.hypot(300, 15)))
    assert rep["terrain"]["runout"]["travel_angle_deg"] == pytest.approx(alpha)
    assert rep["terrain"]["runout"]["observed_travel_angle_deg"] == 24.0
    assert rep["run"]["removed_volume"] == {"solid": 1.5} and rep["run"]["eroded_volume"]["fluid"] == 45.0
    write_reports(rep, tmp_path)
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["terrain"]["deposit"]["area_m2"] == 375.0
    md = (tmp_path / "report.md").read_text()
    assert "## Terrain" in md
    assert "| Travel angle alpha = atan(dZ / L) | deg | 26.77 |\n| Observed travel angle | deg | 24 |\n" \
           "| Computed - observed | deg | 2.765 |" in md
    assert "| Runout along the flow path (surface) | m |" in md
    assert "| Deposit area / volume | m^2 / m^3 | 375 / 375.1 |" in md


def test_no_rasters_no_terrain_section(tmp_path):
    rep = build_report(dtm_run(tmp_path, rasters=False))
    assert "terrain" not in rep
    write_reports(rep, tmp_path)
    assert "Terrain" not in (tmp_path / "report.md").read_text()


def test_broken_rasters_become_a_warning(tmp_path):
    dtm_run(tmp_path)
    (tmp_path / "rasters" / "elevation.tif").write_bytes(b"not a tiff")
    rep = build_report(open_results(tmp_path))
    assert rep["terrain"] is None
    assert any("terrain summary failed" in w for w in rep["warnings"])
