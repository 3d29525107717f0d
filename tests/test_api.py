"""debrisflow.api: run_case and postprocess around the engine (small, fast runs).

The engine itself is exercised with the template case cut to a few steps; the
failure paths replace ``run_loop.run`` or the report builder with stand-ins.
"""

from __future__ import annotations

import json
import shutil

import h5py
import numba
import numpy as np
import pytest
from typer.testing import CliRunner

import debrisflow
from debrisflow import api
from debrisflow import engine as engine_module
from debrisflow import run_loop
from debrisflow.cli import app
from debrisflow.config import templates
from debrisflow.io import open_results
from debrisflow.postprocess import report as report_module
from debrisflow.records import RunStats

QUICK = ["time.end=0.05", "numerics.particle_spacing=0.25", "numerics.threads=1"]


@pytest.fixture
def case_file(tmp_path):
    path = tmp_path / "case.yaml"
    shutil.copy(templates.TEMPLATE_PATH, path)
    return path


def quick(path, *more):
    return api.load_case(path, QUICK + list(more))


def test_run_case_writes_everything_into_the_case_output_directory(case_file):
    loaded = quick(case_file)
    result = api.run_case(loaded, progress=False)
    out = case_file.parent / "results"
    assert result.status == "complete" and result.ok
    assert result.output_dir == out.resolve() == loaded.output_dir
    assert result.snapshots_path == out.resolve() / "snapshots.h5"
    assert {p.name for p in result.report_paths} == {"report.json", "report.md"}
    assert {p.name for p in result.plot_paths} == {"profiles.png", "porosity.png", "front.png"}
    assert isinstance(result.stats, RunStats) and result.stats.steps > 0
    assert result.report["phases"]["solid"]["mass"]["lost"] == 0.0
    assert json.loads((out / "report.json").read_text())["case"]["hash"] == loaded.case_hash

    res = open_results(out)
    attrs = res.attrs
    assert res.complete and attrs["status"] == "complete"
    assert attrs["debrisflow_version"] == debrisflow.__version__
    assert attrs["numpy_version"] == np.__version__ and attrs["numba_version"] == numba.__version__
    assert attrs["case_hash"] == loaded.case_hash and attrs["case_yaml"] == loaded.yaml_text
    assert attrs["dimension"] == 1 and attrs["height_convention"] == "vertical"
    assert attrs["coordinates"] == "map"
    assert attrs["solid_density"] == 2650.0 and attrs["fluid_density"] == 1000.0
    assert json.loads(attrs["overrides"]) == QUICK
    assert res.stats["status"] == "complete"


def test_output_argument_wins(case_file, tmp_path):
    result = api.run_case(quick(case_file), output=tmp_path / "elsewhere", progress=False)
    assert result.output_dir == (tmp_path / "elsewhere").resolve()
    assert (tmp_path / "elsewhere" / "snapshots.h5").is_file()
    assert not (case_file.parent / "results").exists()


def test_without_snapshots_the_initial_and_final_states_are_kept(case_file, tmp_path):
    result = api.run_case(quick(case_file, "output.snapshots=false", "output.plots=false"),
                          output=tmp_path / "o", progress=False)
    res = open_results(tmp_path / "o")
    assert res.complete and list(res.times) == [0.0, pytest.approx(0.05)]
    assert res.timeseries()["time"].size >= 2
    assert result.plot_paths == [] and result.report["phases"]["fluid"]["mass"]["lost"] == 0.0


def test_inclined_plane_attributes_and_surface_position(tmp_path):
    path = templates.CASES_ROOT / "verification" / "v7_heap_at_rest.yaml"
    loaded = api.load_case(path, ["time.end=0.02", "numerics.particle_spacing=0.25", "numerics.threads=1"])
    api.run_case(loaded, output=tmp_path, progress=False)
    with h5py.File(tmp_path / "snapshots.h5", "r") as f:
        assert f.attrs["height_convention"] == "bed_normal" and f.attrs["slope_angle_deg"] == 20.0
        g = f["snapshots/000000/solid"]
        s, x = g["surface_position"][()], g["position"][()]
        assert g["surface_position"].attrs["units"] == "m"
        assert np.allclose(x, s * np.cos(np.radians(20.0)))


def test_thread_count_is_restored(case_file, tmp_path):
    before = numba.get_num_threads()
    api.run_case(quick(case_file), output=tmp_path, progress=False)
    assert numba.get_num_threads() == before


# ------------------------------------------------------------- failure paths
def fake_run(status=None, raises=None):
    """A stand-in for run_loop.run that emits one snapshot and a monitor row of
    the real engine, then returns ``status`` or raises ``raises``."""
    real = engine_module.Engine

    def run(setup, observers=(), log=None):
        eng = real(setup)
        ev = eng.evaluate(eng.pos, eng.vel)
        for ob in observers:
            if hasattr(ob, "on_snapshot"):
                ob.on_snapshot(eng.snapshot(ev))
            if hasattr(ob, "on_monitor"):
                ob.on_monitor(eng.monitor(ev, 1e-3))
        if raises is not None:
            raise raises
        return RunStats(status=status, message=f"fake {status}", particles={k: p.n for k, p in setup.phases.items()})

    return run


