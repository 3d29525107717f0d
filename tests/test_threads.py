"""The automatic thread count (debrisflow/threads.py): the tuner keeps the
faster of one thread and all cores as timed, and switching threads mid-run
changes no result."""

from pathlib import Path

import h5py
import numba
import numpy as np
import pytest

from debrisflow import api
from debrisflow.threads import SERIAL_BELOW, ThreadTuner

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "terrain" / "sham_tseng_like.yaml"
needs_two = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs at least 2 Numba threads")


@pytest.fixture
def restore_threads():
    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def _feed(tuner, cost, steps, particles=1000, wrote=()):
    """Steps whose time is cost(threads in use); returns the counts used, in order."""
    used = []
    for s in range(steps):
        used.append(tuner.current)
        tuner.step(cost(tuner.current), particles, s, timed=s not in wrote)
    return used


@needs_two
@pytest.mark.parametrize("faster", [1, 2])
def test_tuner_keeps_the_faster_count(restore_threads, faster):
    """Whichever count it starts on, the tuner ends on the one whose steps
    take less time, and after its first trial runs every step on it until
    the next trial; its record counts every step."""
    for start in (1, 2):
        t = ThreadTuner(start, 2)
        cost = (lambda k: 0.010 if k == faster else 0.013)
        steps = t.WARMUP + 2 * t.TRIAL + 50
        used = _feed(t, cost, steps)
        assert t.current == faster and numba.get_num_threads() == faster
        assert used[t.WARMUP + 2 * t.TRIAL:] == [faster] * 50
        assert sum(t.as_dict()["steps_on"].values()) == steps
        assert t.trials[0]["threads"] == faster
        assert t.trials[0]["step_s"][str(faster)] == pytest.approx(0.010)


@needs_two
def test_tuner_switches_only_for_a_clear_gain(restore_threads):
    """Within MARGIN the current count is kept; the retry interval doubles
    while the choice stands, up to RETRY_MAX."""
    t = ThreadTuner(1, 2)
    cost = (lambda k: 0.0100 if k == 2 else 0.0101)  # 1 % faster on two: not worth a switch
    _feed(t, cost, t.WARMUP + 2 * t.TRIAL + 1)
    assert t.current == 1 and t._retry == 2 * t.RETRY
    total = t.WARMUP + 2 * t.TRIAL + 1
    while t._retry < t.RETRY_MAX:
        n = t._left + 2 * t.TRIAL
        _feed(t, cost, n)
        total += n
    assert t._retry == t.RETRY_MAX and all(x["threads"] == 1 for x in t.trials)


@needs_two
def test_tuner_retries_when_the_particles_change_and_ignores_output_steps(restore_threads):
    """A change of the particle count by more than RECOUNT starts a trial at
    once; a step that wrote a snapshot (slow) is not timed; the first step
    after a switch is not timed."""
    t = ThreadTuner(2, 2)
    slow_on_one = (lambda k: 0.02 if k == 1 else 0.01)
    _feed(t, slow_on_one, t.WARMUP + 2 * t.TRIAL + 3)
    assert len(t.trials) == 1 and t.current == 2
    t.step(0.01, 2000, 99)  # the flow split: a trial now
    assert t._phase == "trial"
    # in this trial the output steps on two threads would look slow; they are not timed
    first = t.TRIAL  # the trial's steps on the current count
    for s in range(first):
        t.step(0.5 if s % 3 == 0 else 0.01, 2000, 100 + s, timed=s % 3 != 0)
    for s in range(t.TRIAL):
        t.step(0.02, 2000, 200 + s)
    assert len(t.trials) == 2 and t.current == 2
    assert t.trials[1]["step_s"]["2"] == pytest.approx(0.01)
    assert t.trials[1]["step_s"]["1"] == pytest.approx(0.02)


@needs_two
def test_tuner_cuts_a_hopeless_half_short_and_skips_short_runs(restore_threads):
    """The other count's half ends after ABORT_AFTER timed steps that took
    ABORT_RATIO times the current's; with fewer than MIN_REMAINING steps
    left no trial starts."""
    t = ThreadTuner(1, 2)
    used = _feed(t, lambda k: 0.01 if k == 1 else 0.03, t.WARMUP + t.TRIAL + 1 + t.ABORT_AFTER + 5)
    assert t.trials[0]["threads"] == 1 and t.current == 1
    assert used.count(2) == 1 + t.ABORT_AFTER  # the untimed first step after the switch, then the timed ones
    short = ThreadTuner(1, 2)
    for s in range(100):
        short.step(0.01, 1000, s, remaining=short.MIN_REMAINING - 1)
    assert short.trials == [] and short.as_dict()["steps_on"] == {"1": 100}


def test_no_tuner_when_threads_are_given_one_core_or_a_small_run(monkeypatch):
    """No tuner for numerics.threads > 0, on one core, or for a run that
    starts on one thread (below SERIAL_BELOW: it stays there); one that
    starts on all cores."""
    class P:
        n = 600

    class S:
        threads, dim = 1, 2
        phases = {"solid": P}

    assert ThreadTuner.for_run(S) is None
    S.threads = 0
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 2)
    assert ThreadTuner.for_run(S) is None  # 600 < SERIAL_BELOW[2]
    P.n = SERIAL_BELOW[2]
    assert ThreadTuner.for_run(S).current == 2
    monkeypatch.setattr(numba.config, "NUMBA_NUM_THREADS", 1)
    assert ThreadTuner.for_run(S) is None


@needs_two
def test_switching_threads_mid_run_changes_no_result(tmp_path, monkeypatch, restore_threads):
    """The Sham-Tseng-like DTM case (about 830 particles, 4 s) on one thread
    and with the tuner switching between 1 and 2 threads every few steps:
    every dataset of the snapshot file is identical bit for bit, and the
    tuner did run steps on both counts."""
    common = ["numerics.particle_spacing=0.7", "time.end=4", "output.plots=false", "time.snapshot_interval=0.5"]
    one = api.run_case(api.load_case(CASE, common + ["numerics.threads=1"]), output=tmp_path / "one",
                       progress=False)
    monkeypatch.setattr(ThreadTuner, "WARMUP", 1)
    monkeypatch.setattr(ThreadTuner, "TRIAL", 2)
    monkeypatch.setattr(ThreadTuner, "RETRY", 3)
    monkeypatch.setattr(ThreadTuner, "RETRY_MAX", 3)
    monkeypatch.setattr(ThreadTuner, "MIN_REMAINING", 0)
    monkeypatch.setitem(SERIAL_BELOW, 2, 0)  # start on two threads (830 particles would start, and stay, on one)
    auto = api.run_case(api.load_case(CASE, common + ["numerics.threads=0"]), output=tmp_path / "auto",
                        progress=False)
    assert one.status == auto.status == "complete"
    on = auto.stats.threads["steps_on"]
    assert set(on) == {"1", "2"} and sum(on.values()) == auto.stats.steps == one.stats.steps
    assert len(auto.stats.threads["trials"]) >= 3
    with h5py.File(one.snapshots_path) as a, h5py.File(auto.snapshots_path) as b:
        names = []
        a.visit(names.append)
        data = [n for n in names if isinstance(a[n], h5py.Dataset)]
        assert len(data) > 20
        for n in data:
            assert np.array_equal(a[n][()], b[n][()]), n
