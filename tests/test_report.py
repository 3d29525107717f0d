"""The report and plots on synthetic results written with SnapshotWriter.

The fake 1D two-phase run: a column of N particles of width DX translating at
C m/s, so every number of the report is known exactly:

* solid: h_s = 1 m, V = 0.5 m^2, rear = C t, front = C t + N DX (column edges).
  At the last snapshot (t = 3 s) the 8 rearmost particles are at rest
  (|v| = 0.005 m/s) and particle 3 is 1.25 m high: the deposit spans [6, 10] m.
* fluid: h_w = 0.5 m, V = 0.25 m^2; the 2 leading particles have left at t = 3 s
  (front 15 m, mass lost 2 x 0.25 x 1000 = 500 kg/m, 10 %).
"""

import json

import numpy as np
import pytest
import yaml

from debrisflow import diagnostics as dg
from debrisflow.io import SnapshotWriter, open_results
from debrisflow.postprocess.plots import draw_plots, total_depth_1d
from debrisflow.postprocess.report import build_report, write_reports
from debrisflow.records import MonitorRow, RunStats, Snapshot

DX, N, C = 0.5, 20, 2.0
TIMES = [0.0, 1.0, 2.0, 3.0]
RHO = {"solid": 2000.0, "fluid": 1000.0}
H = {"solid": 1.0, "fluid": 0.5}


def column(phase, t, sign=1.0, n=N, speed=C, phases=("solid", "fluid")):
    x = sign * (C * t + (np.arange(n) + 0.5) * DX)
    h = np.full(n, H[phase])
    return {
        "position": x.reshape(-1, 1),
        "velocity": np.full((n, 1), sign * speed),
        "height": h,
        "flow_depth": np.full(n, sum(H[p] for p in phases)),
        "porosity": np.full(n, H["fluid"] / sum(H[p] for p in phases) if "fluid" in phases else 0.0),
        "volume": h * DX,
        "smoothing_length": np.full(n, 1.2 * DX),
    }


def final_state(phase, sign=1.0, phases=("solid", "fluid")):
    if phase == "solid":
        f = column("solid", 3.0, sign, speed=1.0, phases=phases)
        f["velocity"][:8] = sign * 0.005
        f["height"][3] = 1.25  # an interior particle: no effect on the edges
        return f
    return {k: v[:18] for k, v in column("fluid", 3.0, sign, speed=1.0, phases=phases).items()}


def state_at(t, phases, sign):
    return {p: final_state(p, sign, phases) if t == 3.0 else column(p, t, sign, phases=phases) for p in phases}


def fake_run(out, phases=("solid", "fluid"), monitor=False, finish=True, sign=1.0, bed=None, direction=None):
    case = {
        "title": "fake dam break",
        "dimension": 1,
        "phases": {p: {"density": RHO[p]} for p in phases},
        "output": {"front_threshold": 0.01, "deposit_speed": 0.01},
    }
    if bed:
        case["bed"] = bed
    if direction:
        case["output"]["runout_direction"] = direction
    attrs = {"debrisflow_version": "0.1.0", "case_hash": "f00d", "case_yaml": yaml.safe_dump(case),
             "dimension": 1, "numpy_version": np.__version__, "height_convention": "vertical",
             **{f"{p}_density": RHO[p] for p in phases}}
    u = dg.runout_direction(1, direction, (bed or {}).get("type", "horizontal"), (bed or {}).get("direction_deg", 0.0))
    w = SnapshotWriter(out / "snapshots.h5", attrs)
    for t in np.arange(0.0, 3.01, 0.5) if monitor else []:
        state = state_at(t, phases, sign)
        ph = {p: dg.phase_summary(state[p], RHO[p], u, 0.01) for p in phases}
        for p in phases:
            ph[p]["max_speed"] = 3.0 if t == 1.5 else ph[p]["max_speed"]
        w.write_monitor(MonitorRow(time=t, dt=1e-3, step=int(t * 1000), kinetic_energy=0.0, phases=ph))
        if t in TIMES:
            w.write_snapshot(Snapshot(t, state))
    if not monitor:
        for t in TIMES:
            w.write_snapshot(Snapshot(t, state_at(t, phases, sign)))
    stats = RunStats(status="complete", message="", end_time=3.0, steps=3000, dt_min=1e-3, dt_max=1e-3,
                     wall_time=1.5, particles={p: 18 if p == "fluid" else 20 for p in phases},
                     removed={"fluid": 2} if "fluid" in phases else {})
    if finish:
        w.finish(stats)
    else:
        w.abort(RunStats(status="failed", message="time step collapsed"))
    return open_results(out)


