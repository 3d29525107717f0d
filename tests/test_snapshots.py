"""The HDF5 snapshot file: round trips, time series, crash safety."""

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from debrisflow.io import snapshots as snapio
from debrisflow.io import SnapshotWriter, open_results, SnapshotReader
from debrisflow.records import SNAPSHOT_FIELDS, MonitorRow, RunStats, Snapshot

ROOT = {
    "debrisflow_version": "0.1.0",
    "case_hash": "abc123",
    "case_yaml": "title: test\ndimension: 1\noutput:\n  front_threshold: 0.02\n",
    "dimension": 1,
    "numpy_version": np.__version__,
    "numba_version": None,  # skipped, not stored
    "height_convention": "vertical",
    "coordinates": "map",
    "solid_density": 2000.0,
    "fluid_density": 1000.0,
    "source_dir": Path("/some/where"),  # stored as text
    "tags": ["a", "b"],  # stored as JSON text
}


def phase_fields(n, d=1, seed=0):
    rng = np.random.default_rng(seed)
    f = {
        "position": rng.random((n, d)),
        "velocity": rng.random((n, d)),
        "height": rng.random(n),
        "flow_depth": rng.random(n),
        "porosity": rng.random(n),
        "volume": rng.random(n),
        "smoothing_length": rng.random(n),
    }
    assert set(f) == set(SNAPSHOT_FIELDS)
    return f


def row(t, phases=("solid", "fluid"), extra=None):
    ph = {p: {"front": 10.0 + t, "rear": t, "max_speed": 2.0 * t, "volume": 5.0, "kinetic_energy": t * t} for p in phases}
    if extra:
        for p in ph:
            ph[p].update(extra)
    return MonitorRow(time=t, dt=1e-3, step=int(t * 1000), kinetic_energy=2 * t * t, phases=ph)


def done(status="complete"):
    return RunStats(status=status, message="ok", end_time=1.0, steps=10, dt_min=1e-3, dt_max=2e-3,
                    wall_time=0.5, particles={"solid": 3}, removed={"solid": 0})


def assert_snap_equal(a: Snapshot, b: Snapshot):
    assert a.time == b.time
    assert set(a.phases) == set(b.phases)
    for p in a.phases:
        assert set(a.phases[p]) == set(b.phases[p])
        for k in a.phases[p]:
            np.testing.assert_array_equal(a.phases[p][k], b.phases[p][k])


def test_round_trip_two_snapshots_two_phases(tmp_path):
    snaps = [
        Snapshot(0.0, {"solid": phase_fields(5, seed=1), "fluid": phase_fields(7, seed=2)}),
        Snapshot(0.5, {"solid": phase_fields(5, seed=3), "fluid": phase_fields(6, seed=4)}),
    ]
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        for s in snaps:
            w.write_snapshot(s)
        assert w.count == 2
        w.finish(done())
    res = open_results(tmp_path)
    assert res.complete and res.status == "complete" and res.path == tmp_path / "snapshots.h5"
    assert len(res) == 2
    np.testing.assert_array_equal(res.times, [0.0, 0.5])
    assert_snap_equal(res.snapshot(0), snaps[0])
    assert_snap_equal(res.snapshot(-1), snaps[1])
    assert res.phases == ["solid", "fluid"]
    for key in ("debrisflow_version", "case_hash", "case_yaml", "dimension", "height_convention",
                "solid_density", "fluid_density", "status", "format_version", "created", "run_stats"):
        assert key in res.attrs, key
    assert "numba_version" not in res.attrs
    assert res.attrs["source_dir"] == "/some/where" and res.attrs["tags"] == '["a", "b"]'
    assert res.attrs["format_version"] == 1 and res.dimension == 1
    assert res.stats["steps"] == 10 and res.stats["particles"] == {"solid": 3}
    assert res.case == {"title": "test", "dimension": 1, "output": {"front_threshold": 0.02}}
    assert res.density("solid") == 2000.0
    with h5py.File(res.path) as f:
        assert list(f["snapshots"]) == ["000000", "000001"]
        for name, (unit, desc) in SNAPSHOT_FIELDS.items():
            ds = f["snapshots/000001/fluid"][name]
            assert ds.dtype == np.float64
            assert ds.attrs["units"] == unit and ds.attrs["description"] == desc
    with pytest.raises(IndexError):
        res.snapshot(2)


