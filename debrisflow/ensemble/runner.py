"""``debrisflow run ensemble.yaml --output DIR``: run every member, reduce as they finish.

1. The ensemble file is validated and every member expanded and validated
   (:mod:`.members`), the input files of every member and the observed
   footprint checked: a bad member is reported with its parameter values
   before anything runs.
2. Members whose complete result of the same case is already in
   ``DIR/members/<id>/`` are skipped (resumed, :mod:`.store`); the others are
   sent to the executor (:mod:`.executor`). A member that fails is run again
   ``members.retries`` times (default once), then reported and left out of
   every product.
3. As each member ends, its files are written and its rasters folded into
   the ensemble's products (:class:`debrisflow.hazard.reduce.Reduction`), its
   scores against the observed footprint computed, and ``members.csv``
   rewritten (atomically), so a killed ensemble keeps a valid table.
4. At the end the products, ``ensemble.json``, ``report.md``, the maps and
   ``outlines.gpkg`` are written (:mod:`.products`).

Ctrl-C / SIGTERM / SIGHUP: no queued member starts; the running ones are
interrupted at their next step on their workers (task.stop) and their
results, marked interrupted, are written into ``members/<id>/incomplete/``;
``members.csv`` is written with their status ``interrupted``, and
:class:`KeyboardInterrupt` is raised. Running the same command again resumes.
"""

from __future__ import annotations

import hashlib
import logging
import os
import pathlib
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional

import yaml

from debrisflow.config.loader import CaseError

from debrisflow.io.layout import SUCCESS

from . import store
from .executor import Executor, default_workers, scheduler_address
from .members import LoadedEnsemble, Member, expand, load_ensemble
from .products import Products, member_row, write_members_csv
from .task import input_files, with_parts

log = logging.getLogger(__name__)

OK = SUCCESS  # the statuses of a member that ended well


@dataclass
class EnsembleResult:
    output: pathlib.Path
    rows: List[dict] = field(default_factory=list)
    interrupted: bool = False
    wall_s: float = 0.0
    products: List[pathlib.Path] = field(default_factory=list)
    executor: str = ""

    def count(self, status: str) -> int:
        return sum(r["status"] == status for r in self.rows)

    @property
    def ok(self) -> bool:
        return all(r["status"] in OK for r in self.rows)


def plan(path: os.PathLike, output: Optional[os.PathLike] = None):
    """(ensemble, members, output directory, products): everything checked, nothing run."""
    from debrisflow.batch import missing_inputs

    ens = load_ensemble(path)
    members = expand(ens)
    problems = []
    for m in members:
        missing = missing_inputs(m.loaded)
        if missing:
            problems.append(f"member {m.index} ({m.params}): " + "; ".join(missing))
    if problems:
        raise CaseError(f"{ens.path}: {len(problems)} member(s) name input files that do not exist; nothing was "
                        "run:\n" + "\n".join(problems[:10]))
    out = pathlib.Path(output).expanduser().resolve() if output is not None else ens.output_dir
    if out.exists() and not out.is_dir():
        raise CaseError(f"output directory {out} exists and is not a directory")
    products = Products.prepare(ens, members, out)  # the DTM grid, the observed footprint (checked here)
    return ens, members, out, products


def _inputs(members: List[Member]) -> Dict[str, pathlib.Path]:
    """{name under inputs/: path} of every input file of the members (a
    shapefile with its parts), each folder of the client under its own name."""
    files: Dict[str, pathlib.Path] = {}
    for m in members:
        data = yaml.safe_load(m.loaded.yaml_text)
        for p in input_files(data, m.loaded.resolve).values():
            for q in with_parts(p):
                files[_shipped_name(q)] = q
    return files


def _shipped_name(p: pathlib.Path) -> str:
    return f"{hashlib.sha256(str(p.parent).encode()).hexdigest()[:10]}/{p.name}"


