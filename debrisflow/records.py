"""Plain records passed between the engine, the writers and the reports.

The engine produces them; ``io`` writes them; ``postprocess`` reads them back.
Only numpy arrays, floats, ints and strings: no pydantic objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Optional, Protocol

import numpy as np

PHASES = ("solid", "fluid")

#: Per-phase particle fields of a snapshot (name -> (unit, meaning)); all arrays
#: have N rows, vectors are N x d in map coordinates.
SNAPSHOT_FIELDS = {
    "position": ("m", "particle position, map coordinates (N x d)"),
    "velocity": ("m/s", "depth-averaged velocity of the phase (N x d)"),
    "height": ("m", "that phase's height h_a at the particle"),
    "flow_depth": ("m", "total flow depth h = h_s + h_w at the particle"),
    "porosity": ("-", "porosity n = h_w / h at the particle"),
    "volume": ("m^3 (2D) or m^2 (1D)", "the particle's constant volume V_I of that phase"),
    "smoothing_length": ("m", "SPH smoothing length l_I (kernel support 2 l_I)"),
}


@dataclass
class Snapshot:
    """State at one time. ``phases`` maps 'solid'/'fluid' (present ones only)
    to a dict of the :data:`SNAPSHOT_FIELDS` arrays."""

    time: float
    phases: Dict[str, Dict[str, np.ndarray]]


@dataclass
class MonitorRow:
    """One row of the time series written every monitor interval.

    ``phases[name]`` holds floats: 'front' (m, the leading height contour along the
    runout direction), 'rear' (m, the trailing one), 'max_speed' (m/s),
    'volume' (m^3 or m^2), 'kinetic_energy' (J, or J/m in 1D), 'asleep' (particles
    asleep, numerics.sleeping)."""

    time: float
    dt: float
    step: int
    kinetic_energy: float
    phases: Dict[str, Dict[str, float]]


@dataclass
class RunStats:
    """Statistics of a run, written to the HDF5 root and the report."""

    status: str = "running"  # complete | stopped_at_rest | left_dtm | interrupted | failed | running
    message: str = ""
    end_time: float = 0.0
    steps: int = 0
    dt_min: float = float("inf")
    dt_max: float = 0.0
    wall_time: float = 0.0
    particles: Dict[str, int] = field(default_factory=dict)
    removed: Dict[str, int] = field(default_factory=dict)  # particles that left the DTM / reached NODATA
    removed_volume: Dict[str, float] = field(default_factory=dict)  # their volume (m^3)
    eroded_volume: Dict[str, float] = field(default_factory=dict)  # bed entrained into each phase (m^3)
    splits: Dict[str, int] = field(default_factory=dict)  # particles split in two (2D stretched fronts)
    stage_times: Dict[str, float] = field(default_factory=dict)  # wall time per stage of the loop (s)
    threads: dict = field(default_factory=dict)  # Numba threads: steps on each count, the automatic choice's trials
    particle_steps: int = 0  # particles times steps, all phases
    asleep_particle_steps: int = 0  # of which skipped asleep (numerics.sleeping)
    woken: int = 0  # sleepers woken by motion near them
    energy: Optional[dict] = None  # on a terrain: the largest excess over the start heads, travel angles (energy_line.py)
    outputs: Dict[str, object] = field(default_factory=dict, repr=False)  # e.g. "rasters": the accumulator (not serialised)

    def as_dict(self) -> dict:
        return {
            "status": self.status,
            "message": self.message,
            "end_time": self.end_time,
            "steps": self.steps,
            "dt_min": self.dt_min if np.isfinite(self.dt_min) else None,
            "dt_max": self.dt_max,
            "wall_time": self.wall_time,
            "particles": dict(self.particles),
            "removed": dict(self.removed),
            "removed_volume": dict(self.removed_volume),
            "eroded_volume": dict(self.eroded_volume),
            "splits": dict(self.splits),
            "stage_times": dict(self.stage_times),
            "threads": dict(self.threads),
            "particle_steps": self.particle_steps,
            "asleep_particle_steps": self.asleep_particle_steps,
            "woken": self.woken,
            "energy": self.energy,
        }


class Observer(Protocol):
    """What the engine calls while it runs (all optional in practice)."""

    def on_snapshot(self, snap: Snapshot) -> None: ...

    def on_monitor(self, row: MonitorRow) -> None: ...

    def on_progress(self, time: float, end: float, dt: float, step: int, particles: int) -> None: ...


def caused_by_ctrl_c(exc: BaseException) -> bool:
    """True if ``exc`` is, or was raised because of, a KeyboardInterrupt.
    A Ctrl-C that lands while Numba unpickles a compiled function's globals
    (the first calls of a process) comes out as a SystemError ("returned a
    result with an exception set") chained to the KeyboardInterrupt: it is
    still the user's interrupt, not a failure of the run."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False