def test_round_trip_one_phase_2d_large_arrays_are_compressed(tmp_path):
    n = snapio.COMPRESS_ABOVE  # N x 2 arrays have 2N elements: compressed
    snaps = [Snapshot(t, {"solid": phase_fields(n, d=2, seed=int(t))}) for t in (0.0, 1.0)]
    with SnapshotWriter(tmp_path / "snapshots.h5", dict(ROOT, dimension=2)) as w:
        for s in snaps:
            w.write_snapshot(s)
        w.finish(done("stopped_at_rest"))
    res = open_results(tmp_path / "snapshots.h5")  # a file path works too
    assert res.complete and res.status == "stopped_at_rest"
    assert res.phases == ["solid"]
    assert_snap_equal(res.snapshot(1), snaps[1])
    with h5py.File(res.path) as f:
        assert f["snapshots/000000/solid/position"].compression == "gzip"
        assert f["snapshots/000000/solid/height"].compression is None  # N elements: small
        assert "fluid" not in f["snapshots/000000"]


def test_empty_phase_round_trip(tmp_path):
    empty = {k: (np.empty((0, 1)) if k in ("position", "velocity") else np.empty(0)) for k in SNAPSHOT_FIELDS}
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        w.write_snapshot(Snapshot(0.0, {"fluid": empty}))
        w.finish(done())
    snap = open_results(tmp_path).snapshot(0)
    assert snap.phases["fluid"]["position"].shape == (0, 1)


def test_bad_snapshots_are_refused(tmp_path):
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        bad = phase_fields(4)
        bad["height"] = np.zeros(3)
        with pytest.raises(ValueError, match="particle count"):
            w.write_snapshot(Snapshot(0.0, {"solid": bad}))
        with pytest.raises(ValueError, match="unknown phase"):
            w.write_snapshot(Snapshot(0.0, {"water": phase_fields(4)}))
        w.finish(done())


def test_timeseries_round_trip_with_buffer_flushes(tmp_path, monkeypatch):
    monkeypatch.setattr(snapio, "MAX_BUFFERED_ROWS", 3)
    times = np.arange(10) * 0.25
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        for i, t in enumerate(times):
            if i == 4:
                w.write_snapshot(Snapshot(t, {"solid": phase_fields(3)}))
            # a new key appears at row 6, the fluid phase disappears at row 8
            w.write_monitor(row(t, ("solid", "fluid") if i < 8 else ("solid",), {"late": 1.0} if i >= 6 else None))
        w.finish(done())
    ts = open_results(tmp_path).timeseries()
    np.testing.assert_array_equal(ts["time"], times)
    np.testing.assert_array_equal(ts["step"], (times * 1000).astype(int))
    assert ts["step"].dtype.kind == "i"
    np.testing.assert_array_equal(ts["kinetic_energy"], 2 * times**2)
    np.testing.assert_array_equal(ts["solid"]["front"], 10.0 + times)
    np.testing.assert_array_equal(ts["solid"]["max_speed"], 2.0 * times)
    np.testing.assert_array_equal(ts["fluid"]["front"][:8], 10.0 + times[:8])
    assert np.all(np.isnan(ts["fluid"]["front"][8:]))
    late = ts["solid"]["late"]
    assert np.all(np.isnan(late[:6])) and np.all(late[6:] == 1.0)
    with h5py.File(tmp_path / "snapshots.h5") as f:
        assert f["timeseries/solid/front"].attrs["units"] == "m"
        assert f["timeseries/time"].attrs["units"] == "s"


def test_writer_works_on_partial_file_and_renames_on_finish(tmp_path):
    final = tmp_path / "out" / "snapshots.h5"
    w = SnapshotWriter(final, ROOT)
    partial = tmp_path / "out" / "snapshots.partial.h5"
    assert partial.exists() and not final.exists()
    w.write_snapshot(Snapshot(0.0, {"solid": phase_fields(3)}))
    w.write_monitor(row(0.0))
    assert w.finish(done()) == final
    assert final.exists() and not partial.exists()
    res = open_results(final.parent)
    assert res.complete and len(res) == 1 and res.timeseries()["time"].tolist() == [0.0]
    with pytest.raises(RuntimeError):
        w.write_snapshot(Snapshot(1.0, {"solid": phase_fields(3)}))


def _complete_run(path):
    with SnapshotWriter(path, ROOT) as w:
        w.write_snapshot(Snapshot(0.0, {"solid": phase_fields(3)}))
        w.finish(done())
    return path.read_bytes(), path.stat().st_mtime_ns


def test_abort_keeps_earlier_complete_file_and_marks_partial(tmp_path):
    final = tmp_path / "snapshots.h5"
    before, mtime = _complete_run(final)
    w = SnapshotWriter(final, ROOT)
    w.write_snapshot(Snapshot(0.0, {"solid": phase_fields(3, seed=9)}))
    w.write_monitor(row(0.1))
    assert w.abort(RunStats(status="interrupted", message="Ctrl-C")) == tmp_path / "snapshots.partial.h5"
    w.abort()  # a second call does nothing
    assert final.read_bytes() == before and final.stat().st_mtime_ns == mtime
    res = open_results(tmp_path)
    assert not res.complete
    assert res.status == "interrupted" and res.status_message == "Ctrl-C"
    assert res.path == tmp_path / "snapshots.partial.h5"
    assert res.superseded == final
    assert "INCOMPLETE" in res.describe_status() and "Ctrl-C" in res.describe_status()
    assert res.timeseries()["time"].tolist() == [0.1]  # buffered rows were written
    assert res.stats["status"] == "interrupted"
    earlier = open_results(tmp_path, prefer="complete")
    assert earlier.complete and earlier.path == final


