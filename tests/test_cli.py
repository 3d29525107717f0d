"""The command line: init, --help/--version, bad input, exit codes.

The engine is not run: `run_case` and `postprocess` of debrisflow.api are
replaced by fakes where a test needs them.
"""

from __future__ import annotations

import subprocess
import sys
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

import debrisflow
from debrisflow import api
from debrisflow.cli import app
from debrisflow.config.loader import load_case

from test_config_errors import BASE, write

runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, [str(a) for a in args])


def test_version():
    result = invoke("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"debrisflow {debrisflow.__version__}"


def test_help_lists_the_commands():
    result = invoke("--help")
    assert result.exit_code == 0
    for command in ("run", "init", "postprocess"):
        assert command in result.stdout


def test_help_does_not_import_the_engine():
    code = ("import sys; from debrisflow.cli import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('HEAVY', sorted(m for m in ('numba', 'pydantic', 'h5py', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "HEAVY []"


def test_init_writes_a_valid_case(tmp_path):
    target = tmp_path / "case.yaml"
    result = invoke("init", target)
    assert result.exit_code == 0, result.output
    assert f"wrote {target}" in result.stdout
    loaded = load_case(target)
    assert loaded.case.dimension == 1
    # a second init refuses to overwrite, --force does
    again = invoke("init", target)
    assert again.exit_code == 2 and "use --force" in again.stderr
    assert invoke("init", target, "--force").exit_code == 0


def test_init_list():
    result = invoke("init", "--list")
    assert result.exit_code == 0
    first = result.stdout.splitlines()[0]
    assert first.startswith("template") and "dam break" in first


def test_init_unknown_case(tmp_path):
    result = invoke("init", tmp_path / "x.yaml", "--case", "paper/nope")
    assert result.exit_code == 2
    assert "no shipped case named 'paper/nope'" in result.stderr
    assert not (tmp_path / "x.yaml").exists()


def test_init_without_path():
    result = invoke("init")
    assert result.exit_code == 2 and "give the PATH" in result.stderr


def test_run_bad_file_exits_2_with_the_message(tmp_path):
    path = write(tmp_path, BASE.replace("cfl: 0.4", "cfl: 9"))
    result = invoke("run", path)
    assert result.exit_code == 2
    assert f"Invalid case file {path}" in result.stderr
    assert "numerics.cfl = 9" in result.stderr
    assert "Traceback" not in result.output
    assert result.stdout == ""


def test_run_missing_file_in_a_real_process(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "debrisflow", "run", str(tmp_path / "missing.yaml")],
        capture_output=True, text=True,
    )
    assert proc.returncode == 2
    assert f"case file not found: {tmp_path / 'missing.yaml'}" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_run_bad_override_exits_2(tmp_path):
    result = invoke("run", write(tmp_path, BASE), "--set", "numerics.cfl=9")
    assert result.exit_code == 2
    assert "--set numerics.cfl=9" in result.stderr and "Traceback" not in result.output


def test_set_overrides_of_time_end_and_spacing(tmp_path):
    path = write(tmp_path, BASE)
    loaded = load_case(path, ["time.end=2", "numerics.particle_spacing=0.01"])
    assert loaded.case.time.end == 2.0 and loaded.case.numerics.particle_spacing == 0.01


class FakeRun:
    """Stands in for api.run_case; records what the CLI passed."""

    def __init__(self, status="complete", raises=None):
        self.status, self.raises, self.calls = status, raises, []

    def __call__(self, loaded, output=None, progress=True):
        self.calls.append((loaded, output, progress))
        if self.raises:
            raise self.raises
        return SimpleNamespace(status=self.status, message="", output_dir=output or loaded.output_dir)


def test_run_passes_overrides_output_and_quiet(tmp_path, monkeypatch):
    fake = FakeRun()
    monkeypatch.setattr(api, "run_case", fake, raising=False)
    result = invoke("run", write(tmp_path, BASE), "--set", "time.end=2",
                    "-s", "numerics.particle_spacing=0.01", "--output", tmp_path / "out", "--quiet")
    assert result.exit_code == 0, result.output
    loaded, output, progress = fake.calls[0]
    assert loaded.case.time.end == 2.0 and loaded.case.numerics.particle_spacing == 0.01
    assert output == tmp_path / "out" and progress is False
    assert "status: complete" in result.stdout and str(tmp_path / "out") in result.stdout


@pytest.mark.parametrize("status, code", [("complete", 0), ("stopped_at_rest", 0), ("failed", 1),
                                          ("interrupted", 130)])
def test_run_exit_codes(tmp_path, monkeypatch, status, code):
    monkeypatch.setattr(api, "run_case", FakeRun(status), raising=False)
    result = invoke("run", write(tmp_path, BASE))
    assert result.exit_code == code
    assert f"status: {status}" in result.output


def test_run_keyboard_interrupt(tmp_path, monkeypatch):
    monkeypatch.setattr(api, "run_case", FakeRun(raises=KeyboardInterrupt()), raising=False)
    path = write(tmp_path, BASE)
    result = invoke("run", path)
    assert result.exit_code == 130
    out = path.parent / "results"
    assert (f"interrupted (Ctrl-C): this run's results are marked incomplete in {out}/incomplete; "
            f"the earlier complete results in {out}, if any, are untouched") in result.stderr


def fake_postprocess(complete):
    def postprocess(output_dir):
        return SimpleNamespace(complete=complete, report_paths=[output_dir / "report.md"],
                               plot_paths=[output_dir / "profiles.png"], message="done")
    return postprocess


def test_postprocess_exit_codes(tmp_path, monkeypatch):
    monkeypatch.setattr(api, "postprocess", fake_postprocess(True), raising=False)
    result = invoke("postprocess", tmp_path)
    assert result.exit_code == 0
    assert f"report: {tmp_path / 'report.md'}" in result.stdout
    assert f"plot: {tmp_path / 'profiles.png'}" in result.stdout

    monkeypatch.setattr(api, "postprocess", fake_postprocess(False), raising=False)
    result = invoke("postprocess", tmp_path)
    assert result.exit_code == 3 and "INCOMPLETE" in result.stderr

    result = invoke("postprocess", tmp_path / "nothing")
    assert result.exit_code == 2 and "no results" in result.stderr


def test_postprocess_refuses_an_hdf5_file_that_is_not_ours(tmp_path):
    """A valid HDF5 file without debrisflow's layout as snapshots.h5: exit 2
    with the file named, no report written (it used to write one and exit 3
    for an 'unknown' status)."""
    import h5py

    with h5py.File(tmp_path / "snapshots.h5", "w") as f:
        f["x"] = [1.0, 2.0]
    result = invoke("postprocess", tmp_path)
    assert result.exit_code == 2, result.stderr
    assert str(tmp_path / "snapshots.h5") in result.stderr and "not debrisflow results" in result.stderr
    assert not (tmp_path / "report.json").exists() and not (tmp_path / "report.md").exists()


def test_importing_the_library_leaves_the_process_alone():
    """A notebook importing debrisflow (and running the engine's set-up) keeps
    its environment; the command line tunes its own process
    (debrisflow/process.py)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    code = ("import os, debrisflow, debrisflow.api, debrisflow.engine, debrisflow.batch; "
            "print(os.environ.get('OMP_WAIT_POLICY'))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "None"
    code = ("import os; from debrisflow import process; process.tune(); print(os.environ.get('OMP_WAIT_POLICY'))")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "PASSIVE"
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OMP_WAIT_POLICY": "ACTIVE"},
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ACTIVE"  # the user's choice wins