def _payload(m: Member, shipped: bool, threads: int, attempt: int, token: str = "") -> dict:
    """The task of member ``m``: ``threads`` (the executor's share of the
    cores) applies only to a case left at numerics.threads 0 (automatic)."""
    from .task import rewrite_paths

    threads = threads if m.loaded.case.numerics.threads == 0 else 0
    data = yaml.safe_load(m.loaded.yaml_text)
    files = input_files(data, m.loaded.resolve)
    mapping = {k: (f"inputs/{_shipped_name(p)}" if shipped else str(p)) for k, p in files.items()}
    text = yaml.safe_dump(rewrite_paths(data, mapping), sort_keys=False)
    return {"id": m.id, "case_yaml": text, "threads": threads, "attempt": attempt, "token": token}


def run_ensemble(path: os.PathLike, output: Optional[os.PathLike] = None, *, jobs: Optional[int] = None,
                 scheduler: Optional[str] = None, on_event: Optional[Callable[[str, dict], None]] = None,
                 cores: Optional[int] = None, on_start: Optional[Callable[[str], None]] = None) -> EnsembleResult:
    """Run the ensemble file at ``path`` (see the module text); ``on_event(kind,
    row)`` with kind "resumed" | "done" | "retry" as members move;
    ``on_start(text)`` once the members are sent, saying how many and where."""
    from debrisflow.batch import available_cores

    t0 = time.perf_counter()
    ens, members, out, products = plan(path, output)
    out.mkdir(parents=True, exist_ok=True)
    emit = on_event or (lambda kind, row: None)
    rows: Dict[str, dict] = {m.id: member_row(m, "pending") for m in members}
    res = EnsembleResult(output=out)
    _remember(ens, out)
    products.start()
    todo: List[Member] = []
    for m in members:
        if store.is_done(out, m.id, m.case_hash):
            rec = store.read_record(out, m.id) or {}
            rows[m.id] = member_row(m, rec.get("status", "complete"), rec, resumed=True)
            products.add(m, rows[m.id])
            if rows[m.id]["status"] in OK:
                emit("resumed", rows[m.id])
                continue
            log.warning("member %s: %s; it runs again", m.id, rows[m.id]["message"])  # its rasters are damaged
            rows[m.id] = member_row(m, "pending")
        todo.append(m)
    write_members_csv(out, members, rows)
    cores = cores or available_cores()
    address = scheduler_address(scheduler)
    executor = closing = None
    if todo:
        workers = jobs or default_workers(cores)
        executor = Executor(scheduler=address, workers=min(workers, len(todo)), cores=cores)
        try:
            try:
                executor.start()
            except ConnectionError as exc:
                raise CaseError(str(exc)) from None
            res.executor = executor.describe()
            log.info("%d member(s) to run on %s; %d resumed", len(todo), res.executor, len(members) - len(todo))
            if on_start is not None:
                on_start(f"{len(members)} member(s): {len(todo)} to run on {res.executor}, "
                         f"{len(members) - len(todo)} resumed; writing to {out}")
            _run_members(ens, todo, members, executor, out, rows, products, emit)
            closing = executor.close_in_background()
        except KeyboardInterrupt:
            res.interrupted = True
            executor.close()
            for r in rows.values():
                if r["status"] in ("pending", "submitted"):
                    r["status"], r["message"] = "interrupted", "cancelled by an interrupt; re-run to resume"
            write_members_csv(out, members, rows)
            res.rows = [rows[m.id] for m in members]
            res.wall_s = time.perf_counter() - t0
            raise
        finally:
            if closing is None:
                executor.close()
    res.rows = [rows[m.id] for m in members]
    write_members_csv(out, members, rows)
    try:
        res.products = products.finish(res.rows, executor=res.executor, wall_s=time.perf_counter() - t0)
    finally:
        if closing is not None:  # the cluster went down while the products were made
            closing.join()
    write_members_csv(out, members, rows)  # with the calibration rank
    res.wall_s = time.perf_counter() - t0
    return res


