"""Where debrisflow's messages go: the terminal (the command line's choice of
level), the run's own ``run.log``, and plain progress lines for runs nobody
watches.

All messages go through the ``debrisflow`` logger. :func:`configure` (called
by the command line) shows warnings and above on standard error, or every
message from ``--log-level`` / ``--verbose`` down, plus the progress lines
of :class:`ProgressLog` when standard error is not a terminal (a batch job's
log, CI). :class:`RunLog` writes every message of a run, from INFO up, with
times, into the run's ``run.log``. A program using :mod:`debrisflow.api`
configures logging as it likes (the records propagate to the root logger).
"""

from __future__ import annotations

import logging
import sys
import time as _time
from pathlib import Path
from typing import Optional

LOGGER = "debrisflow"
#: The logger of the progress lines (INFO).
PROGRESS = "debrisflow.progress"
#: Wall seconds between two progress lines.
PROGRESS_INTERVAL = 30.0
LEVELS = ("debug", "info", "warning", "error")


class _CurrentStderr(logging.StreamHandler):
    """A handler writing to whatever ``sys.stderr`` is when a record comes (a test runner swaps it)."""

    def __init__(self):
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


class _Terminal(logging.Formatter):
    def format(self, record):
        text = record.getMessage()
        if record.levelno >= logging.WARNING:
            return f"{record.levelname.lower()}: {text}"
        return text


def configure(level: str = "warning", progress_lines: bool = False) -> None:
    """Show the ``debrisflow`` messages of ``level`` and above on standard
    error (one handler, replaced on a second call); with ``progress_lines``
    the INFO progress lines too."""
    logger = logging.getLogger(LOGGER)
    for h in [h for h in logger.handlers if isinstance(h, _CurrentStderr)]:
        logger.removeHandler(h)
    handler = _CurrentStderr()
    handler.setFormatter(_Terminal())
    threshold = getattr(logging, level.upper())
    handler.setLevel(logging.DEBUG)
    handler.addFilter(lambda r: r.levelno >= threshold or (progress_lines and r.name == PROGRESS))
    logger.addHandler(handler)
    logger.setLevel(min(threshold, logging.INFO))


class RunLog:
    """Every ``debrisflow`` message from INFO up also goes, with its time and
    level, to the file ``path`` between :meth:`open` (an OSError if the file
    cannot be created) and :meth:`close`. The file may be renamed meanwhile
    (its records follow it)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._handler: Optional[logging.Handler] = None
        self._previous_level = logging.NOTSET

    def open(self) -> "RunLog":
        logger = logging.getLogger(LOGGER)
        handler = logging.FileHandler(self.path, encoding="utf-8")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%Y-%m-%dT%H:%M:%S"))
        handler.setLevel(logging.INFO)
        self._previous_level = logger.level
        if logger.getEffectiveLevel() > logging.INFO:
            logger.setLevel(logging.INFO)
        logger.addHandler(handler)
        self._handler = handler
        return self

    def close(self) -> None:
        if self._handler is None:
            return
        logger = logging.getLogger(LOGGER)
        logger.removeHandler(self._handler)
        self._handler.close()
        self._handler = None
        logger.setLevel(self._previous_level)


class ProgressLog:
    """Engine observer: a plain progress line (logger PROGRESS, INFO) every
    ``interval`` wall seconds: simulated time, share done, step, particles,
    time step, wall time so far and an estimate of the time left."""

    def __init__(self, label: str, interval: Optional[float] = None):
        self.log = logging.getLogger(PROGRESS)
        self.label = label
        self.interval = float(PROGRESS_INTERVAL if interval is None else interval)
        self.t0 = _time.monotonic()
        self.next = self.t0 + self.interval

    def on_progress(self, time: float, end: float, dt: float, step: int, particles: int) -> None:
        now = _time.monotonic()
        if now < self.next:
            return
        self.next = now + self.interval
        wall = now - self.t0
        share = time / end if end > 0 else 0.0
        left = f", about {_duration(wall * (1.0 - share) / share)} left" if share > 0.01 else ""
        self.log.info("%s: t = %.4g of %g s (%.0f %%), step %d, %d particles, dt %.2e s, %s elapsed%s",
                      self.label, time, end, 100.0 * share, step, particles, dt, _duration(wall), left)

    def on_snapshot(self, snap) -> None:
        pass

    def on_monitor(self, row) -> None:
        pass


def _duration(seconds: Optional[float]) -> str:
    s = max(0.0, float(seconds or 0.0))
    if s < 10:
        return f"{s:.1f} s"
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"