def test_interrupted_run_marks_the_file_and_reraises(case_file, tmp_path, monkeypatch):
    monkeypatch.setattr(run_loop, "run", fake_run("interrupted"))
    with pytest.raises(KeyboardInterrupt):
        api.run_case(quick(case_file), output=tmp_path, progress=False)
    assert not (tmp_path / "snapshots.h5").exists()
    res = open_results(tmp_path)
    assert not res.complete and res.status == "interrupted" and len(res) == 1


def test_ctrl_c_outside_the_engine_loop_marks_the_file(case_file, tmp_path, monkeypatch):
    monkeypatch.setattr(run_loop, "run", fake_run(raises=KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        api.run_case(quick(case_file), output=tmp_path, progress=False)
    res = open_results(tmp_path)
    assert res.status == "interrupted" and not res.complete


def test_an_earlier_complete_result_survives_a_failed_run(case_file, tmp_path, monkeypatch):
    api.run_case(quick(case_file), output=tmp_path, progress=False)
    monkeypatch.setattr(run_loop, "run", fake_run(raises=RuntimeError("boom")))
    result = api.run_case(quick(case_file), output=tmp_path, progress=False)
    assert result.status == "failed" and "RuntimeError: boom" in result.message
    assert result.snapshots_path.name == "snapshots.partial.h5"
    assert open_results(tmp_path, prefer="complete").complete
    latest = open_results(tmp_path)
    assert latest.status == "failed" and "boom" in latest.status_message
    assert result.report["complete"] is False  # the report says so


def test_engine_failure_status_aborts(case_file, tmp_path, monkeypatch):
    monkeypatch.setattr(run_loop, "run", fake_run("failed"))
    result = api.run_case(quick(case_file), output=tmp_path, progress=False)
    assert result.status == "failed" and not (tmp_path / "snapshots.h5").exists()
    assert open_results(tmp_path).status == "failed"


def test_a_broken_report_keeps_the_snapshots(case_file, tmp_path, monkeypatch):
    def broken(results):
        raise ValueError("no report today")

    monkeypatch.setattr(report_module, "build_report", broken)
    result = api.run_case(quick(case_file, "output.plots=false"), output=tmp_path, progress=False)
    assert result.status == "complete" and "report failed: ValueError: no report today" in result.message
    assert result.report is None and open_results(tmp_path).complete


# ---------------------------------------------------------------- postprocess
def test_postprocess_rebuilds_report_and_plots(case_file, tmp_path):
    api.run_case(quick(case_file, "output.plots=false"), output=tmp_path, progress=False)
    (tmp_path / "report.json").unlink()
    post = api.postprocess(tmp_path)
    assert post.complete and "complete results" in post.message
    assert {p.name for p in post.report_paths} == {"report.json", "report.md"}
    assert {p.name for p in post.plot_paths} == {"profiles.png", "porosity.png", "front.png"}
    assert (tmp_path / "report.json").is_file()


def test_postprocess_without_results(tmp_path):
    with pytest.raises(FileNotFoundError, match="neither snapshots.h5 nor incomplete/snapshots.partial.h5"):
        api.postprocess(tmp_path)
    with pytest.raises(FileNotFoundError, match="no such directory"):
        api.postprocess(tmp_path / "missing")


def test_command_line_end_to_end(case_file, tmp_path):
    runner = CliRunner()
    out = tmp_path / "cli_out"
    args = ["run", str(case_file), "--output", str(out), "--quiet"]
    for o in QUICK:
        args += ["--set", o]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "status: complete" in result.output and str(out) in result.output
    result = runner.invoke(app, ["postprocess", str(out)])
    assert result.exit_code == 0, result.output
    assert "report:" in result.output and "plot:" in result.output


@pytest.mark.parametrize("pressure, convention", [("bed_normal", "bed_normal"), ("vertical", "vertical")])
def test_dtm_height_convention_says_what_the_heights_are(tmp_path, pressure, convention):
    """Water 1 m thick (measured vertically) on a 20 deg DTM plane, written
    through run_case: with the default bed-normal pressure the stored heights
    are normal to the bed (H cos theta = 0.94 m) and the file says
    bed_normal; with bed.pressure: vertical they are the vertical thickness
    (1 m) and the file says vertical (it said bed_normal)."""
    from debrisflow.terrain import generated, inclined_plane, write_geotiff

    write_geotiff(tmp_path / "plane.tif", generated(inclined_plane(20.0), (-20.0, 20.0), (-20.0, 20.0), 1.0))
    (tmp_path / "case.yaml").write_text(
        "dimension: 2\n"
        f"bed: {{type: dtm, file: plane.tif, pressure: {pressure}}}\n"
        "phases: {fluid: {density: 1000.0}}\n"
        "initial:\n"
        "  - region: {shape: rectangle, x_min: -4, x_max: 4, y_min: -4, y_max: 4}\n"
        "    h_s: 0\n"
        "    h_w: 1.0\n"
        "    thickness_measured: vertical\n"
        "numerics: {particle_spacing: 0.5, threads: 1}\n"
        "time: {end: 0.001}\n"
        "output: {plots: false}\n", encoding="utf-8")
    api.run_case(api.load_case(tmp_path / "case.yaml"), output=tmp_path / "out", progress=False)
    with h5py.File(tmp_path / "out" / "snapshots.h5", "r") as f:
        assert f.attrs["height_convention"] == convention
        h = f["snapshots/000000/fluid/height"][()]
    inner = h[h > 0.5 * h.max()]
    expected = np.cos(np.radians(20.0)) if convention == "bed_normal" else 1.0
    assert np.median(inner) == pytest.approx(expected, rel=0.02)
