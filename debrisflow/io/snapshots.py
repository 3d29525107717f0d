"""The HDF5 snapshot file ``snapshots.h5``: writer (used during a run).

Layout (format_version 1; full description in ``docs/output_format.md``)::

    /                       root attrs: status, format_version, created, finished,
                            run_stats (JSON), status_message, + the caller's attrs
    /snapshots/000000       attr time (s); one subgroup per present phase
    /snapshots/000000/solid datasets of records.SNAPSHOT_FIELDS (float64,
    /snapshots/000000/fluid attrs units, description)
    /timeseries/time, dt, step, kinetic_energy     one row per monitor interval
    /timeseries/<phase>/<key>                      front, rear, max_speed, ...

Crash safety: the writer works on ``<stem>.partial.h5`` next to the final path
and only an explicit :meth:`SnapshotWriter.finish` with a successful status
renames it (``os.replace``, atomic) onto the final path. A failed, interrupted
or killed run therefore never destroys an earlier complete result; its partial
file says ``status`` = failed / interrupted (or still 'running' after a hard
kill), which readers (:mod:`debrisflow.io.results`) report as incomplete.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Dict, List, Optional

import h5py
import numpy as np

from debrisflow.io.layout import (
    EXTRA_SNAPSHOT_FIELDS,
    FAILURE,
    FORMAT_VERSION,
    SUCCESS,
    TIMESERIES_FIELDS,
    TIMESERIES_PHASE_FIELDS,
    json_text,
    partial_path,
)
from debrisflow.records import PHASES, SNAPSHOT_FIELDS, MonitorRow, RunStats, Snapshot

#: Arrays with more elements than this are chunked and compressed (gzip 1).
COMPRESS_ABOVE = 4096
#: Monitor rows are flushed to the file at the latest after this many.
MAX_BUFFERED_ROWS = 1000
#: Bytes a snapshot takes in the file beyond its arrays' (groups, attributes), and the
#: free space kept beyond the next write by default, so the file can always be closed
#: with its status (HDF5 cannot close a file cleanly once a write has failed).
SNAPSHOT_OVERHEAD = 64 * 1024
DEFAULT_RESERVE = 1 << 20


#: Snapshot files whose writing failed inside HDF5. HDF5 cannot close such a file (it
#: may crash the process when it tries, at exit at the latest): the command line ends
#: the process without that clean-up when this is not empty (debrisflow/cli.py).
BROKEN_FILES: set = set()


class OutputWriteError(OSError):
    """The snapshot file cannot be written (no space, a file-size limit, the
    directory gone, an I/O error); the message names the path and the cause."""


def check_room(path: Path, need: int, reserve: int) -> None:
    """Raise :class:`OutputWriteError` unless ``need`` more bytes can be written
    to the file ``path`` while ``reserve`` bytes stay free on its filesystem and
    within the process's file-size limit (``ulimit -f``)."""
    if not path.exists():
        raise OutputWriteError(errno.ENOENT, f"cannot write {path}: it is gone (the output directory was "
                               "deleted or moved while the run was going)")
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        free = None
    if free is not None and free < need + reserve:
        raise OutputWriteError(errno.ENOSPC, f"cannot write {path}: no space left on its filesystem: the next "
                               f"write needs {_mb(need)} and {_mb(reserve)} are kept for closing the file and "
                               f"writing the report and rasters, {_mb(free)} are free")
    limit = _file_size_limit()
    if limit is not None:  # per file: only the closing of this one needs keeping
        size = path.stat().st_size
        if size + need + DEFAULT_RESERVE > limit:
            raise OutputWriteError(errno.EFBIG, f"cannot write {path}: the file-size limit (ulimit -f) of "
                                   f"{_mb(limit)} would be exceeded: the file holds {_mb(size)}, the next write "
                                   f"needs {_mb(need)}, {_mb(DEFAULT_RESERVE)} are kept for closing it")


def _silence_hdf5_clean_up(filename: str) -> None:
    """Drop the 'Exception ignored' reports of h5py objects of ``filename``
    that cannot be released after a failed write (one per object, each a
    traceback; the run's own message says what happened)."""
    hook = sys.unraisablehook

    def quiet(unraisable):
        if not (isinstance(unraisable.exc_value, RuntimeError) and filename in str(unraisable.exc_value)):
            hook(unraisable)
    sys.unraisablehook = quiet