def _run_members(ens: LoadedEnsemble, todo: List[Member], everyone: List[Member], executor: Executor,
                 out: pathlib.Path, rows: Dict[str, dict], products, emit) -> None:
    from distributed import as_completed

    from debrisflow import signals

    run = _Members(ens, everyone, executor, out, rows, products, emit)
    run.ship(todo)
    pending = as_completed([run.submit(m, 1) for m in todo])
    run.pending = pending
    try:
        for fut in pending:
            signals.check()
            run.done(fut)
    except KeyboardInterrupt:
        run.stop()
        raise


#: How long an interrupted ensemble waits for its running members to mark their results (s).
STOP_WAIT_S = 60.0


class _Members:
    """The members of one ensemble on the executor: submit, retry, collect, stop."""

    def __init__(self, ens, everyone, executor, out, rows, products, emit):
        from debrisflow.io.run_dir import new_run_id

        self.ens, self.everyone, self.executor, self.out = ens, everyone, executor, out
        self.rows, self.products, self.emit = rows, products, emit
        self.token = new_run_id()  # this run of the ensemble, as its workers know it (task.stop)
        self.shipped = None
        self.by_key: Dict[str, tuple] = {}
        self.open: Dict[str, object] = {}  # key -> future not yet collected
        self.pending = None

    def ship(self, todo: List[Member]) -> None:
        self.shipped = self.executor.ship({k: str(v) for k, v in _inputs(todo).items()})

    def submit(self, m: Member, attempt: int):
        payload = _payload(m, self.shipped is not None, self.executor.threads, attempt, self.token)
        fut = self.executor.submit(payload, self.shipped)
        self.by_key[fut.key] = (m, attempt)
        self.open[fut.key] = fut
        self.rows[m.id]["status"] = "submitted"
        return fut

    def done(self, fut) -> None:
        """A member's task has ended: retry it, or write its files, fold it in, rewrite members.csv."""
        m, attempt = self.by_key[fut.key]
        self.open.pop(fut.key, None)
        try:
            outcome = fut.result()
        except Exception as exc:  # noqa: BLE001 - the task itself was lost (KilledWorker, a broken worker)
            outcome = {"id": m.id, "status": "failed", "files": {}, "summary": {}, "attempt": attempt,
                       "message": f"the task was lost ({type(exc).__name__}: {exc})"}
        fut.release()
        status = outcome["status"]
        if status == "interrupted":  # its worker stopped under it (the machine shutting down)
            status = outcome["status"] = "failed"
        record = _record(m, outcome, status, attempt)
        if status not in OK and attempt <= self.ens.spec.members.retries:
            self.rows[m.id].update(message=f"attempt {attempt} failed: {record['message']}")
            self.emit("retry", dict(self.rows[m.id], attempt=attempt))
            self.pending.add(self.submit(m, attempt + 1))
            return
        if outcome.get("files"):
            store.write_member(self.out, m.id, outcome["files"], record)
        self.rows[m.id] = member_row(m, status, record)
        if status in OK:
            self.products.add(m, self.rows[m.id])
        self.emit("done", self.rows[m.id])
        write_members_csv(self.out, self.everyone, self.rows)

    def stop(self) -> None:
        """After an interrupt: no member of this ensemble starts any more and
        the running ones are interrupted at their next step; their results,
        marked interrupted, are written into members/<id>/incomplete/ (within
        STOP_WAIT_S; then the cluster goes down with whatever still runs)."""
        from distributed import as_completed

        try:
            running = sum(self.executor.client.run(_stop_task, self.token).values())
            if not running:
                return
            marked = 0
            for fut in as_completed(list(self.open.values()), timeout=STOP_WAIT_S):
                marked += self._save_interrupted(fut)
                if marked >= running:
                    return
        except Exception:  # noqa: BLE001 - the cluster is going down, or the wait is over: nothing more to save
            return

    def _save_interrupted(self, fut) -> int:
        """Write the results of a member that came back after the interrupt:
        1 for one interrupted (marked incomplete), 0 otherwise."""
        try:
            outcome = fut.result()
        except Exception:  # noqa: BLE001 - lost with its worker
            return 0
        m, attempt = self.by_key[fut.key]
        if outcome["status"] in OK and outcome.get("files"):  # it ended just before the interrupt: kept
            record = _record(m, outcome, outcome["status"], attempt)
            store.write_member(self.out, m.id, outcome["files"], record)
            self.rows[m.id] = member_row(m, outcome["status"], record)
            return 0
        if outcome["status"] == "interrupted" and outcome.get("files"):
            store.write_member(self.out, m.id, outcome["files"], _record(m, outcome, "interrupted", attempt))
            self.rows[m.id].update(status="interrupted", message="interrupted: its results are marked "
                                   f"incomplete in {store.MEMBERS_DIR}/{m.id}/incomplete; re-run to resume")
            return 1
        return 0


