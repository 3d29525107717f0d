"""A run that breaks down stops with one clear message, writes the last good
state and leaves its results marked incomplete (never looking complete)."""

from pathlib import Path

import numpy as np

from debrisflow import api, engine
from debrisflow.io import open_results

CASES = Path(__file__).resolve().parents[1] / "cases"
QUICK = ["numerics.particle_spacing=0.25", "time.end=0.5"]


def _run(tmp_path, overrides):
    loaded = api.load_case(CASES / "paper" / "dambreak_4_2_drag.yaml", QUICK + overrides)
    return api.run_case(loaded, output=tmp_path, progress=False)


def test_collapsing_time_step_stops_the_run(tmp_path):
    """numerics.dt_min above the CFL step: the run fails at once with the
    time, the step and the limit in the message; the partial file says so."""
    res = _run(tmp_path, ["numerics.dt_min=1.0"])
    assert res.status == "failed"
    assert "time step collapsed" in res.message and "numerics.dt_min" in res.message
    results = open_results(tmp_path)
    assert not results.complete and results.status == "failed"
    assert "time step collapsed" in results.status_message
    assert len(results) >= 1  # the last good state was written
    assert not (tmp_path / "snapshots.h5").exists()


def test_non_finite_state_stops_the_run(tmp_path, monkeypatch):
    """A NaN appearing in the accelerations (injected at the 5th evaluation):
    the run fails naming the phase, the particle and the time, the last good
    snapshot (finite) is written, and an earlier complete result survives."""
    good = _run(tmp_path, [])
    assert good.status in ("complete", "stopped_at_rest")
    before = (tmp_path / "snapshots.h5").read_bytes()

    real = engine.Engine.evaluate
    calls = {"n": 0}

    def poisoned(self, pos, vel, **kw):
        ev = real(self, pos, vel, **kw)
        calls["n"] += 1
        if calls["n"] >= 5:
            ev["solid"].acc[3, 0] = np.nan
        return ev

    monkeypatch.setattr(engine.Engine, "evaluate", poisoned)
    res = _run(tmp_path, [])
    assert res.status == "failed"
    assert "non-finite" in res.message and "solid particle 3" in res.message and "t = " in res.message
    results = open_results(tmp_path)
    assert not results.complete and results.status == "failed"
    last = results.snapshot(-1)
    assert np.isfinite(last.phases["solid"]["velocity"]).all()
    assert (tmp_path / "snapshots.h5").read_bytes() == before  # the earlier result is untouched
