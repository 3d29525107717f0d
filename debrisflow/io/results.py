"""Reading a run's results back: :func:`open_results` and :class:`SnapshotReader`.

``open_results(output_dir)`` picks the file that holds the *latest* run of an
output directory: ``incomplete/snapshots.partial.h5`` when it exists and is
newer than ``snapshots.h5`` (a run that failed, was interrupted or killed, or
is still going), else ``snapshots.h5``. Such results are flagged ``complete == False``;
pass ``prefer="complete"`` to read the earlier complete file instead.

The reader keeps no file open between calls (each access opens the file
read-only, without HDF5 file locking, so it can peek at a running writer's file
and never blocks the next run from replacing it).
"""

from __future__ import annotations

import json
import os
import warnings
from functools import cached_property
from pathlib import Path
from typing import Dict, List, Optional

import h5py
import numpy as np
import yaml

from debrisflow.io.layout import FORMAT_VERSION, PARTIAL_FILE, SNAPSHOTS_FILE, SUCCESS
from debrisflow.records import PHASES, Snapshot

__all__ = ["SnapshotReader", "Results", "open_results"]


def _py(value):
    """Plain Python form of an HDF5 attribute value."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, str):  # h5py keeps undecodable (damaged) bytes as surrogates
        return value.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        return [_py(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _hdf5_reason(exc: BaseException) -> str:
    """The useful part of an h5py error: 'Unable to synchronously open file (truncated file: ...)' -> the parenthesis."""
    text = str(exc)
    start, end = text.find("("), text.rfind(")")
    return text[start + 1:end] if 0 <= start < end else text


def _open(path: Path) -> h5py.File:
    """Open read-only without taking a file lock, so that a file a running
    writer (another process) holds can be read too. In the writer's own
    process HDF5 refuses mismatched locking flags: then open normally."""
    try:
        return h5py.File(path, "r", locking=False)
    except (TypeError, OSError):  # old h5py (no keyword) or the same process
        return h5py.File(path, "r")


class SnapshotReader:
    """The contents of one snapshot file (see ``docs/output_format.md``).

    Attributes: ``path``; ``attrs`` (dict of root attributes); ``status`` and
    ``status_message``; ``complete`` (True only for status complete or
    stopped_at_rest); ``times`` (s, one per snapshot); ``phases`` (present
    phases, in records.PHASES order); ``superseded`` (the older complete file
    when this is a newer partial one, else None)."""

    def __init__(self, path: os.PathLike | str, superseded: Optional[Path] = None):
        self.path = Path(path)
        self.superseded = superseded
        self._series: Optional[dict] = None
        try:
            f = _open(self.path)
        except OSError as exc:
            raise OSError(f"{self.path} cannot be read as HDF5 ({_hdf5_reason(exc)}): the file is damaged or "
                          "truncated, or it is not a results file") from None
        try:
            with f:
                self._read_layout(f)
        except OSError:
            raise
        except (KeyError, RuntimeError, ValueError, TypeError) as exc:  # damaged metadata inside the file
            raise OSError(f"{self.path} is damaged: its layout cannot be read ({type(exc).__name__}: {exc})") from None
        version = self.attrs.get("format_version")
        if isinstance(version, int) and version > FORMAT_VERSION:
            warnings.warn(
                f"{self.path} has format_version {version}, newer than this reader "
                f"({FORMAT_VERSION}); some content may be ignored",
                stacklevel=2,
            )

    def _read_layout(self, f) -> None:
        """Root attributes, the complete snapshot groups and the phases present."""
        self.attrs: Dict[str, object] = {k: _py(v) for k, v in f.attrs.items()}
        snaps = f.get("snapshots")
        if "status" not in self.attrs and "format_version" not in self.attrs:
            raise OSError(f"{self.path} is an HDF5 file but not debrisflow results: it has neither a "
                          "'status' nor a 'format_version' attribute (docs/output_format.md)")
        # a group without 'time' is one a running writer is creating right now
        names = sorted(snaps.keys()) if snaps is not None else []
        self._names: List[str] = [n for n in names if "time" in snaps[n].attrs]
        self.times = np.array([float(snaps[n].attrs["time"]) for n in self._names], dtype=float)
        present = set()
        for n in self._names:
            present.update(snaps[n].keys())
        self.phases: List[str] = [p for p in PHASES if p in present]

    # ------------------------------------------------------------ status
    @property
    def status(self) -> str:
        """Root attribute ``status``: complete, stopped_at_rest, interrupted,
        failed, or running (never finished: killed, or still being written)."""
        return str(self.attrs.get("status", "unknown"))

    @property
    def status_message(self) -> str:
        return str(self.attrs.get("status_message", ""))

    @property
    def complete(self) -> bool:
        return self.status in SUCCESS

    def describe_status(self) -> str:
        """One line on the completeness of these results, for logs and reports."""
        if self.complete:
            return f"complete results (status '{self.status}') in {self.path}"
        why = {
            "running": "the run never finished (it was killed, or it is still running)",
            "interrupted": "the run was interrupted",
            "failed": "the run failed",
        }.get(self.status, f"unknown status '{self.status}'")
        line = f"INCOMPLETE results in {self.path}: {why}"
        if self.status_message:
            line += f" ({self.status_message})"
        if self.times.size:
            line += f"; last snapshot at t = {self.times[-1]:g} s"
        if self.superseded is not None:
            line += f"; an earlier complete result exists in {self.superseded}"
        return line

    # ------------------------------------------------------------ metadata
    @property
    def dimension(self) -> Optional[int]:
        d = self.attrs.get("dimension", self.case.get("dimension"))
        return int(d) if d is not None else None

    @property
    def stats(self) -> Optional[dict]:
        """Run statistics (RunStats.as_dict()) from ``run_stats``, or None."""
        text = self.attrs.get("run_stats")
        if not text:
            return None
        try:
            return json.loads(text)
        except (TypeError, ValueError):
            return None

    @cached_property
    def case(self) -> dict:
        """The validated case (root attr ``case_yaml``) as a dict; {} if absent."""
        text = self.attrs.get("case_yaml")
        if not text:
            return {}
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError:
            return {}
        return data if isinstance(data, dict) else {}

    def density(self, phase: str) -> Optional[float]:
        """Density of ``phase`` (kg/m^3) from the root attrs, else the case."""
        value = self.attrs.get(f"{phase}_density")
        if value is None:
            value = ((self.case.get("phases") or {}).get(phase) or {}).get("density")
        return float(value) if value is not None else None

    # ------------------------------------------------------------ data
    def __len__(self) -> int:
        return len(self._names)

    def snapshot(self, i: int) -> Snapshot:
        """Snapshot ``i`` (negative counts from the end) with all stored arrays."""
        n = len(self._names)
        if not -n <= i < n:
            raise IndexError(f"snapshot {i} out of range: {self.path} holds {n}")
        name = self._names[i]
        with _open(self.path) as f:
            group = f["snapshots"][name]
            phases = {
                p: {k: group[p][k][()] for k in group[p].keys()}
                for p in PHASES
                if p in group
            }
            return Snapshot(time=float(group.attrs["time"]), phases=phases)

    def timeseries(self) -> dict:
        """The monitor time series: arrays 'time' (s), 'dt' (s), 'step',
        'kinetic_energy', and per present phase a dict of arrays ('front',
        'rear', 'max_speed', 'volume', 'kinetic_energy', ...). {} if none.
        The arrays are cached: do not modify them in place."""
        if self._series is None:
            series: dict = {}
            with _open(self.path) as f:
                ts = f.get("timeseries")
                if ts is not None:
                    for key, item in ts.items():
                        if isinstance(item, h5py.Dataset):
                            series[key] = item[()]
                        else:
                            series[key] = {k: d[()] for k, d in item.items()}
            self._series = series if series.get("time") is not None else {}
        return self._series

    def __repr__(self) -> str:
        return f"<SnapshotReader {self.path} status={self.status!r} snapshots={len(self)}>"


#: What :func:`open_results` returns (the same class).
Results = SnapshotReader


def open_results(output_dir: os.PathLike | str, prefer: str = "latest") -> Results:
    """Open the results in ``output_dir`` (or a snapshot file given directly).

    An output directory holds its last complete run's ``snapshots.h5`` and, in
    ``incomplete/``, the ``snapshots.partial.h5`` of a run that has not ended
    well (debrisflow/io/run_dir.py; a ``snapshots.partial.h5`` beside
    ``snapshots.h5`` is the layout of earlier versions). ``prefer="latest"``
    (default): the partial file if it is newer than the complete one or the
    only one, flagged incomplete. ``prefer="complete"``: the complete
    ``snapshots.h5`` whenever it exists. Raises FileNotFoundError when there
    is no snapshot file, OSError when the chosen one is unreadable."""
    from debrisflow.io.run_dir import INCOMPLETE_DIR

    if prefer not in ("latest", "complete"):
        raise ValueError(f"prefer must be 'latest' or 'complete', got {prefer!r}")
    target = Path(output_dir)
    if target.is_file():
        return SnapshotReader(target)
    full = target / SNAPSHOTS_FILE
    partials = [p for p in (target / INCOMPLETE_DIR / PARTIAL_FILE, target / PARTIAL_FILE) if p.is_file()]
    has_full = full.is_file()
    if not (has_full or partials):
        raise FileNotFoundError(f"no {SNAPSHOTS_FILE} or {INCOMPLETE_DIR}/{PARTIAL_FILE} in {target}")
    partial = max(partials, key=lambda p: p.stat().st_mtime_ns) if partials else None
    use_partial = partial is not None and not (
        has_full and (prefer == "complete" or full.stat().st_mtime_ns > partial.stat().st_mtime_ns)
    )
    if not use_partial:
        return SnapshotReader(full)
    try:
        return SnapshotReader(partial, superseded=full if has_full else None)
    except OSError as exc:
        hint = f"; open_results(..., prefer='complete') reads the earlier {full}" if has_full else ""
        raise OSError(f"the latest (unfinished) run's {partial} is unreadable: {exc}{hint}") from exc
