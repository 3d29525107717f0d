"""How many Numba threads a run's steps use.

``numerics.threads`` > 0 is used as given (at most the cores). At 0
(automatic) the run starts from a rule of thumb, :func:`first_choice`: one
thread below SERIAL_BELOW particles, where it stays, else all cores, and
then a :class:`ThreadTuner` times the run's own steps on one thread and on
all cores and keeps the faster, trying again from time to time as the flow
spreads, splits or entrains. This changes no result: the
kernels give the same numbers on any number of threads (each parallel loop
writes its own slots, its only reduction is a maximum, and the transpose's
blocks are placed in a fixed order); tests/test_numerics_units.py checks the
gather kernels, tests/test_threads.py a whole DTM run bit for bit with the
tuner switching.

Why measure: what a second thread repays depends on the work per step and
particle, not on the particle count alone. On this project's 2-core
machine, with passive waits (debrisflow.process), two threads ran the flat
dam break 1.27x faster at 1,024 particles (benchmarks/results/threads.md),
but the Sham-Tseng-like DTM case 1.35x slower at 832 particles and 1.2x
faster at 3,182 (docs/performance.md, "Threads"): each of a DTM step's
many small parallel loops costs a wake-up of the other thread.
"""

from __future__ import annotations

import logging
from typing import Dict, List, Optional

import numba

log = logging.getLogger(__name__)

#: Particles (all phases) below which an automatic run starts on one thread, by dimension: what a
#: run too short for a trial keeps (benchmarks/results/threads.md: two threads against one 0.35-0.58
#: in 1D up to 2,000 particles, 0.62-0.74 in 2D at 256-512, 1.14-1.26 at 1,000-2,000).
SERIAL_BELOW = {1: 4000, 2: 1000}


def first_choice(setup) -> int:
    """numerics.threads if set (at most the cores), else one thread below
    SERIAL_BELOW particles and all cores from there (the tuner's start)."""
    pool = numba.config.NUMBA_NUM_THREADS
    if setup.threads > 0:
        return max(1, min(setup.threads, pool))
    n = sum(p.n for p in setup.phases.values())
    return 1 if n < SERIAL_BELOW[setup.dim] else pool


class ThreadTuner:
    """Times a run's steps on one thread and on ``pool`` threads and keeps the
    faster (:func:`numba.set_num_threads`); see the module text.

    A trial: TRIAL steps on the current count, then TRIAL on the other (the
    first step after each switch and the steps that wrote a snapshot not
    timed), the mean step time of each compared; the other count is kept
    only if at least MARGIN faster. The other count's half ends early, after
    ABORT_AFTER timed steps, if they took ABORT_RATIO times the current's.
    Trials start after WARMUP steps (the first steps load kernels and size
    buffers) and come again after RETRY steps, doubling up to RETRY_MAX
    while the choice stands, or as soon as the particle count has changed by
    more than RECOUNT from the last trial's; but never with fewer than
    MIN_REMAINING steps left (estimated from the time left and the last
    step): a short run cannot repay a trial (1D V5, 2,000 particles, 148
    steps: a trial's 12 steps on two threads cost it 9 %). Call
    :meth:`step` once per step with its wall time."""

    WARMUP = 5
    TRIAL = 12
    RETRY = 300
    RETRY_MAX = 2400
    MARGIN = 0.03
    RECOUNT = 0.25
    MIN_REMAINING = 240
    ABORT_AFTER = 3
    ABORT_RATIO = 1.5

    def __init__(self, start: int, pool: int):
        self.pool = pool
        self.current = start
        self.steps_on: Dict[int, int] = {}
        self.trials: List[dict] = []  # per trial: step, particles, {threads: mean step s}, chosen
        self._phase = "warmup"
        self._left = self.WARMUP
        self._skip = 0  # steps of a trial's half not timed (the first after a switch)
        self._times: Dict[int, List[float]] = {}
        self._order: List[int] = []
        self._retry = self.RETRY
        self._particles = 0
        numba.set_num_threads(start)

    @classmethod
    def for_run(cls, setup) -> Optional["ThreadTuner"]:
        """A tuner for an automatic run that starts on all of more than one
        core, else None. A run below SERIAL_BELOW stays on one thread: it is
        not offered more (Ctrl-C during a run on two threads can still end it
        by a segmentation fault or without marking its file, 1 in 6 at
        tests/test_results_isolation.py's Ctrl-C test with threads 2, before
        this tuner too; small runs stay clear of it)."""
        pool = numba.config.NUMBA_NUM_THREADS
        if setup.threads > 0 or pool < 2:
            return None
        start = first_choice(setup)
        return cls(start, pool) if start > 1 else None

    def step(self, seconds: float, particles: int, step: int, timed: bool = True,
             remaining: float = float("inf")) -> None:
        """One step took ``seconds`` on the current count (``timed``: False
        for a step that also wrote output; ``remaining``: the steps the run
        has left, estimated)."""
        self.steps_on[self.current] = self.steps_on.get(self.current, 0) + 1
        self._left -= 1
        if self._phase == "trial":
            if timed and self._skip == 0:
                self._times[self.current].append(seconds)
            self._skip = max(0, self._skip - 1)
            if self._left <= 0 or self._hopeless():
                self._next_in_trial(particles, step)
            return
        changed = self._particles and abs(particles - self._particles) > self.RECOUNT * self._particles
        if (self._left <= 0 or changed) and remaining >= self.MIN_REMAINING:
            self._start_trial(particles, changed)

    def _hopeless(self) -> bool:
        """In the other count's half: its first timed steps already far slower."""
        first, other = self._order
        if self.current != other or len(self._times[other]) < self.ABORT_AFTER or not self._times[first]:
            return False
        return _mean(self._times[other]) >= self.ABORT_RATIO * _mean(self._times[first])

    def _start_trial(self, particles: int, changed: bool) -> None:
        if changed:
            self._retry = self.RETRY
        self._phase, self._particles = "trial", particles
        other = 1 if self.current != 1 else self.pool
        self._order = [self.current, other]
        self._times = {self.current: [], other: []}
        self._left, self._skip = self.TRIAL, 0

    def _next_in_trial(self, particles: int, step: int) -> None:
        if self.current == self._order[0]:  # the second half: the other count
            self.current = self._order[1]
            numba.set_num_threads(self.current)
            self._left, self._skip = self.TRIAL, 1
            return
        means = {k: _mean(v) for k, v in self._times.items()}
        first, other = self._order
        best = other if means[other] < (1.0 - self.MARGIN) * means[first] else first
        self._retry = self.RETRY if best != first else min(2 * self._retry, self.RETRY_MAX)
        self.trials.append({"step": step, "particles": particles,
                            "step_s": {str(k): round(v, 6) for k, v in means.items()}, "threads": best})
        log.debug("threads: %s per step at %d particles; %d kept", means, particles, best)
        if best != self.current:
            self.current = best
            numba.set_num_threads(best)
        self._phase, self._left = "run", self._retry

    def as_dict(self) -> dict:
        """{steps on each thread count, the trials} for RunStats."""
        return {"steps_on": {str(k): v for k, v in sorted(self.steps_on.items())}, "trials": list(self.trials)}


def _mean(times: List[float]) -> float:
    """Mean step time (s); +inf for no timed step (never the faster)."""
    return sum(times) / len(times) if times else float("inf")