def _record(m: Member, outcome: dict, status: str, attempt: int) -> dict:
    """A member's member.json."""
    return {"id": m.id, "index": m.index, "case_hash": m.case_hash, "params": m.params, "weight": m.weight,
            "status": status, "message": outcome.get("message", ""), "attempt": attempt,
            "host": outcome.get("host"), "wall_s": outcome.get("wall_s"), "summary": outcome.get("summary", {})}


def _stop_task(token: str) -> int:
    from .task import stop

    return stop(token)


#: Written into the output directory when an ensemble starts: which file it runs (for postprocess).
SOURCE_JSON = "ensemble_source.json"


def _remember(ens: LoadedEnsemble, out: pathlib.Path) -> None:
    import json

    from debrisflow.io import atomic

    atomic.write_text(out / SOURCE_JSON, json.dumps({"ensemble_file": str(ens.path), "text": ens.source_text},
                                                    indent=2) + "\n")


def is_ensemble_output(out: os.PathLike) -> bool:
    return (pathlib.Path(out) / SOURCE_JSON).is_file()


def rebuild(out: os.PathLike) -> EnsembleResult:
    """``debrisflow postprocess DIR`` of an ensemble: the products again from
    the members already in ``DIR/members/`` (none is run; the others are rows
    with status ``not_run``). The ensemble file is the one the run named
    (ensemble_source.json); it must still be there."""
    import json

    t0 = time.perf_counter()
    out = pathlib.Path(out).expanduser().resolve()
    try:
        src = json.loads((out / SOURCE_JSON).read_text(encoding="utf-8"))["ensemble_file"]
    except (OSError, ValueError, KeyError) as exc:
        raise CaseError(f"{out / SOURCE_JSON}: cannot read it ({exc}); is {out} an ensemble's output?") from None
    if not pathlib.Path(src).is_file():
        raise CaseError(f"{out}: its ensemble file {src} is gone; postprocess rebuilds the products from the "
                        "ensemble file and the members' folders")
    ens, members, out, products = plan(src, out)
    products.start()
    rows: Dict[str, dict] = {}
    for m in members:
        if store.is_done(out, m.id, m.case_hash):
            rec = store.read_record(out, m.id) or {}
            rows[m.id] = member_row(m, rec.get("status", "complete"), rec, resumed=True)
            products.add(m, rows[m.id])
        else:
            rows[m.id] = member_row(m, "not_run", {"message": "no complete result in members/"})
            rows[m.id]["message"] = "no complete result in members/ (run the ensemble to complete it)"
    res = EnsembleResult(output=out, rows=[rows[m.id] for m in members])
    res.wall_s = time.perf_counter() - t0
    res.products = products.finish(res.rows, executor="", wall_s=res.wall_s)
    write_members_csv(out, members, rows)
    return res