@pytest.mark.parametrize("monitor", [False, True])
def test_report_numbers_equal_the_constructed_ones(tmp_path, monitor):
    rep = build_report(fake_run(tmp_path, monitor=monitor))
    assert rep["complete"] is True and rep["status"] == "complete"
    assert rep["case"] == {"title": "fake dam break", "hash": "f00d", "run_id": None}
    assert rep["settings"]["runout_direction"] == [1.0]
    assert rep["units"]["volume"].startswith("m^2") and rep["units"]["mass"].startswith("kg/m")
    s, f = rep["phases"]["solid"], rep["phases"]["fluid"]
    assert s["density_kg_m3"] == 2000.0 and f["density_kg_m3"] == 1000.0
    assert (s["initial_rear_m"], s["initial_front_m"]) == (0.0, 10.0)
    assert (s["rear_m"], s["front_m"], s["extent_m"], s["runout_m"]) == (6.0, 16.0, 10.0, 6.0)
    assert (f["rear_m"], f["front_m"], f["extent_m"], f["runout_m"]) == (6.0, 15.0, 9.0, 5.0)
    assert s["deposit"] == {"particles": 8, "rear_m": 6.0, "front_m": 10.0, "extent_m": 4.0,
                            "volume": 4.0, "max_height_m": 1.25}
    assert f["deposit"]["particles"] == 0 and f["deposit"]["volume"] == 0.0
    assert s["mass"] == {"initial": 20000.0, "final": 20000.0, "lost": 0.0, "relative_loss": 0.0}
    assert f["mass"] == {"initial": 5000.0, "final": 4500.0, "lost": 500.0, "relative_loss": 0.1}
    assert any("fluid" in w and "10 %" in w for w in rep["warnings"])
    if monitor:
        t = np.arange(0.0, 3.01, 0.5)
        assert s["front_vs_time"] == {"source": "timeseries", "data": [[ti, 10.0 + C * ti] for ti in t]}
        assert f["front_vs_time"]["data"][-1] == [3.0, 15.0]
        assert (s["max_speed_m_s"], s["max_speed_time_s"], s["max_speed_source"]) == (3.0, 1.5, "timeseries")
    else:
        assert s["front_vs_time"] == {"source": "snapshots", "data": [[0.0, 10.0], [1.0, 12.0], [2.0, 14.0], [3.0, 16.0]]}
        assert f["front_vs_time"]["data"] == [[0.0, 10.0], [1.0, 12.0], [2.0, 14.0], [3.0, 15.0]]
        assert (s["max_speed_m_s"], s["max_speed_time_s"], s["max_speed_source"]) == (2.0, 0.0, "snapshots")
    run = rep["run"]
    assert run["steps"] == 3000 and run["dt_min_s"] == 1e-3 and run["wall_time_s"] == 1.5
    assert run["particles"] == {"solid": 20, "fluid": 18} and run["removed"] == {"fluid": 2}


def test_runout_downslope_towards_minus_x(tmp_path):
    """Inclined plane, direction 180 deg in 1D: fronts measured along -x."""
    rep = build_report(fake_run(tmp_path, sign=-1.0, bed={"type": "inclined_plane", "angle_deg": 10.0, "direction_deg": 180.0}))
    assert rep["settings"]["runout_direction"] == [-1.0]
    s = rep["phases"]["solid"]
    assert (s["front_m"], s["runout_m"]) == (16.0, 6.0)
    assert s["deposit"]["extent_m"] == 4.0


