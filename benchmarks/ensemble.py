"""What an ensemble's members cost beyond their engine time: the Dask
LocalCluster path (debrisflow/ensemble/) against the process-pool batch
(debrisflow/batch.py) and a plain loop, on the same members.

    python benchmarks/ensemble.py [--repeats 3] [--samples 16] [--pairs 3] [--workdir DIR]

The members: a Sobol design (seed 1) of ``--samples`` members on the shipped
Sham-Tseng-like case (cases/terrain/sham_tseng_like.yaml, the base of
benchmarks/batch.py's scenarios) varying phases.solid.basal.friction_angle_deg
uniform 28..33 deg and release_factor uniform 0.8..1.2, with the ``set:`` of
the shipped hazard ensemble (cases/hazard/sham_tseng_ensemble.yaml, read from
it: particle spacing 0.7 m, time.end 80 s, snapshots every 20 s), member
plots off, snapshots on (the defaults), the default products, no observed
footprint. The ensemble file is written into a temporary folder; each
member's validated case (``expand(...)[i].loaded.yaml_text``) is also written
there as a case file ``<member id>.yaml`` (checked to load with the member's
case hash), so every mode runs the very same 16 cases.

Modes, all in this process (no command line), interleaved (each repeat runs
every mode once, each into fresh empty output folders: nothing is resumed):

* ``ensemble, jobs=1``: ``run_ensemble(file, out, jobs=1)``: a LocalCluster
  of 1 worker (the default ``--jobs`` until commit 7bd9bb2: one worker per
  two cores), each member on 2 Numba threads until commit 96530ea, on its
  automatic choice (debrisflow/threads.py) since;
* ``ensemble, jobs=2``: 2 workers, one thread each (the default now: one
  worker per core);
* ``batch, jobs=2, process pool``: ``debrisflow.batch.plan(case files,
  output=OUT, jobs=2)`` + ``run_batch(items, jobs=2, executor="processes")``,
  i.e. ``debrisflow run *.yaml --output OUT --jobs 2``;
* ``batch, jobs=2, Dask LocalCluster``: the same with ``executor="dask"``
  (DEBRISFLOW_BATCH_EXECUTOR=dask), where debrisflow.batch has it;
* ``batch, jobs=1``: run_batch runs the cases in this process, one after
  another, each on the threads it chooses (automatic);
* ``loop``: ``api.load_case`` + ``api.run_case`` per case file in this
  process, automatic threads;
* ``loop, numerics.threads=1``: the same on one thread (the control: what one
  thread costs alone).

Then ``--pairs`` extra sets of the jobs=2 modes alone, back to back in a
rotated order, for the LocalCluster-against-pool ratios (the engines' own
times drift a lot on this shared machine: a ratio needs runs close in time).

Numba's cache is warmed first (one member to t = 1 s in this process, not
timed). Measured, per mode and repeat: the total wall time T (from the call
to its return: for the ensemble everything, the plan, the cluster's start
and shutdown, the products), each member's wall time where it ran (wall_s:
the ensemble's worker task, a batch's run_one, the loop's load + run) and
engine time (engine_s: run_loop.run), and for the ensemble the client's time
in ``runner.plan`` (with ``Products.prepare``), ``Executor.start`` /
``close``, ``store.write_member``, ``Products.add``, ``members.csv`` and
``Products.finish`` (wrapped with timers here, in this process only).

The overhead per member beyond its engine time, with W the member slots
(workers, 1 for the in-process modes) and N the members:

    overhead = (T * W - sum of engine_s) / N

(the slot-seconds the run took that no engine used: set-up, transfer,
files, reduction, idle slots at the end). Writes
benchmarks/results/ensemble.{json,md}. The machine is shared (2 cores):
read the medians and the ratios measured in the same run.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from batch import CASE, ROOT  # noqa: E402  (the scenarios' base case, as benchmarks/batch.py runs it)

SHIPPED_ENSEMBLE = ROOT / "cases" / "hazard" / "sham_tseng_ensemble.yaml"
RESULTS = ROOT / "benchmarks" / "results"
TARGET_S = 0.3  # the target: overhead per member beyond its engine time
SAME_WITHIN = 0.05  # the batch moves onto the LocalCluster path only if it is within 5 % of the process pool


# ------------------------------------------------------------ the members
def write_ensemble(folder: Path, samples: int) -> Path:
    shipped = yaml.safe_load(SHIPPED_ENSEMBLE.read_text())["ensemble"]
    spec = {
        "title": f"benchmarks/ensemble.py: {samples} Sham-Tseng-like members",
        "ensemble": {
            "base": str(CASE),
            "set": list(shipped["set"]),
            "vary": {"phases.solid.basal.friction_angle_deg": {"distribution": "uniform", "low": 28.0, "high": 33.0},
                     "release_factor": {"distribution": "uniform", "low": 0.8, "high": 1.2}},
            "design": "sobol",
            "samples": samples,
            "seed": shipped.get("seed", 1),
        },
    }
    path = folder / "ensemble.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def write_cases(ens_path: Path, folder: Path):
    """The members, and one case file per member (its validated case), checked to be the same case."""
    from debrisflow.config.loader import load_case
    from debrisflow.ensemble.members import expand, load_ensemble

    members = expand(load_ensemble(ens_path))
    folder.mkdir()
    paths = []
    for m in members:
        p = folder / f"{m.id}.yaml"
        p.write_text(m.loaded.yaml_text)
        assert load_case(p).case_hash == m.case_hash, f"{p}: not the member's case"
        paths.append(p)
    return members, paths


# ------------------------------------------------------------ timers
class Timers:
    """Wrap functions of the ensemble's client with timers (this process only),
    restored on exit."""

    def __init__(self):
        self.calls = {}
        self.executor = {}

    def _timed(self, name, fn):
        @functools.wraps(fn)
        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.calls.setdefault(name, []).append(time.perf_counter() - t0)
        return wrapper

    @contextlib.contextmanager
    def patched(self):
        from debrisflow.ensemble import runner, store
        from debrisflow.ensemble.executor import Executor
        from debrisflow.ensemble.products import Products

        targets = [("plan", runner, "plan"), ("products_prepare", Products, "prepare"),
                   ("cluster_start", Executor, "start"), ("cluster_close", Executor, "close"),
                   ("write_member", store, "write_member"), ("products_add", Products, "add"),
                   ("members_csv", runner, "write_members_csv"), ("products_finish", Products, "finish")]
        saved = []
        for name, owner, attr in targets:
            raw = owner.__dict__[attr]
            if isinstance(raw, classmethod):
                new = classmethod(self._timed(name, raw.__func__))
            elif name == "cluster_start":
                timers = self

                def new(ex, _orig=raw):
                    t0 = time.perf_counter()
                    try:
                        return _orig(ex)
                    finally:
                        timers.calls.setdefault("cluster_start", []).append(time.perf_counter() - t0)
                        timers.executor = {"workers": ex.workers, "threads": ex.threads}
            else:
                new = self._timed(name, raw)
            saved.append((owner, attr, raw))
            setattr(owner, attr, new)
        try:
            yield self
        finally:
            for owner, attr, raw in saved:
                setattr(owner, attr, raw)

    def total(self, name):
        return sum(self.calls.get(name, []))


# ------------------------------------------------------------ the modes
OK = ("complete", "stopped_at_rest", "left_dtm")


def member_rows(rows, key):
    return [{"id": key(r), "status": r["status"], "wall_s": r.get("wall_s"), "engine_s": r.get("engine_s"),
             "runout_m": r.get("runout_m"), "message": r.get("message") or ""} for r in rows]


def run_ens(ctx, out: Path, jobs, timers):
    from debrisflow.ensemble.runner import run_ensemble

    done_at = []
    t0 = time.perf_counter()
    res = run_ensemble(ctx["ensemble"], out, jobs=jobs,
                       on_event=lambda kind, row: done_at.append(time.perf_counter() - t0) if kind == "done" else None)
    total = time.perf_counter() - t0
    assert not res.interrupted and not any(r["resumed"] for r in res.rows), "resumed or interrupted"
    return {"total_s": total, "workers": timers.executor["workers"], "threads": timers.executor["threads"],
            "rows": member_rows(res.rows, lambda r: r["id"]), "result_wall_s": res.wall_s, "executor": res.executor,
            "done_at_s": done_at}


def run_bat(ctx, out: Path, jobs, timers, executor=None):
    from debrisflow.batch import plan, run_batch

    kw = {}
    if executor is not None:
        kw["executor"] = executor
    t0 = time.perf_counter()
    items = plan(ctx["cases"], output=out, jobs=jobs)
    t_plan = time.perf_counter() - t0
    res = run_batch(items, jobs=jobs, **kw)
    total = time.perf_counter() - t0
    threads = {it.overrides[-1].split("=")[-1] for it in items if it.overrides} or {"auto"}
    return {"total_s": total, "workers": min(jobs, len(items)), "threads": ", ".join(sorted(threads)),
            "rows": member_rows(res.rows, lambda r: Path(r["case"]).stem), "plan_s": t_plan}


def run_loop(ctx, out: Path, timers, overrides=()):
    from debrisflow import api
    from debrisflow.batch import _summary_fields

    rows = []
    t0 = time.perf_counter()
    for p in ctx["cases"]:
        t1 = time.perf_counter()
        loaded = api.load_case(p, list(overrides))
        result = api.run_case(loaded, output=out / p.stem, progress=False)
        rows.append({"case": str(p), "status": result.status, "message": result.message,
                     **_summary_fields(result), "wall_s": time.perf_counter() - t1})
    total = time.perf_counter() - t0
    return {"total_s": total, "workers": 1, "threads": overrides[0].split("=")[-1] if overrides else "auto",
            "rows": member_rows(rows, lambda r: Path(r["case"]).stem)}


def batch_has_executors() -> bool:
    import inspect

    from debrisflow.batch import run_batch

    return "executor" in inspect.signature(run_batch).parameters


ENS_1 = "ensemble, jobs=1 (LocalCluster: 1 worker)"
ENS_2 = "ensemble, jobs=2 (LocalCluster: 2 workers, 1 thread each)"
BATCH_2 = "batch, jobs=2, process pool (1 thread each)"
BATCH_2D = "batch, jobs=2, Dask LocalCluster (1 thread each)"
BATCH_1 = "batch, jobs=1 (in this process)"
LOOP = "loop in this process (automatic threads)"
LOOP_1 = "loop in this process, numerics.threads=1 (control)"


def modes() -> dict:
    """{name: (function(ctx, out, timers), the command it stands for)}."""
    pool = "processes" if batch_has_executors() else None
    out = {
        ENS_1: (lambda c, o, t: run_ens(c, o, 1, t), "debrisflow run ensemble.yaml --output OUT --jobs 1"),
        ENS_2: (lambda c, o, t: run_ens(c, o, 2, t), "debrisflow run ensemble.yaml --output OUT --jobs 2"),
        BATCH_2: (lambda c, o, t: run_bat(c, o, 2, t, pool), "debrisflow run CASES/*.yaml --output OUT --jobs 2"
                  + (" (DEBRISFLOW_BATCH_EXECUTOR=processes)" if pool else "")),
    }
    if pool:
        out[BATCH_2D] = (lambda c, o, t: run_bat(c, o, 2, t, "dask"),
                         "DEBRISFLOW_BATCH_EXECUTOR=dask debrisflow run CASES/*.yaml --output OUT --jobs 2")
    out[BATCH_1] = (lambda c, o, t: run_bat(c, o, 1, t), "debrisflow run CASES/*.yaml --output OUT")
    out[LOOP] = (lambda c, o, t: run_loop(c, o, t),
                 "for p in CASES: api.run_case(api.load_case(p), output=OUT/p.stem, progress=False)")
    out[LOOP_1] = (lambda c, o, t: run_loop(c, o, t, ["numerics.threads=1"]),
                   "the same with api.load_case(p, ['numerics.threads=1'])")
    return out


#: The modes with two members at once, compared with the process pool in the same repeat.
PARALLEL = (ENS_2, BATCH_2, BATCH_2D)


def run_mode(name, fn, ctx, folder: Path, n: int, label) -> dict:
    out = Path(tempfile.mkdtemp(prefix="out-", dir=folder))  # fresh every time: nothing is resumed
    timers = Timers()
    try:
        with timers.patched():
            r = fn(ctx, out / "run", timers)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    r["client_calls_s"] = timers.calls
    r["derived"] = derive(r, n)
    d = r["derived"]
    print(json.dumps({**label, "mode": name, "total_s": round(d["total_s"], 2), "ok": d["ok"],
                      "engine_sum_s": round(d["engine_sum_s"], 2),
                      "overhead_per_member_s": round(d["overhead_per_member_s"], 3)}), flush=True)
    return r


def derive(r: dict, n: int) -> dict:
    """The figures of one run (see the module text)."""
    rows = r["rows"]
    engine = sum(x["engine_s"] or 0.0 for x in rows)
    wall = sum(x["wall_s"] or 0.0 for x in rows)
    W, T = r["workers"], r["total_s"]
    tot = {k: sum(v) for k, v in r.get("client_calls_s", {}).items()}
    plan_s = r.get("plan_s", tot.get("plan"))
    d = {"ok": sum(x["status"] in OK for x in rows), "total_s": T, "per_member_s": T / n, "engine_sum_s": engine,
         "member_wall_sum_s": wall, "overhead_per_member_s": (T * W - engine) / n,
         "in_worker_beyond_engine_s": (wall - engine) / n,
         "in_worker_beyond_engine_median_s": statistics.median((x["wall_s"] or 0) - (x["engine_s"] or 0) for x in rows),
         "plan_s": plan_s, "cluster_start_s": tot.get("cluster_start"), "cluster_close_s": tot.get("cluster_close")}
    if plan_s is not None:
        fixed = plan_s + tot.get("cluster_start", 0) + tot.get("cluster_close", 0) + tot.get("products_finish", 0)
        d["fixed_slots_per_member_s"] = W * fixed / n
        d["rest_per_member_s"] = d["overhead_per_member_s"] - d["in_worker_beyond_engine_s"] - d["fixed_slots_per_member_s"]
    if "done_at_s" in r:  # an ensemble
        products = tot.get("products_prepare", 0) + tot.get("products_add", 0) + tot.get("products_finish", 0)
        d.update(products_prepare_s=tot.get("products_prepare", 0.0), products_finish_s=tot.get("products_finish", 0.0),
                 write_member_per_member_s=tot.get("write_member", 0.0) / n,
                 products_add_per_member_s=tot.get("products_add", 0.0) / n,
                 members_csv_per_member_s=tot.get("members_csv", 0.0) / n,
                 client_per_member_s=(tot.get("write_member", 0.0) + tot.get("products_add", 0.0)) / n,
                 first_done_s=r["done_at_s"][0] if r["done_at_s"] else None,
                 last_done_s=r["done_at_s"][-1] if r["done_at_s"] else None,
                 # the execution alone: without the products (Products.prepare, add, finish), which a batch does not make
                 total_without_products_s=T - products,
                 overhead_without_products_per_member_s=((T - products) * W - engine) / n)
    return d


def compare(a: dict, b: dict, n: int) -> dict:
    """Run a against run b (the process pool) of the same repeat: ratios of T,
    and the engine-neutral estimate 1 + (overhead_a - overhead_b) N / (W T_b)
    (what a's overhead alone adds to b's wall time, whatever the engines did)."""
    da, db = a["derived"], b["derived"]
    W = b["workers"]
    out = {"T_ratio": da["total_s"] / db["total_s"], "engine_sum_ratio": da["engine_sum_s"] / db["engine_sum_s"],
           "overhead_estimate": 1 + (da["overhead_per_member_s"] - db["overhead_per_member_s"]) * n / (W * db["total_s"])}
    if "total_without_products_s" in da:
        out["T_ratio_without_products"] = da["total_without_products_s"] / db["total_s"]
        out["overhead_estimate_without_products"] = 1 + (da["overhead_without_products_per_member_s"]
                                                         - db["overhead_per_member_s"]) * n / (W * db["total_s"])
    return out


def machine() -> dict:
    import dask
    import distributed
    import numba

    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    from debrisflow.batch import available_cores

    return {"platform": platform.platform(), "cpu": model, "cpu_count": os.cpu_count(),
            "cores_available": available_cores(), "python": platform.python_version(), "numba": numba.__version__,
            "numba_threading_layer": os.environ.get("NUMBA_THREADING_LAYER", "default"),
            "dask": dask.__version__, "distributed": distributed.__version__,
            "memory_gb": round(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30, 1)}


def code_state() -> dict:
    """The commit and the uncommitted changes of the debrisflow that runs (the tree may move under a long run)."""
    import subprocess

    import debrisflow

    def git(*a):
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True, timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    newest = max((q.stat().st_mtime for q in Path(debrisflow.__file__).parent.rglob("*.py")), default=0.0)
    return {"package": str(Path(debrisflow.__file__).parent), "commit": git("rev-parse", "HEAD"),
            "changed": git("status", "--short", "--", "debrisflow"),
            "newest_source_mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(newest))}


def loadavg():
    try:
        return Path("/proc/loadavg").read_text().split()[:3]
    except OSError:
        return None


def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--pairs", type=int, default=3, help="extra same-run sets of the jobs=2 modes only (the "
                    "LocalCluster against the process pool), each in a rotated order (default 3)")
    ap.add_argument("--workdir", default=None, help="where the temporary folders go (default: the system's)")
    args = ap.parse_args()
    n = args.samples
    load = {"start": loadavg()}
    code = {"start": code_state()}
    started = time.strftime("%Y-%m-%d %H:%M")
    # everything the client imports lazily, now: one version of the code for the whole run in this process
    import debrisflow.api  # noqa: F401
    import debrisflow.batch  # noqa: F401
    import debrisflow.ensemble.report  # noqa: F401
    import debrisflow.ensemble.runner  # noqa: F401
    import debrisflow.ensemble.task  # noqa: F401
    import debrisflow.hazard.reduce  # noqa: F401
    from debrisflow.batch import available_cores
    from debrisflow.ensemble.executor import default_workers

    table = modes()
    raw = {m: [] for m in table}
    sets = []  # same-run sets of the jobs=2 modes: the repeats', then the extra ones
    with tempfile.TemporaryDirectory(prefix="bench-ensemble-", dir=args.workdir) as tmp:
        folder = Path(tmp)
        ens_path = write_ensemble(folder, n)
        members, cases = write_cases(ens_path, folder / "cases")
        ctx = {"ensemble": ens_path, "cases": cases}
        params = {m.id: m.params for m in members}
        # warm Numba's cache (and this process's kernels): one member to t = 1 s, not timed
        from debrisflow import api

        t0 = time.perf_counter()
        api.run_case(api.load_case(cases[0], ["time.end=1"]), output=folder / "warm", progress=False)
        warm_s = time.perf_counter() - t0
        print(json.dumps({"warm_up_s": round(warm_s, 2), "members": n}), flush=True)
        for rep in range(args.repeats):
            for name, (fn, _) in table.items():  # interleaved: each repeat runs every mode once
                r = run_mode(name, fn, ctx, folder, n, {"repeat": rep})
                r["repeat"] = rep
                raw[name].append(r)
            sets.append({m: raw[m][-1] for m in PARALLEL if m in table})
        par = [m for m in PARALLEL if m in table]
        for k in range(args.pairs):
            order = par[k % len(par):] + par[:k % len(par)]
            one = {}
            for name in order:
                one[name] = run_mode(name, table[name][0], ctx, folder, n, {"extra_set": k})
                one[name]["extra_set"] = k
            sets.append(one)
    load["end"] = loadavg()
    code["end"] = code_state()
    default = default_workers(available_cores())
    report(args, table, raw, sets, n, params, load, started, warm_s, code, default)


def report(args, table, raw, sets, n, params, load, started, warm_s, code, default):
    keys = sorted({k for runs in raw.values() for r in runs for k in r["derived"]})
    medians = {m: {k: med([r["derived"].get(k) for r in runs]) for k in keys} for m, runs in raw.items()}
    # the jobs=2 modes against the process pool, set by set (each set run back to back)
    versus = {}
    for m in (ENS_2, BATCH_2D):
        if m not in table:
            continue
        per = [compare(s_[m], s_[BATCH_2], n) for s_ in sets]
        versus[m] = {"per_set": per, "median": {k: med([c.get(k) for c in per]) for k in per[0]}}
    pairs = {}
    for name, a, b, key in (("ensemble jobs=1 / ensemble jobs=2, T", ENS_1, ENS_2, "total_s"),
                            ("ensemble jobs=2 / loop (automatic threads), T", ENS_2, LOOP, "total_s"),
                            ("batch jobs=2 pool / loop (automatic threads), T", BATCH_2, LOOP, "total_s"),
                            ("loop automatic threads / loop 1 thread, sum of engine_s", LOOP, LOOP_1, "engine_sum_s"),
                            ("batch jobs=2 pool / loop 1 thread, sum of engine_s (two at once against alone)",
                             BATCH_2, LOOP_1, "engine_sum_s")):
        per = [ra["derived"][key] / rb["derived"][key] for ra, rb in zip(raw[a], raw[b])]
        pairs[name] = {"per_repeat": per, "median": statistics.median(per)}
    ref = {x["id"]: x["runout_m"] for x in raw[LOOP][-1]["rows"]}
    runout_diff = {m: max(abs((x["runout_m"] or 0) - ref[x["id"]]) for r in runs for x in r["rows"])
                   for m, runs in raw.items()}
    statuses = sorted({x["status"] for runs in raw.values() for r in runs for x in r["rows"]})
    default_mode = {1: ENS_1, 2: ENS_2}.get(default)
    meta = {"date": started,
            "command": f"python benchmarks/ensemble.py --repeats {args.repeats} --samples {n} --pairs {args.pairs}",
            "machine": machine(), "load_average": load, "code": code, "members": n, "repeats": args.repeats,
            "extra_set_count": args.pairs, "warm_up_s": warm_s, "default_jobs_here": default,
            "default_mode": default_mode, "target_overhead_per_member_s": TARGET_S, "same_within": SAME_WITHIN,
            "definitions": {
                "total_s": "T: wall time of the whole call (ensemble: run_ensemble from its call to its return)",
                "overhead_per_member_s": "(T * W - sum of members' engine_s) / N, W = member slots (workers)",
                "in_worker_beyond_engine_s": "sum(wall_s - engine_s) / N: a member's time where it ran beyond "
                                             "its engine (load, set-up, reports, rasters, file collection)",
                "fixed_slots_per_member_s": "W * (plan + cluster start + cluster close + products finish) / N",
                "rest_per_member_s": "overhead - in_worker_beyond_engine - fixed_slots",
                "client_per_member_s": "the client's store.write_member + Products.add per member",
                "total_without_products_s": "T - Products.prepare - sum Products.add - Products.finish",
                "overhead_estimate": "1 + (overhead_a - overhead_pool) * N / (W * T_pool), same set"},
            "commands": {m: c for m, (_, c) in table.items()}, "member_params": params, "statuses": statuses,
            "max_runout_difference_vs_loop_m": runout_diff, "medians": medians, "versus_pool": versus,
            "ratios": pairs, "runs": raw, "extra_sets": [{m: r for m, r in s_.items()} for s_ in sets[args.repeats:]]}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "ensemble.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")

    mc = meta["machine"]
    f = lambda v, p=2: "" if v is None else f"{v:.{p}f}"  # noqa: E731
    c0, c1 = code["start"], code["end"]
    lines = [f"# Ensemble members on a LocalCluster against the batch ({started})", "",
             f"`{meta['command']}` (see its docstring). {n} members (Sobol, seed 1) of the Sham-Tseng-like case: "
             "friction angle uniform 28..33 deg, release_factor uniform 0.8..1.2, with the shipped hazard "
             "ensemble's `set:` (particle spacing 0.7 m, time.end 80 s, snapshots every 20 s), member plots off, "
             f"default products, no observed footprint. The same {n} validated cases run {len(table)} ways, by this process's calls (no command line), "
             f"interleaved, each run into fresh output folders (nothing resumed); median of {args.repeats} "
             f"repeats, then {args.pairs} extra same-run sets of the jobs=2 modes alone (rotated order). "
             "Numba's cache warmed first (one member to t = 1 s).", "",
             f"Machine: {mc['cpu']}, {mc['cores_available']} cores available (shared with other jobs' tests), "
             f"{mc['memory_gb']} GB; Python {mc['python']}, Numba {mc['numba']}, dask/distributed "
             f"{mc['distributed']}; load average {' '.join(load['start'] or [])} at the start, "
             f"{' '.join(load['end'] or [])} at the end.", "",
             f"Code: debrisflow at commit {(c0['commit'] or '?')[:12]}"
             + (f" with uncommitted changes ({c0['changed']!r})" if c0["changed"] else "")
             + ("; **the source tree changed during the run** (now "
                f"{(c1['commit'] or '?')[:12]}{', uncommitted changes' if c1['changed'] else ''}): this process "
                "imported its code at the start, the worker processes whatever was on disk when they started."
                if c0 != c1 else "; unchanged during the run."), "",
             f"The default `--jobs` of an ensemble here: {default} worker(s) "
             f"(`default_workers({mc['cores_available']})`)" + (f", i.e. the mode \"{default_mode}\"." if default_mode
                                                                 else "."), "",
             "Commands each mode stands for:", ""]
    lines += [f"* {m}: `{c}`" for m, c in meta["commands"].items()]
    lines += ["", "## Definitions", "",
              "* T: the wall time of the whole call, from its start to its return (the ensemble: everything, "
              "the plan and the expansion of the members, the cluster's start and shutdown, the files, the "
              "reduction and the products; a batch: `plan` + `run_batch`).",
              "* W: the member slots, i.e. members running at once (workers; 1 for the in-process modes). "
              "N: the members.",
              "* engine_s: a member's `RunStats.wall_time` (`run_loop.run`, as members.csv and the batch "
              "summary give it); wall_s: its wall time where it ran (the worker's task, `run_one`, or the "
              "loop's load + run).",
              "* **overhead per member beyond its engine time = (T x W - sum of engine_s) / N**: the "
              "slot-seconds of the run that no engine used, per member (for the in-process modes, W = 1: "
              "(T - sum of engine_s) / N). Target: < 0.3 s.",
              "* in worker beyond engine = sum(wall_s - engine_s) / N (load the case, lower it, the report, "
              "the rasters, the snapshot file's closing, and on Dask the temporary folder and collecting the files "
              "as bytes; the first member of each worker process also its imports and first kernel loads); "
              "its median over the members shows a member without that first-member cost.",
              "* fixed = W x (plan + cluster start + cluster shutdown + products finish) / N (the process pool: "
              "W x plan / N).",
              "* rest = overhead - in worker - fixed: slots neither used (worker processes' start and imports, "
              "scheduling, shipping the files back, the client's writing and reduction when a slot waits for it, "
              "a slot idle while the last member runs).",
              "* the ensemble's client per member = store.write_member + Products.add, timed in the client; "
              "it overlaps with the workers' runs except for the last member.",
              "* engine-neutral estimate of a jobs=2 mode against the pool (same set): 1 + (overhead - "
              "overhead of the pool) x N / (W x T of the pool): the wall time its overhead adds to the pool's, "
              "whatever the engines did (on this shared machine the engines' own times vary by up to 2x "
              "between runs a minute apart).", "",
              "## Results (medians of the repeats; each column its own median)", "",
              "| mode | W x threads | members OK | T (s) | T / N (s) | sum engine_s (s) | **overhead per member** "
              "(s) | in worker beyond engine, mean / median (s) | fixed (s) | rest (s) | < 0.3 s? |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m, runs in raw.items():
        md = medians[m]
        lines.append(f"| {m} | {runs[0]['workers']} x {runs[0]['threads']} | {min(r['derived']['ok'] for r in runs)}"
                     f"/{n} | {f(md['total_s'], 1)} | {f(md['per_member_s'])} | {f(md['engine_sum_s'], 1)} | "
                     f"**{f(md['overhead_per_member_s'])}** | {f(md['in_worker_beyond_engine_s'])} / "
                     f"{f(md['in_worker_beyond_engine_median_s'])} | "
                     f"{f(md.get('fixed_slots_per_member_s'))} | {f(md.get('rest_per_member_s'))} | "
                     f"{'yes' if md['overhead_per_member_s'] < TARGET_S else 'no'} |")
    lines += ["", "Per repeat, T (s): " + "; ".join(
        f"{m.split(' (')[0]} " + ", ".join(f"{r['total_s']:.1f}" for r in runs) for m, runs in raw.items()) + ".",
              "", "Per repeat, sum of engine_s (s): " + "; ".join(
        f"{m.split(' (')[0]} " + ", ".join(f"{r['derived']['engine_sum_s']:.1f}" for r in runs)
        for m, runs in raw.items()) + ".",
              "", "Per repeat, overhead per member (s): " + "; ".join(
        f"{m.split(' (')[0]} " + ", ".join(f"{r['derived']['overhead_per_member_s']:.2f}" for r in runs)
        for m, runs in raw.items()) + ".", "",
              "## The ensemble's breakdown (medians of the repeats)", "",
              "| mode | plan, with Products.prepare (s) | cluster start (s) | cluster shutdown (s) | first member "
              "back at (s) | last member back at (s) | products finish (s) | client per member: write_member (s) | "
              "Products.add (s) | members.csv (s) | overhead per member without the products (s) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for m in (ENS_1, ENS_2):
        md = medians[m]
        lines.append(f"| {m} | {f(md['plan_s'])} | {f(md['cluster_start_s'])} | {f(md['cluster_close_s'])} | "
                     f"{f(md['first_done_s'], 1)} | {f(md['last_done_s'], 1)} | {f(md['products_finish_s'])} | "
                     f"{f(md['write_member_per_member_s'], 3)} | {f(md['products_add_per_member_s'], 3)} | "
                     f"{f(md['members_csv_per_member_s'], 3)} | {f(md['overhead_without_products_per_member_s'])} |")
    if BATCH_2D in raw:
        md = medians[BATCH_2D]
        lines += ["", f"The batch on the LocalCluster: cluster start {f(md['cluster_start_s'])} s, shutdown "
                  f"{f(md['cluster_close_s'])} s (medians)."]
    lines += ["", "## The LocalCluster against the process pool at jobs=2", "",
              f"Each set: the jobs=2 modes run back to back ({args.repeats} sets from the repeats, {args.pairs} "
              "extra sets); ratios to the process pool's batch of the same set, median over the sets "
              "(then each set's value):", "",
              "| mode | T ratio | T ratio without the products | engine-neutral estimate | the same without the "
              "products | sum engine_s ratio |", "|---|---|---|---|---|---|"]
    for m, v in versus.items():
        mm = v["median"]
        cell = lambda k: "" if mm.get(k) is None else f"{mm[k]:.3f} (" + ", ".join(  # noqa: E731
            f"{c[k]:.3f}" for c in v["per_set"]) + ")"
        lines.append(f"| {m} | {cell('T_ratio')} | {cell('T_ratio_without_products')} | "
                     f"{cell('overhead_estimate')} | {cell('overhead_estimate_without_products')} | "
                     f"{cell('engine_sum_ratio')} |")
    lines += [""]
    for m, v in versus.items():
        mm = v["median"]
        lines.append(f"* {m}: T {'within' if mm['T_ratio'] <= 1 + SAME_WITHIN else 'not within'} 5 % of the pool "
                     f"({mm['T_ratio']:.3f}); engine-neutral estimate "
                     f"{'within' if mm['overhead_estimate'] <= 1 + SAME_WITHIN else 'not within'} 5 % "
                     f"({mm['overhead_estimate']:.3f})"
                     + (f"; without the products {mm['overhead_estimate_without_products']:.3f}"
                        if mm.get("overhead_estimate_without_products") is not None else "") + ".")
    lines += ["", "Other ratios in the same repeat (median, then each repeat):", ""]
    for name, r in pairs.items():
        lines.append(f"* {name}: {r['median']:.3f} (" + ", ".join(f"{x:.3f}" for x in r["per_repeat"]) + ")")
    lines += ["", "## Same answers", "",
              "Statuses seen: " + ", ".join(statuses) + ". Largest runout difference from the loop's, member by "
              "member, over every repeat (m): " + ", ".join(f"{m.split(' (')[0]} {v:.3g}"
                                                          for m, v in runout_diff.items()) + ".", ""]
    (RESULTS / "ensemble.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py), inherited by every worker
    main()