def _cause(exc: BaseException) -> str:
    """The system's words for a failed write: strerror, or the errno message HDF5 puts in its text."""
    if isinstance(exc, OSError) and exc.errno and exc.strerror:
        return exc.strerror
    text = str(exc)
    match = re.search(r"error message = '([^']+)'", text)
    if match:
        return match.group(1)
    return f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"


def _file_size_limit() -> Optional[int]:
    try:
        import resource
    except ImportError:  # not on POSIX
        return None
    soft, _ = resource.getrlimit(resource.RLIMIT_FSIZE)
    return None if soft == resource.RLIM_INFINITY else int(soft)


def _mb(n: float) -> str:
    return f"{n / 1e6:.3g} MB"


def now_iso() -> str:
    """Current UTC time, ISO 8601 to the second."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _attr_value(value):
    """An HDF5-storable form of a root attribute: str, numbers and bools as
    they are, numeric lists/arrays as arrays, dicts and other lists as JSON
    text, anything else (paths, ...) as its str()."""
    if isinstance(value, (str, bool, int, float, np.generic)):
        return value
    if isinstance(value, dict):
        return json_text(value, sort_keys=True)
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value)
        return arr if arr.dtype.kind in "biuf" else json_text(list(value))
    return str(value)


class SnapshotWriter:
    """Writes snapshots and the monitor time series of one run.

    ``path`` is the final file (normally ``<output>/snapshots.h5``); writing
    goes to :func:`partial_path` of it, which is created (overwriting a stale
    partial file) at construction. ``root_attrs`` (str, numbers, bools, lists;
    dicts are stored as JSON text, None values are skipped) go to the root.

    Use as a context manager: leaving the block with an exception calls
    :meth:`abort` ('interrupted' for KeyboardInterrupt, else 'failed'); leaving it
    normally without :meth:`finish` aborts with 'failed' too. The writer can be
    passed as an engine observer (:meth:`on_snapshot`, :meth:`on_monitor`)."""

    def __init__(self, path: os.PathLike | str, root_attrs: Optional[dict] = None,
                 reserve: int = DEFAULT_RESERVE):
        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.reserve = int(reserve)
        self._broken: Optional[str] = None  # why the file can no longer be written
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rows: List[MonitorRow] = []
        self._rows_written = 0
        self._count = 0
        self._closed = False
        self._file = _create_partial(self.partial)
        try:
            attrs = self._file.attrs
            for key, value in (root_attrs or {}).items():
                if value is not None:
                    attrs[key] = _attr_value(value)
            attrs["status"] = "running"
            attrs["status_message"] = ""
            attrs["format_version"] = FORMAT_VERSION
            attrs["created"] = now_iso()
            self._snaps = self._file.create_group("snapshots")
            self._ts = self._file.create_group("timeseries")
            self._file.flush()
        except BaseException:
            self._close()
            raise

    # ------------------------------------------------------------ context
    def __enter__(self) -> "SnapshotWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if self._closed:
            return False
        if exc_type is None:
            stats = RunStats(status="failed", message="the writer was closed before finish()")
        elif issubclass(exc_type, KeyboardInterrupt):
            stats = RunStats(status="interrupted", message="interrupted by the user (Ctrl-C)")
        else:
            stats = RunStats(status="failed", message=f"{exc_type.__name__}: {exc}")
        try:
            self.abort(stats)
        except Exception:  # never mask the original exception
            pass
        return False

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def count(self) -> int:
        """Number of snapshots written so far."""
        return self._count

    # ------------------------------------------------------------ writing
    def write_snapshot(self, snap: Snapshot) -> None:
        """Append ``snap`` as /snapshots/NNNNNN, flush buffered rows and the file.

        Every array of a phase must have the same number of rows N; the fields
        of :data:`~debrisflow.records.SNAPSHOT_FIELDS` and
        :data:`~debrisflow.io.layout.EXTRA_SNAPSHOT_FIELDS` get their units;
        other extra arrays are written after them, with empty units."""
        self._check_open()
        phases = {}
        for phase, fields in snap.phases.items():
            if phase not in PHASES:
                raise ValueError(f"unknown phase {phase!r}; expected one of {PHASES}")
            arrays = {k: np.asarray(v, dtype=np.float64) for k, v in fields.items()}
            rows = {a.shape[0] if a.ndim else -1 for a in arrays.values()}
            if len(rows) > 1 or -1 in rows:
                shapes = {k: a.shape for k, a in arrays.items()}
                raise ValueError(f"phase {phase!r}: arrays differ in particle count: {shapes}")
            phases[phase] = arrays
        need = SNAPSHOT_OVERHEAD + sum(a.nbytes for arrays in phases.values() for a in arrays.values())
        with self._writing(need):
            group = self._snaps.create_group(f"{self._count:06d}")
            for phase in (p for p in PHASES if p in phases):
                pg = group.create_group(phase)
                arrays = phases[phase]
                pg.attrs["particles"] = next(iter(arrays.values())).shape[0] if arrays else 0
                for name in list(SNAPSHOT_FIELDS) + sorted(set(arrays) - set(SNAPSHOT_FIELDS)):
                    if name in arrays:
                        self._dataset(pg, name, arrays[name])
            group.attrs["time"] = float(snap.time)  # last: a group without it is one being written
            self._count += 1
            self._flush_rows()
            self._file.flush()

    @contextlib.contextmanager
    def _writing(self, need: int):
        """Check that ``need`` bytes fit (:func:`check_room`) before writing;
        an error while writing marks the writer broken and becomes an
        :class:`OutputWriteError` naming the file."""
        if self._broken:
            raise OutputWriteError(errno.EIO, self._broken)
        check_room(self.partial, need, self.reserve)
        try:
            yield
        except (OSError, RuntimeError) as exc:
            self._broken = f"cannot write {self.partial}: {_cause(exc)}"
            BROKEN_FILES.add(str(self.partial))
            _silence_hdf5_clean_up(str(self.partial))
            raise OutputWriteError(getattr(exc, "errno", None) or errno.EIO, self._broken) from exc

    @property
    def broken(self) -> Optional[str]:
        """Why the file could not be written (None while it can): a failed write inside HDF5."""
        return self._broken

    @staticmethod
    def _dataset(group: h5py.Group, name: str, data: np.ndarray) -> None:
        opts = {}
        if data.size > COMPRESS_ABOVE:  # with a checksum per chunk: damage is found when read, not used
            opts = dict(chunks=True, compression="gzip", compression_opts=1, shuffle=True, fletcher32=True)
        ds = group.create_dataset(name, data=data, **opts)
        unit, meaning = SNAPSHOT_FIELDS.get(name) or EXTRA_SNAPSHOT_FIELDS.get(name, ("", ""))
        ds.attrs["units"] = unit
        ds.attrs["description"] = meaning

    def write_monitor(self, row: MonitorRow) -> None:
        """Buffer one time-series row; rows reach the file at each snapshot,
        every :data:`MAX_BUFFERED_ROWS` rows, and at finish/abort."""
        self._check_open()
        self._rows.append(row)
        if len(self._rows) >= MAX_BUFFERED_ROWS:
            with self._writing(SNAPSHOT_OVERHEAD):
                self._flush_rows()
                self._file.flush()

    # Observer protocol (debrisflow.records.Observer)
    def on_snapshot(self, snap: Snapshot) -> None:
        self.write_snapshot(snap)

    def on_monitor(self, row: MonitorRow) -> None:
        self.write_monitor(row)

    def on_progress(self, *args, **kwargs) -> None:  # progress is not recorded
        pass

    def _flush_rows(self) -> None:
        if not self._rows:
            return
        rows, self._rows = self._rows, []
        n0, n = self._rows_written, len(rows)
        columns: Dict[str, np.ndarray] = {
            "time": np.array([r.time for r in rows], dtype=np.float64),
            "dt": np.array([r.dt for r in rows], dtype=np.float64),
            "step": np.array([r.step for r in rows], dtype=np.int64),
            "kinetic_energy": np.array([r.kinetic_energy for r in rows], dtype=np.float64),
        }
        for name, col in columns.items():
            self._append(self._ts, name, col, n0, TIMESERIES_FIELDS[name])
        phase_keys = {p: set() for p in PHASES}
        for r in rows:
            for p, values in r.phases.items():
                if p not in phase_keys:
                    raise ValueError(f"unknown phase {p!r} in monitor row")
                phase_keys[p].update(values)
        for p in PHASES:
            pg = self._ts.get(p)
            keys = phase_keys[p] | (set(pg.keys()) if pg is not None else set())
            if not keys:
                continue
            pg = pg if pg is not None else self._ts.create_group(p)
            for key in sorted(keys):
                col = np.array([r.phases.get(p, {}).get(key, np.nan) for r in rows], dtype=np.float64)
                self._append(pg, key, col, n0, TIMESERIES_PHASE_FIELDS.get(key, ("", "")))
        self._rows_written = n0 + n

    @staticmethod
    def _append(group: h5py.Group, name: str, col: np.ndarray, n0: int, doc) -> None:
        """Append ``col`` at row n0 of the resizable dataset ``name`` (created,
        NaN-padded for earlier rows, when the key first appears)."""
        ds = group.get(name)
        if ds is None:
            ds = group.create_dataset(name, shape=(n0,), maxshape=(None,), chunks=(1024,), dtype=col.dtype)
            if n0:
                ds[:] = np.nan if col.dtype.kind == "f" else 0
            ds.attrs["units"], ds.attrs["description"] = doc
        ds.resize((n0 + col.size,))
        ds[n0:] = col

    # ------------------------------------------------------------ ending
    def finish(self, stats: RunStats) -> Path:
        """End a run. With ``stats.status`` in layout.SUCCESS: write
        the remaining rows, ``status``, ``run_stats`` and ``finished``, close, and
        atomically rename the partial file onto :attr:`path`; returns that path.
        Any other status is handed to :meth:`abort` (returns the partial path)."""
        if stats.status not in SUCCESS:
            return self.abort(stats)
        self._check_open()
        try:
            self._flush_rows()
            self._set_status(stats.status, stats.message, stats)
        finally:
            self._close()
        _fsync(self.partial)
        os.replace(self.partial, self.path)
        return self.path

    def abort(self, stats: Optional[RunStats] = None) -> Path:
        """End a failed or interrupted run: write the remaining rows,
        ``status`` ('interrupted' or 'failed'; any other status becomes 'failed'),
        ``status_message`` and ``run_stats``, and close. The partial file stays
        where it is and the final :attr:`path` (an earlier result) is untouched.
        Returns the partial path. A second call does nothing."""
        if self._closed:
            return self.partial
        stats = stats or RunStats(status="failed", message="aborted")
        status = stats.status if stats.status in FAILURE else "failed"
        if self._broken:  # HDF5 cannot write or close a file after a failed write (it may crash): leave it
            self._closed = True
            return self.partial
        try:
            try:
                self._flush_rows()
            finally:
                self._set_status(status, stats.message, stats)
        finally:
            self._close()
        return self.partial

    def _set_status(self, status: str, message: str, stats: RunStats) -> None:
        attrs = self._file.attrs
        attrs["status"] = status
        attrs["status_message"] = message or ""
        attrs["run_stats"] = json_text(stats.as_dict(), sort_keys=True)
        attrs["finished"] = now_iso()
        self._file.flush()

    def _close(self) -> None:
        if not self._closed:
            self._closed = True
            self._file.close()

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"snapshot writer for {self.path} is already closed")


class OutputBusyError(RuntimeError):
    """Another process is writing the same partial file (a concurrent run on
    the same output directory)."""


def check_not_busy(partial: Path) -> None:
    """Raise :class:`OutputBusyError` when another run holds ``partial`` open
    for writing (HDF5's file lock); an unreadable leftover is not busy."""
    if not partial.exists():
        return
    try:
        with h5py.File(partial, "r"):  # takes a shared lock: fails if a writer holds it
            pass
    except BlockingIOError as exc:
        raise OutputBusyError(
            f"{partial} is being written by another run; use another output directory "
            "or wait for that run to end"
        ) from exc
    except OSError:
        pass  # unreadable leftover (killed while writing)


def _create_partial(partial: Path) -> h5py.File:
    """Create ``partial`` anew, refusing when another run holds it open.

    A leftover of a failed or killed run is replaced. The check matters:
    opening with mode 'w' truncates a file before HDF5 notices its lock."""
    check_not_busy(partial)
    partial.unlink(missing_ok=True)
    return h5py.File(partial, "w-")


def _fsync(path: Path) -> None:
    """Push a closed file's data to disk before it is renamed (best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# The reader lives in debrisflow.io.results; re-exported here so that the whole
# file interface is importable from this module.
from debrisflow.io.results import Results, SnapshotReader, open_results  # noqa: E402, F401