def test_reports_are_written_and_parse(tmp_path):
    res = fake_run(tmp_path)
    paths = write_reports(build_report(res), tmp_path)
    assert [p.name for p in paths] == ["report.json", "report.md"]
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["phases"]["solid"]["runout_m"] == 6.0 and data["complete"] is True
    md = (tmp_path / "report.md").read_text()
    assert md.startswith("# Debris-flow run report: fake dam break")
    assert "| **Runout** | m | 6 | 5 |" in md
    assert "INCOMPLETE" not in md
    assert not list(tmp_path.glob("*.tmp")) and not list(tmp_path.glob(".*"))


def test_incomplete_results_are_flagged(tmp_path):
    res = fake_run(tmp_path, finish=False)
    rep = build_report(res)
    assert rep["complete"] is False and rep["status"] == "failed"
    assert "time step collapsed" in rep["warnings"][0]
    assert rep["phases"]["solid"]["runout_m"] == 6.0  # numbers of the last snapshot written
    write_reports(rep, tmp_path)
    md = (tmp_path / "report.md").read_text()
    assert md.startswith("> **WARNING: INCOMPLETE RESULTS.**")
    assert json.loads((tmp_path / "report.json").read_text())["complete"] is False


def test_report_without_snapshots(tmp_path):
    w = SnapshotWriter(tmp_path / "snapshots.h5", {"dimension": 1})
    w.finish(RunStats(status="complete"))
    rep = build_report(open_results(tmp_path))
    assert rep["phases"] == {} and "no snapshot" in rep["warnings"][-1]
    write_reports(rep, tmp_path)


def test_2d_report_and_plots(tmp_path):
    gx, gy = np.meshgrid(np.arange(5.0), np.arange(4.0), indexing="ij")
    n = gx.size

    def state(t):
        return {"solid": {
            "position": np.column_stack([gx.ravel(), gy.ravel() + C * t]),
            "velocity": np.tile([0.0, C], (n, 1)),
            "height": np.full(n, 0.5), "flow_depth": np.full(n, 0.5), "porosity": np.zeros(n),
            "volume": np.full(n, 0.5), "smoothing_length": np.full(n, 1.2)}}

    case = {"title": "plane", "dimension": 2, "phases": {"solid": {"density": 2000.0}},
            "output": {"runout_direction": [0.0, 1.0]}}
    with SnapshotWriter(tmp_path / "snapshots.h5", {"dimension": 2, "case_yaml": yaml.safe_dump(case),
                                                    "solid_density": 2000.0}) as w:
        for t in TIMES:
            w.write_snapshot(Snapshot(t, state(t)))
        w.finish(RunStats(status="complete"))
    res = open_results(tmp_path)
    rep = build_report(res)
    s = rep["phases"]["solid"]
    assert (s["initial_front_m"], s["front_m"], s["rear_m"], s["runout_m"]) == (3.0, 9.0, 6.0, 6.0)
    assert rep["units"]["volume"] == "m^3" and s["mass"]["initial"] == 2000.0 * 0.5 * n
    paths = draw_plots(res, tmp_path)
    assert sorted(p.name for p in paths) == ["depth_map.png", "front.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("phases", [("solid", "fluid"), ("solid",), ("fluid",)])
def test_1d_plots(tmp_path, phases):
    res = fake_run(tmp_path, phases=phases)
    paths = draw_plots(res, tmp_path)
    expected = ["front.png", "profiles.png"] + (["porosity.png"] if len(phases) == 2 else [])
    assert sorted(p.name for p in paths) == sorted(expected)
    for p in paths:
        data = p.read_bytes()
        assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*"))


def test_total_depth_uses_fluid_only_beyond_the_solid():
    solid = {"position": np.array([[0.0], [1.0], [2.0]]), "flow_depth": np.array([1.0, 2.0, 1.0]),
             "volume": np.ones(3), "smoothing_length": np.full(3, 0.6)}
    fluid = {"position": np.array([[0.5], [2.5], [3.0], [4.0]]), "flow_depth": np.array([9.0, 9.0, 0.3, 0.2]),
             "volume": np.ones(4)}
    x, h = total_depth_1d({"solid": solid, "fluid": fluid})
    assert x.tolist() == [0.0, 1.0, 2.0, 3.0, 4.0]  # 0.5 and 2.5 lie within l = 0.6 of a solid particle
    assert h.tolist() == [1.0, 2.0, 1.0, 0.3, 0.2]