def test_context_manager_aborts_on_exceptions(tmp_path):
    final = tmp_path / "snapshots.h5"
    with pytest.raises(ZeroDivisionError):
        with SnapshotWriter(final, ROOT) as w:
            w.write_snapshot(Snapshot(0.0, {"solid": phase_fields(3)}))
            1 / 0
    res = open_results(tmp_path)
    assert res.status == "failed" and "ZeroDivisionError" in res.status_message and not res.complete
    assert not final.exists()
    with pytest.raises(KeyboardInterrupt):
        with SnapshotWriter(final, ROOT):
            raise KeyboardInterrupt
    assert open_results(tmp_path).status == "interrupted"
    with SnapshotWriter(final, ROOT):
        pass  # left without finish(): not a complete result
    assert open_results(tmp_path).status == "failed" and not final.exists()


def test_finish_with_a_failure_status_aborts(tmp_path):
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        assert w.finish(RunStats(status="failed", message="dt collapse")).name == "snapshots.partial.h5"
    res = open_results(tmp_path)
    assert res.status == "failed" and res.status_message == "dt collapse"
    assert not (tmp_path / "snapshots.h5").exists()


def test_killed_writer_leaves_readable_incomplete_file(tmp_path):
    final = tmp_path / "snapshots.h5"
    before, _ = _complete_run(final)
    script = textwrap.dedent(
        f"""
        import os, numpy as np
        from debrisflow.io import SnapshotWriter
        from debrisflow.records import Snapshot
        w = SnapshotWriter({str(final)!r}, {{"dimension": 1}})
        f = {{k: np.full((4, 1) if k in ("position", "velocity") else 4, 1.5) for k in
              ("position", "velocity", "height", "flow_depth", "porosity", "volume", "smoothing_length")}}
        w.write_snapshot(Snapshot(0.0, {{"solid": f}}))
        w.write_snapshot(Snapshot(0.5, {{"solid": f}}))
        os._exit(9)  # hard kill: no finish, no abort, no close
        """
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True)
    assert proc.returncode == 9, proc.stderr
    res = open_results(tmp_path)
    assert res.status == "running" and not res.complete
    assert res.stats is None
    assert "never finished" in res.describe_status()
    np.testing.assert_array_equal(res.times, [0.0, 0.5])
    assert np.all(res.snapshot(1).phases["solid"]["height"] == 1.5)
    assert final.read_bytes() == before


def test_reader_can_peek_at_a_running_writer(tmp_path):
    with SnapshotWriter(tmp_path / "snapshots.h5", ROOT) as w:
        w.write_snapshot(Snapshot(0.0, {"solid": phase_fields(3)}))
        res = SnapshotReader(tmp_path / "snapshots.partial.h5")
        assert res.status == "running" and len(res) == 1
        w.finish(done())


def test_no_results(tmp_path):
    with pytest.raises(FileNotFoundError):
        open_results(tmp_path)


def test_concurrent_run_is_refused_and_a_reader_can_peek(tmp_path):
    final = tmp_path / "snapshots.h5"
    script = textwrap.dedent(
        f"""
        import sys, numpy as np
        from debrisflow.io import SnapshotWriter
        from debrisflow.records import RunStats, Snapshot
        f = {{k: np.ones((2, 1)) if k in ("position", "velocity") else np.ones(2) for k in
              ("position", "velocity", "height", "flow_depth", "porosity", "volume", "smoothing_length")}}
        with SnapshotWriter({str(final)!r}, {{"dimension": 1}}) as w:
            w.write_snapshot(Snapshot(0.0, {{"solid": f}}))
            print("ready", flush=True)
            sys.stdin.readline()
            w.finish(RunStats(status="complete"))
        """
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", script], env=env, text=True,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
        res = open_results(tmp_path)  # another process holds the file: still readable
        assert res.status == "running" and len(res) == 1
        with pytest.raises(snapio.OutputBusyError):
            SnapshotWriter(final, ROOT)
        proc.stdin.write("\n")
        proc.stdin.flush()
        assert proc.wait(timeout=60) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            stream.close()
    res = open_results(tmp_path)
    assert res.complete and len(res) == 1 and res.snapshot(0).phases["solid"]["height"].tolist() == [1.0, 1.0]
