"""Run a case given as a Python mapping and keep its snapshots in memory
(for tests and benchmarks; the command line goes through ``api.run_case``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List

from ..config.schema import Case
from ..run_loop import run
from ..records import MonitorRow, RunStats, Snapshot
from ..setup import lower


@dataclass
class MemoryRun:
    stats: RunStats
    snapshots: List[Snapshot] = field(default_factory=list)
    monitor: List[MonitorRow] = field(default_factory=list)

    @property
    def last(self) -> Snapshot:
        return self.snapshots[-1]


class _Keep:
    def __init__(self, out: MemoryRun):
        self.out = out

    def on_snapshot(self, snap):
        self.out.snapshots.append(snap)

    def on_monitor(self, row):
        self.out.monitor.append(row)


def run_dict(case: dict, base_dir=".", observers=()) -> MemoryRun:
    """Validate ``case`` (the YAML structure as a dict), run it, return everything."""
    return run_case(Case.model_validate(case), base_dir, observers)


def run_case(case: Case, base_dir=".", observers=()) -> MemoryRun:
    """Run a validated case (e.g. ``load_case(path, overrides).case``) in memory;
    ``base_dir`` resolves the files a DTM case names."""
    out = MemoryRun(stats=RunStats())
    out.stats = run(lower(case, base_dir), [_Keep(out), *observers])
    return out


def run_file(path, overrides=()) -> MemoryRun:
    """Load a case file with ``--set``-style overrides and run it in memory."""
    from ..config.loader import load_case

    loaded = load_case(path, list(overrides))
    return run_case(loaded.case, loaded.directory)
