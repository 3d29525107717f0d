"""A run never mixes its products with an earlier run's (issue 13).

A run writes into ``<output>/incomplete/`` and moves its products up only once
all of them are written; a failed run leaves the earlier complete results
byte for byte as they were and its own, marked incomplete, in ``incomplete/``
(the rasters and the report of its last good state included). Every product
carries the run id and the case hash, and ``postprocess`` refuses to combine
files of two runs. The cases are small (a DTM slide of 100 particles, about
2 s each).
"""

import json
import math
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

from debrisflow import api
from debrisflow.cli import app
from debrisflow.io import run_dir
from debrisflow.terrain import generated, write_geotiff

SLOPE = math.tan(math.radians(30.0))


def _case(tmp_path, extra_time=""):
    write_geotiff(tmp_path / "ramp.tif",
                  generated(lambda X, Y: SLOPE * 5.0 * np.logaddexp(0.0, -X / 5.0), (-80.0, 40.0), (-20.0, 20.0),
                            1.0))
    path = tmp_path / "case.yaml"
    path.write_text(f"""dimension: 2
title: isolation slide
bed: {{type: dtm, file: ramp.tif, curvature: false}}
phases:
  solid: {{density: 2000, basal: {{law: coulomb, friction_angle_deg: 20}}, basal_normal_stress: total}}
initial:
  - region: {{shape: rectangle, x_min: -60, x_max: -50, y_min: -5, y_max: 5}}
    h_s: 1.0
    h_w: 0.0
numerics: {{particle_spacing: 1.0}}
time: {{end: 2.0, snapshot_interval: 0.5{extra_time}}}
""")
    return path


def _run(case, out, overrides=()):
    return api.run_case(api.load_case(case, list(overrides)), output=out, progress=False)


def _tree(folder: Path) -> dict:
    """Every file below ``folder`` except ``incomplete/``, with its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and run_dir.INCOMPLETE_DIR not in p.relative_to(folder).parts}


def _tags(tif: Path) -> dict:
    import rasterio

    with rasterio.open(tif) as src:
        return src.tags()


def _png_description(png: Path) -> str:
    from PIL import Image

    with Image.open(png) as im:
        return im.info.get("Description", "")


def _h5_run_id(path: Path) -> str:
    with h5py.File(path, "r") as f:
        return str(f.attrs["run_id"])


def test_every_product_carries_the_run_identity(tmp_path):
    """snapshots.h5, report.json, report.md, every raster, every plot and
    snapshots.xdmf name the same run id and case hash; nothing is left in
    incomplete/ after a complete run."""
    out = tmp_path / "out"
    res = _run(_case(tmp_path), out)
    assert res.ok, res.message
    assert res.results_dir == out and not (out / run_dir.INCOMPLETE_DIR).exists()
    rid = _h5_run_id(out / "snapshots.h5")
    assert re.fullmatch(r"\d{8}T\d{6}Z-[0-9a-f]{6}", rid)
    with h5py.File(out / "snapshots.h5", "r") as f:
        case_hash = str(f.attrs["case_hash"])
    report = json.loads((out / "report.json").read_text())
    assert report["case"]["run_id"] == rid and report["case"]["hash"] == case_hash
    assert rid in (out / "report.md").read_text()
    tifs = sorted((out / "rasters").glob("*.tif"))
    assert len(tifs) >= 7
    for tif in tifs:
        tags = _tags(tif)
        assert tags["run_id"] == rid and tags["case_hash"] == case_hash, tif.name
        assert tags["run_status"] == res.status, tif.name
    pngs = sorted(out.glob("*.png"))
    assert {p.name for p in pngs} >= {"depth_map.png", "front.png", "map_max_flow_depth.png"}
    for png in pngs:
        assert f"run_id={rid}" in _png_description(png) and case_hash in _png_description(png), png.name
    assert f'Name="run_id" Value="{rid}"' in (out / "snapshots.xdmf").read_text()


def test_a_failed_run_leaves_the_earlier_results_untouched(tmp_path):
    """A complete run, then a run of the same case that fails (time.max_steps
    = 3) into the same directory: every earlier file is unchanged byte for
    byte; the failed run's snapshots, report and rasters of its last good
    state are in incomplete/, marked failed, with its own run id; its
    report's terrain section is computed from its own rasters."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    before = _tree(out)
    first = _h5_run_id(out / "snapshots.h5")

    res = _run(case, out, ["time.max_steps=3"])
    assert res.status == "failed" and "time.max_steps" in res.message
    assert _tree(out) == before
    stage = out / run_dir.INCOMPLETE_DIR
    assert res.results_dir == stage and res.snapshots_path == stage / "snapshots.partial.h5"
    second = _h5_run_id(stage / "snapshots.partial.h5")
    assert second != first
    report = json.loads((stage / "report.json").read_text())
    assert report["status"] == "failed" and report["complete"] is False and report["case"]["run_id"] == second
    assert report["superseded_complete"] == "../snapshots.h5"
    assert report["terrain"] is not None  # from incomplete/rasters, the failed run's own
    for tif in (stage / "rasters").glob("*.tif"):
        assert _tags(tif)["run_id"] == second and _tags(tif)["run_status"] == "failed", tif.name
    # its release raster is its own last good state's, equal to the complete run's release
    assert (stage / "rasters" / "release_thickness.tif").is_file()

    # postprocess rebuilds the latest (failed) run's report in incomplete/, not the complete one's
    assert api.postprocess(out).complete is False
    assert _tree(out) == before

    # a later complete run replaces the earlier products and clears incomplete/
    again = _run(case, out)
    assert again.ok and not stage.exists()
    third = _h5_run_id(out / "snapshots.h5")
    assert third not in (first, second)
    assert json.loads((out / "report.json").read_text())["case"]["run_id"] == third


