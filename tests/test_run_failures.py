"""A run that breaks down stops with one clear message, writes the last good
state and leaves its results marked incomplete (never looking complete)."""

from pathlib import Path

import numpy as np
import pytest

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
    # the NaN reaches the neighbours within the step (the drag's smoothed slip): all are named
    assert "non-finite" in res.message and "solid particle" in res.message and "t = " in res.message
    assert "3" in res.message.split("affected: ")[1].split(", ")
    results = open_results(tmp_path)
    assert not results.complete and results.status == "failed"
    last = results.snapshot(-1)
    assert np.isfinite(last.phases["solid"]["velocity"]).all()
    assert (tmp_path / "snapshots.h5").read_bytes() == before  # the earlier result is untouched


def _film_case(min_height):
    """A dry block sliding to rest (Coulomb 30 deg, 2 m/s) and, 20 m away, a
    water film 5 mm deep drifting at 0.05 m/s (frictionless: it never stops)."""
    stop = {"min_time": 0.1}
    if min_height is not None:
        stop["min_height"] = min_height
    return dict(
        dimension=1,
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=30.0),
                               basal_normal_stress="total"),
                    fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="interval", x_min=0.0, x_max=10.0), h_s=1.0, h_w=0.0, velocity=[2.0]),
                 dict(region=dict(shape="interval", x_min=30.0, x_max=40.0), h_s=0.0, h_w=0.005,
                      velocity=[0.05])],
        numerics=dict(particle_spacing=0.1),
        time=dict(end=3.0, stop=stop),
    )


def test_stop_min_height_ignores_thin_films():
    """The block stops after 2 / (tan(30) g) = 0.35 s. Counting every particle
    the run goes on to its end (3 s) because the film drifts at 0.05 m/s;
    with time.stop.min_height = 0.01 m it stops at rest before 2 s."""
    from debrisflow.verification.runner import run_dict

    full = run_dict(_film_case(None))
    assert full.stats.status == "complete" and full.stats.end_time == pytest.approx(3.0)
    thin = run_dict(_film_case(0.01))
    assert thin.stats.status == "stopped_at_rest", thin.stats.message
    assert 0.35 <= thin.stats.end_time < 2.0  # measured 1.19 s: the block's ends slump a little longer
    assert "deeper than 0.01 m" in thin.stats.message
    s = thin.last.phases["solid"]
    assert np.abs(s["velocity"]).max() <= 0.01


def test_particle_leaving_through_a_wall_stops_the_run(tmp_path, monkeypatch):
    """The wall enforcement replaced by one that lets particle 0 of the solid
    through the back wall (x = -10 m) at the 5th step: the independent check
    after it stops the run naming the phase, the particle, the wall, the time
    and the positions, and the results are marked failed with the last good
    (inside) snapshot."""
    real = engine.enforce
    calls = {"n": 0}

    def leaky(pos, vel, pos_old, walls_1d, walls_2d):
        hits = real(pos, vel, pos_old, walls_1d, walls_2d)
        calls["n"] += 1
        if calls["n"] == 9 and pos.shape[0]:  # both phases pass here: the 5th step's solid
            pos[0, 0] = walls_1d.min() - 0.5
        return hits

    monkeypatch.setattr(engine, "enforce", leaky)
    res = _run(tmp_path, [])
    assert res.status == "failed"
    assert "solid particle 0 left the domain through wall point 0 (x = -10 m)" in res.message, res.message
    assert "t = " in res.message and "to [-10.5" in res.message
    results = open_results(tmp_path)
    assert not results.complete and results.status == "failed"
    last = results.snapshot(-1)
    assert last.phases["solid"]["position"][:, 0].min() > -10.0


def _numba_style_interrupt():
    """What a Ctrl-C that lands while Numba unpickles a compiled function's
    globals raises (seen in a batch worker): a SystemError chained to it."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as kbi:
        try:
            raise SystemError("<function _numba_unpickle> returned a result with an exception set") from kbi
        except SystemError as exc:
            return exc


def test_a_ctrl_c_that_numba_re_raised_is_an_interrupt_not_a_failure(tmp_path, monkeypatch):
    """In the loop: the run ends 'interrupted' at its time with the last good
    snapshot, and run_case re-raises KeyboardInterrupt (exit 130, not 1)."""
    from debrisflow.records import caused_by_ctrl_c

    assert caused_by_ctrl_c(_numba_style_interrupt()) and caused_by_ctrl_c(KeyboardInterrupt())
    assert not caused_by_ctrl_c(SystemError("a real failure")) and not caused_by_ctrl_c(ValueError())
    real = engine.Engine.evaluate
    calls = {"n": 0}

    def interrupted(self, pos, vel, **kw):
        calls["n"] += 1
        if calls["n"] == 7:
            raise _numba_style_interrupt()
        return real(self, pos, vel, **kw)

    monkeypatch.setattr(engine.Engine, "evaluate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, [])
    results = open_results(tmp_path)
    assert results.status == "interrupted" and not results.complete
    assert "interrupted (Ctrl-C) at t = " in results.status_message
    assert len(results) >= 2  # the initial state and the last good one


def test_a_re_raised_ctrl_c_outside_the_loop_is_an_interrupt(tmp_path, monkeypatch):
    monkeypatch.setattr(engine.Engine, "match_initial_heights",
                        lambda self, *a, **k: (_ for _ in ()).throw(_numba_style_interrupt()))
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, [])
    results = open_results(tmp_path)
    assert results.status == "interrupted" and results.status_message == "interrupted (Ctrl-C)"
