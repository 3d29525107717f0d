"""The progress display: silent off a terminal, a bar on one."""

from __future__ import annotations

import io

from rich.console import Console

from debrisflow.progress import ProgressDisplay


def test_quiet_when_not_a_terminal(capsys):
    with ProgressDisplay() as progress:  # pytest's stdout is not a terminal
        assert not progress.enabled
        for step in range(1000):
            progress.on_progress(step * 1e-3, 1.0, 1e-3, step, 100)
        progress.on_snapshot(None)
        progress.on_monitor(None)
    assert capsys.readouterr().out == ""


def test_disabled_on_a_terminal():
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True)
    with ProgressDisplay(enabled=False, console=console) as progress:
        progress.on_progress(0.5, 1.0, 1e-3, 10, 100)
    assert buf.getvalue() == ""


def test_bar_shows_time_dt_particles_and_rates():
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=160, color_system=None)
    with ProgressDisplay(console=console, refresh_interval=0.0) as progress:
        progress.on_progress(0.25, 1.0, 2e-3, 10, 200)
        progress.on_progress(0.5, 1.0, 2e-3, 20, 200)
    text = buf.getvalue()
    assert "t 0.5/1 s" in text
    assert "dt 2.00e-03 s" in text
    assert "200 particles" in text
    assert "steps/s" in text and "particle updates/s" in text


def test_redraws_are_throttled():
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=160, color_system=None)
    with ProgressDisplay(console=console, refresh_interval=3600) as progress:
        progress.on_progress(0.1, 1.0, 1e-3, 1, 10)   # drawn
        progress.on_progress(0.2, 1.0, 1e-3, 2, 10)   # skipped
        mid = buf.getvalue()
        progress.on_progress(0.3, 1.0, 1e-3, 3, 10)   # skipped, drawn on exit
    assert "t 0.1/1 s" in mid and "t 0.2/1 s" not in mid
    assert "t 0.3/1 s" in buf.getvalue()
