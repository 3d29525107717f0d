"""A terminal progress bar for a running simulation (an engine observer).

    with ProgressDisplay() as progress:
        run_loop.run(setup, observers=[progress])

It shows simulated time / end time, the time step, the number of particles,
steps per second and particle updates per second, redrawn at most four times
a second. When stdout is not a terminal (a batch job, a pipe) or when
``enabled=False`` it prints nothing and each call costs one comparison.
"""

from __future__ import annotations

import math
import sys
import time as _time
from typing import Optional

#: Seconds between two redraws.
REFRESH_INTERVAL = 0.25


class ProgressDisplay:
    """Observer drawing a rich progress bar of simulated time.

    ``enabled``: draw at all (also requires a terminal unless ``console`` is
    given, then ``console.is_terminal`` decides). ``label``: text before the
    bar. Use as a context manager; ``on_progress`` outside of it is ignored."""

    def __init__(self, enabled: bool = True, *, label: str = "simulating",
                 console=None, refresh_interval: float = REFRESH_INTERVAL):
        if console is not None:
            self.enabled = bool(enabled) and bool(console.is_terminal)
        else:
            self.enabled = bool(enabled) and _isatty(sys.stdout)
        self.label = label
        self.refresh_interval = float(refresh_interval)
        self._console = console
        self._progress = None
        self._task = None
        self._next = math.inf  # next redraw (monotonic s); inf = never
        self._last: Optional[tuple] = None  # (time, end, dt, step, particles) last drawn or seen
        self._rate_ref: Optional[tuple] = None  # (wall s, step) at the previous redraw
        self._steps_per_s = 0.0
        if not self.enabled:
            self.on_progress = self._quiet  # no cost at all per step

    @staticmethod
    def _quiet(time, end, dt, step, particles) -> None:
        """on_progress of a disabled display."""

    # --------------------------------------------------------- context manager
    def __enter__(self) -> "ProgressDisplay":
        if self.enabled:
            self._start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def close(self) -> None:
        """Draw the last state seen and release the terminal."""
        if self._progress is None:
            return
        if self._last is not None:
            self._draw(*self._last, now=_time.monotonic())
        self._progress.stop()
        self._progress = None
        self._next = math.inf

    # --------------------------------------------------------------- observer
    def on_progress(self, time: float, end: float, dt: float, step: int, particles: int) -> None:
        """Called by the engine after each step; redraws at most every 0.25 s."""
        now = _time.monotonic()
        if now < self._next:
            self._last = (time, end, dt, step, particles)
            return
        self._next = now + self.refresh_interval
        self._last = None
        self._draw(time, end, dt, step, particles, now=now)

    def on_snapshot(self, snap) -> None:  # noqa: D401 - observer protocol
        """Snapshots are not shown."""

    def on_monitor(self, row) -> None:
        """Monitor rows are not shown."""

    # -------------------------------------------------------------- internals
    def _start(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        console = self._console or Console(file=sys.stdout)
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(bar_width=24),
            TextColumn("t {task.fields[t]}/{task.fields[end]} s  dt {task.fields[dt]} s  "
                       "{task.fields[particles]} particles  {task.fields[rate]}"),
            TimeElapsedColumn(),
            console=console,
            auto_refresh=False,
            transient=False,
        )
        self._task = self._progress.add_task(
            self.label, total=1.0, t="0", end="?", dt="-", particles="-", rate=""
        )
        self._progress.start()
        self._next = 0.0
        self._rate_ref = None

    def _draw(self, time: float, end: float, dt: float, step: int, particles: int, now: float) -> None:
        if self._progress is None:
            return
        if self._rate_ref is not None and now > self._rate_ref[0]:
            self._steps_per_s = (step - self._rate_ref[1]) / (now - self._rate_ref[0])
        self._rate_ref = (now, step)
        rate = ""
        if self._steps_per_s > 0:
            rate = (f"{self._steps_per_s:,.0f} steps/s  "
                    f"{self._steps_per_s * particles:.2e} particle updates/s")
        total = end if end and end > 0 else 1.0
        self._progress.update(
            self._task,
            total=total,
            completed=min(max(time, 0.0), total),
            t=f"{time:.4g}",
            end=f"{end:g}",
            dt=f"{dt:.2e}",
            particles=f"{particles:,d}",
            rate=rate,
        )
        self._progress.refresh()


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
