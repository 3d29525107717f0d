"""One member, run where a Dask worker is: the task and what travels with it.

A member needs no filesystem shared with the client. Its task carries the
member's validated case as YAML text, the input files it names either as
paths every worker sees (checked first, by size and sha256) or as bytes
scattered once to every worker, and the threads it may use. The worker runs
it in a private temporary folder with :func:`debrisflow.api.run_case` and
returns every file of its output folder as bytes, with its status and
summary; the client writes them (:mod:`.store`). The temporary folder is
removed whatever happens.

A worker process keeps what it imported (the engine and Numba's loaded
kernels) from one member to the next.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pathlib
import shutil
import socket
import tempfile
import time
from typing import Dict, Iterator, List, Optional

from debrisflow.batch import file_fields, with_files

#: In a worker process: the ensembles (their run tokens) stopped by an interrupt of their client,
#: and how many members of each run here now.
_STOPPED: set = set()
_RUNNING: Dict[str, int] = {}

#: Files that travel with an input file of the same stem: a shapefile's parts, a raster's
#: projection, world file, header and GDAL's auxiliary file.
SIDECARS = (".shx", ".dbf", ".prj", ".cpg", ".qix", ".sbn", ".sbx", ".tfw", ".wld", ".hdr", ".aux.xml")


def input_files(case_data: dict, resolve) -> Dict[tuple, pathlib.Path]:
    """{field path: absolute path} of every input file the case names
    (``resolve`` makes a case path absolute)."""
    return {p: resolve(v) for p, v in file_fields(case_data)}


def with_parts(path: pathlib.Path) -> List[pathlib.Path]:
    """The file and the sidecar files beside it that exist (:data:`SIDECARS`:
    ``release.asc`` takes ``release.prj``, ``release.asc.aux.xml``, ...)."""
    out = [path]
    for s in SIDECARS:
        for q in (path.with_suffix(s), path.with_name(path.name + s)):
            if q != path and q.is_file() and q not in out:
                out.append(q)
    return out


def fingerprint(path: os.PathLike) -> Optional[tuple]:
    """(size, sha256) of a file, None if this machine cannot read it."""
    try:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        return os.path.getsize(path), h.hexdigest()
    except OSError:
        return None


def probe(expected: Dict[str, tuple]) -> List[str]:
    """On a worker: the paths of ``expected`` ({path: (size, sha256)}) it does
    not see as the same file."""
    return [p for p, fp in expected.items() if fingerprint(p) != tuple(fp)]


def rewrite_paths(case_data: dict, mapping: Dict[tuple, str]) -> dict:
    """The case with every input file field set by ``mapping`` ({field path: new path})."""
    return with_files(case_data, lambda path, value: mapping[path])


def run_member(payload: dict, inputs: Optional[Dict[str, bytes]] = None) -> dict:
    """Run one member (in a worker). ``payload``: ``id``, ``case_yaml`` (file
    fields as absolute paths, or names under ``inputs/``), ``threads``
    (numerics.threads, 0 = the case's own), ``attempt``, ``token`` (its run
    of the ensemble, for :func:`stop`). ``inputs``: {name: bytes} of the
    shipped input files. Never raises for a failing member: returns {status,
    message, summary, files, host, wall_s}."""
    from debrisflow import process

    token = payload.get("token", "")
    if stopped(token):  # queued when its ensemble was interrupted: not started
        return {"id": payload["id"], "status": "not_run", "message": "not started (the ensemble was interrupted)",
                "files": {}, "summary": {}, "attempt": payload.get("attempt", 1), "wall_s": 0.0}
    # Dask's nanny starts its workers with MALLOC_TRIM_THRESHOLD_ set, which freezes glibc's mmap
    # threshold: every array above 128 kB is then mapped and its pages zeroed afresh at every step.
    # tune() has glibc keep freed memory again (process.keep_freed_memory), in any worker.
    process.tune()
    t0 = time.perf_counter()
    work = pathlib.Path(tempfile.mkdtemp(prefix=f"debrisflow-member-{payload['id']}-"))
    out = {"id": payload["id"], "host": socket.gethostname(), "pid": os.getpid(), "files": {},
           "summary": {}, "attempt": payload.get("attempt", 1)}
    try:
        with running(token):
            out.update(_run_in(work, payload, inputs))
        out["files"] = collect(work / "out")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out["wall_s"] = time.perf_counter() - t0
    return out


def _run_in(work: pathlib.Path, payload: dict, inputs: Optional[Dict[str, bytes]]) -> dict:
    """The member's run in the folder ``work``: its status, message and summary."""
    from debrisflow import api
    from debrisflow.batch import _summary_fields
    from debrisflow.config.loader import CaseError

    for name, data in (inputs or {}).items():
        target = work / "inputs" / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    case_file = work / "case.yaml"
    case_file.write_text(payload["case_yaml"], encoding="utf-8")
    overrides = [f"numerics.threads={int(payload['threads'])}"] if payload.get("threads") else []
    try:
        loaded = api.load_case(case_file, overrides)
        result = api.run_case(loaded, output=work / "out", progress=False)
    except CaseError as exc:
        return {"status": "failed", "message": str(exc)}
    except KeyboardInterrupt as exc:
        return {"status": "interrupted", "message": f"interrupted ({exc})"}
    except Exception as exc:  # noqa: BLE001 - the member failed; the ensemble goes on
        return {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
    return {"status": result.status, "message": result.message or "", "summary": _summary_fields(result)}


def stopped(token: str) -> bool:
    """Whether the run ``token`` (an ensemble, a batch) was stopped by its client (:func:`stop`)."""
    return token in _STOPPED


@contextlib.contextmanager
def running(token: str) -> Iterator[None]:
    """Within the block a task of the run ``token`` runs here: :func:`stop` interrupts it."""
    from debrisflow import signals

    signals.acknowledge()  # an interrupt meant for an earlier task of this worker
    _RUNNING[token] = _RUNNING.get(token, 0) + 1
    try:
        yield
    finally:
        _RUNNING[token] -= 1


def stop(token: str) -> int:
    """On a worker (``client.run``): members of the ensemble ``token`` not yet
    started will not start, and the running ones are interrupted at their
    next step (their results marked interrupted, returned as usual). Returns
    how many were running here."""
    import signal

    from debrisflow import signals

    _STOPPED.add(token)
    n = _RUNNING.get(token, 0)
    if n:
        signals.request(signal.SIGTERM)
    return n


def collect(folder: pathlib.Path) -> Dict[str, bytes]:
    """{relative posix path: bytes} of every file under ``folder``."""
    if not folder.is_dir():
        return {}
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}