def test_postprocess_refuses_to_combine_two_runs(tmp_path):
    """A raster of one run copied beside another run's snapshots:
    ``debrisflow postprocess`` exits 2 naming the raster and both run ids,
    and writes no report."""
    from typer.testing import CliRunner

    case = _case(tmp_path)
    a, b = tmp_path / "a", tmp_path / "b"
    assert _run(case, a).ok and _run(case, b).ok
    shutil.copy2(a / "rasters" / "max_flow_depth.tif", b / "rasters" / "max_flow_depth.tif")
    (b / "report.json").unlink()
    result = CliRunner().invoke(app, ["postprocess", str(b)])
    assert result.exit_code == 2, result.output
    assert "max_flow_depth.tif" in result.output and "two runs cannot be combined" in result.output
    assert _h5_run_id(a / "snapshots.h5") in result.output and _h5_run_id(b / "snapshots.h5") in result.output
    assert not (b / "report.json").exists()


def test_a_commit_cut_short_is_finished_by_the_next_postprocess(tmp_path, monkeypatch):
    """The process killed while the products move up (after two of them):
    postprocess finishes the move, so every product is the new run's and
    none of the earlier run's is left beside them."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    first = _h5_run_id(out / "snapshots.h5")

    real_replace, real_commit, moves = run_dir.os.replace, run_dir.RunDirectory.commit, {"n": -1}

    def dying_replace(src, dst):  # counts the product moves of the commit only (not the marker's)
        if moves["n"] >= 0 and Path(src).parent.name == run_dir.INCOMPLETE_DIR:
            moves["n"] += 1
            if moves["n"] > 2:
                raise KeyboardInterrupt("killed during the commit")
        return real_replace(src, dst)

    def commit(self):
        moves["n"] = 0
        return real_commit(self)

    monkeypatch.setattr(run_dir.os, "replace", dying_replace)
    monkeypatch.setattr(run_dir.RunDirectory, "commit", commit)
    with pytest.raises(KeyboardInterrupt):
        _run(case, out)
    monkeypatch.undo()
    stage = out / run_dir.INCOMPLETE_DIR
    assert (stage / run_dir.COMMIT_FILE).is_file() and (stage / "snapshots.h5").is_file()
    second = _h5_run_id(stage / "snapshots.h5")

    api.postprocess(out)
    assert not stage.exists()
    assert _h5_run_id(out / "snapshots.h5") == second != first
    assert json.loads((out / "report.json").read_text())["case"]["run_id"] == second
    for tif in (out / "rasters").glob("*.tif"):
        assert _tags(tif)["run_id"] == second, tif.name


def test_a_complete_run_removes_the_products_it_does_not_have(tmp_path):
    """A DTM run's maps and rasters are removed when a 1D run completes in the
    same directory (they would describe another run); files that are not
    products stay."""
    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    assert (out / "rasters").is_dir() and (out / "map_max_flow_depth.png").is_file()
    (out / "notes.txt").write_text("mine")
    one_d = tmp_path / "line.yaml"
    one_d.write_text("""dimension: 1
phases:
  solid: {density: 2000}
initial:
  - region: {shape: interval, x_min: 0, x_max: 5}
    h_s: 1.0
    h_w: 0.0
numerics: {particle_spacing: 0.25}
time: {end: 0.2}
""")
    assert _run(one_d, out).ok
    assert not (out / "rasters").exists() and not list(out.glob("map_*.png"))
    assert (out / "profiles.png").is_file() and (out / "notes.txt").read_text() == "mine"


# ------------------------------------------------------------------ signals
def _start(case, out):
    """The slide as a command that runs until it is stopped (no sleeping deposit, a day of flow time)."""
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", "debrisflow", "run", str(case), "--output", str(out),
                             "--set", "time.end=86400", "--set", "time.snapshot_interval=0.05",
                             "--set", "numerics.sleeping.enabled=false"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(path: Path, proc, timeout=120.0):
    import time

    deadline = time.monotonic() + timeout
    while not path.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert path.exists(), proc.communicate()


def _finish(proc, timeout=60):
    import os
    import signal
    import subprocess

    try:
        return proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"the run did not stop after the signal:\n{out}\n{err}")


@pytest.mark.parametrize("signame, code, word", [("SIGTERM", 143, "SIGTERM"), ("SIGHUP", 129, "SIGHUP")])
def test_sigterm_and_sighup_end_the_run_interrupted(tmp_path, signame, code, word):
    """A batch scheduler's SIGTERM, a closed terminal's SIGHUP, sent to the
    process mid-run: exit 128 + the signal, one line naming it, the partial
    file marked interrupted with its last good snapshot, the earlier complete
    results unchanged."""
    import os
    import signal
    import time

    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    before = _tree(out)
    partial = out / run_dir.INCOMPLETE_DIR / "snapshots.partial.h5"
    proc = _start(case, out)
    _wait_for(partial, proc)
    time.sleep(1.0)
    os.kill(proc.pid, getattr(signal, signame))
    stdout, stderr = _finish(proc)
    assert proc.returncode == code, (stdout, stderr)
    assert f"interrupted ({word})" in stderr and "Traceback" not in stderr, stderr
    with h5py.File(partial, "r") as f:
        assert f.attrs["status"] == "interrupted" and word in f.attrs["status_message"]
        assert len([g for g in f["snapshots"].values() if "time" in g.attrs]) >= 1
    assert _tree(out) == before


def test_ctrl_c_is_never_lost(tmp_path):
    """Ctrl-C (SIGINT to the process group) at several moments of a DTM run,
    from its set-up to its time loop: every time the run ends interrupted
    (exit 130, no traceback, nothing 'ignored'), the earlier results intact.
    A KeyboardInterrupt lost in a weak-reference callback is raised by the
    loop's next step (debrisflow/signals.py)."""
    import os
    import signal
    import time

    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    before = _tree(out)
    partial = out / run_dir.INCOMPLETE_DIR / "snapshots.partial.h5"
    for delay in (0.0, 0.13, 0.4, 0.9):
        proc = _start(case, out)
        _wait_for(partial, proc)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGINT)
        stdout, stderr = _finish(proc)
        assert proc.returncode == 130, (delay, stdout, stderr)
        assert "interrupted (Ctrl-C)" in stderr and "Traceback" not in stderr and "ignored" not in stderr, stderr
        with h5py.File(partial, "r") as f:
            assert f.attrs["status"] == "interrupted", delay
        assert _tree(out) == before
        partial.unlink()


def test_an_interrupt_lost_in_a_callback_is_raised_at_the_next_step(tmp_path, monkeypatch):
    """The handler's KeyboardInterrupt swallowed where Python cannot deliver
    it (simulated: the signal recorded, no exception): the engine's loop
    raises it at its next step and the run ends interrupted."""
    from debrisflow import engine, signals

    calls = {"n": 0}
    real = engine.Engine.evaluate

    def evaluate(self, pos, vel, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            signals._pending = signals._received = signals.signal.SIGTERM  # what the handler records
        return real(self, pos, vel, **kw)

    monkeypatch.setattr(engine.Engine, "evaluate", evaluate)
    monkeypatch.setattr(signals, "_pending", None)  # restored after the test, as the next test expects
    monkeypatch.setattr(signals, "_received", None)
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        _run(_case(tmp_path), out)
    with h5py.File(out / run_dir.INCOMPLETE_DIR / "snapshots.partial.h5", "r") as f:
        assert f.attrs["status"] == "interrupted" and "SIGTERM" in f.attrs["status_message"]
    assert signals._pending is None


# ------------------------------------------------------------------ write errors
def test_a_file_size_limit_ends_the_run_failed(tmp_path):
    """``ulimit -f`` of 2 MB with snapshots every 0.05 s: the run stops
    before the snapshot file would pass the limit, exit 1, one line naming the
    file and the limit, the file marked failed and readable, the report of
    its last good state written, the earlier results untouched."""
    import resource
    import subprocess
    import sys

    case = _case(tmp_path)
    out = tmp_path / "out"
    assert _run(case, out).ok
    before = _tree(out)
    limit = 2_000_000

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.run([sys.executable, "-m", "debrisflow", "run", str(case), "--output", str(out), "--quiet",
                           "--set", "time.end=30", "--set", "time.snapshot_interval=0.01",
                           "--set", "numerics.sleeping.enabled=false"],
                          capture_output=True, text=True, preexec_fn=limited, timeout=300)
    assert proc.returncode == 1, (proc.stdout, proc.stderr)
    assert "file-size limit (ulimit -f)" in proc.stderr and "snapshots.partial.h5" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    stage = out / run_dir.INCOMPLETE_DIR
    with h5py.File(stage / "snapshots.partial.h5", "r") as f:
        assert f.attrs["status"] == "failed" and "ulimit" in f.attrs["status_message"]
    assert (stage / "snapshots.partial.h5").stat().st_size < limit
    assert json.loads((stage / "report.json").read_text())["status"] == "failed"
    assert _tree(out) == before


def test_a_full_disk_ends_the_run_failed_with_its_rasters(tmp_path, monkeypatch):
    """The filesystem filling up (5 MB free from the fourth snapshot on, less
    than the writer keeps, 5.6 MB here): the run ends failed before a write can fail, naming the file and the space; the
    rasters and report of its last good state are written (from the space
    kept for them)."""
    import shutil as _shutil

    from debrisflow.io import snapshots

    real = _shutil.disk_usage
    calls = {"n": 0}

    def filling(path):
        usage = real(path)
        calls["n"] += 1
        if calls["n"] <= 3:
            return usage
        return usage._replace(free=5 << 20)

    monkeypatch.setattr(snapshots.shutil, "disk_usage", filling)
    out = tmp_path / "out"
    res = _run(_case(tmp_path), out)
    assert res.status == "failed", res.message
    assert "no space left on its filesystem" in res.message and "snapshots.partial.h5" in res.message
    stage = out / run_dir.INCOMPLETE_DIR
    with h5py.File(stage / "snapshots.partial.h5", "r") as f:
        assert f.attrs["status"] == "failed"
        assert len([g for g in f["snapshots"].values() if "time" in g.attrs]) == 3
    assert (stage / "rasters" / "max_flow_depth.tif").is_file()
    assert json.loads((stage / "report.json").read_text())["terrain"] is not None


def test_the_output_directory_deleted_while_running(tmp_path):
    """``rm -r`` of the output directory mid-run: exit 1, one line saying the
    file is gone, and nothing recreated in its place."""
    import time

    case = _case(tmp_path)
    out = tmp_path / "out"
    proc = _start(case, out)
    _wait_for(out / run_dir.INCOMPLETE_DIR / "snapshots.partial.h5", proc)
    time.sleep(0.5)
    shutil.rmtree(out)
    stdout, stderr = _finish(proc)
    assert proc.returncode == 1, (stdout, stderr)
    assert "it is gone (the output directory was deleted or moved" in stderr and "Traceback" not in stderr, stderr
    assert not out.exists()


# ------------------------------------------------------------------ runs nobody watches
def test_progress_lines_and_run_log_when_nobody_watches(tmp_path, monkeypatch):
    """Standard error not a terminal (a batch job's log): plain progress lines
    at intervals (0.02 s here instead of 30 s), and run.log in the output
    directory with the run id, the particles and the status."""
    from typer.testing import CliRunner

    from debrisflow import logs

    monkeypatch.setattr(logs, "PROGRESS_INTERVAL", 0.02)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", str(_case(tmp_path)), "--output", str(out), "--set", "time.end=60",
                                      "--set", "numerics.sleeping.enabled=false"])
    assert result.exit_code == 0, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("isolation slide: t = ")]
    assert len(lines) >= 2, result.output
    assert re.search(r"t = [\d.]+ of 60 s \(\d+ %\), step \d+, \d+ particles, dt [\d.e+-]+ s, [\d.]+ s elapsed", lines[0])
    log = (out / "run.log").read_text()
    rid = _h5_run_id(out / "snapshots.h5")
    assert f"run {rid} of " in log and "100 particles (100 solid)" in log and "INFO status: complete" in log
    quiet = CliRunner().invoke(app, ["run", str(_case(tmp_path)), "--output", str(out), "--quiet"])
    assert "isolation slide: t = " not in quiet.output
