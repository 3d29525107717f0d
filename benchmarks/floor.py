"""How fast the default 2D scheme can be on this machine: a floor for its
cost per particle-step, from the memory operations its neighbour sums cannot
avoid, set against what the engine's kernels cost, at 100,000 particles (the
one-phase disordered dam break of benchmarks/throughput.py, after its warm-up).

    python benchmarks/floor.py [--n 100000] [--repeats 7]

Per particle-step the default scheme (RK4: 4 evaluations) makes, per
evaluation, one height sum per Newton solve and one force sum over each
particle's neighbour list, and builds a list every other evaluation (the
third stage and the next step's first reuse the lists: engine._reusable).
Measured here in one process, per list entry, median of ``repeats``, on one
thread and on two:

- ``gather floor``: a loop that only loads and adds what each sum reads of a
  neighbour (heights: x, y, V; forces: x, y, vx, vy, l, 1/l, p/(Omega h^2),
  V, h, c), over the engine's own list: the loads no implementation of these
  sums avoids (a 2-core AMD EPYC with AVX2 gathers here);
- the engine's kernels as they are (``sph.summation_heights`` with l at its
  solution, one sum per row; ``sph.momentum_rhs``);
- the list build (``neighbours.neighbour_list`` with the last row lengths,
  as the engine calls it: scan and compaction).

The floor per particle-step is evaluations x entries per row x (height sum x
sums per solve + force sum), with the list's entries and, for a list without
a margin, with the pairs inside the supports only; the ceiling it gives in
updates/s assumes no other cost (no search, no integration). Writes
benchmarks/results/floor.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

HEIGHT_VALUES = 3  # x, y, V of the neighbour (sph._own_sums)
FORCE_VALUES = 10  # the packed row of sph.momentum_rhs


def _gather_kernel(k: int):
    """A jitted loop over a CSR list that loads and adds k values per entry."""
    from numba import njit, prange

    @njit(parallel=True, fastmath={"reassoc", "contract"})
    def gather(pk, offs, nbr, out):
        for i in prange(offs.shape[0] - 1):
            s = 0.0
            for m in range(offs[i], offs[i + 1]):
                j = nbr[m]
                for c in range(k):
                    s += pk[j, c]
            out[i] = s

    return gather


def measure(n_target: int, repeats: int) -> dict:
    import numba
    import numpy as np
    from throughput import JITTER, _sums_counter, case, sums_per_solve

    from debrisflow.config.schema import Case
    from debrisflow.engine import NEWTON_MAXIT, NEWTON_TOL, Engine
    from debrisflow.numerics import sph
    from debrisflow.numerics.kernels import SUPPORT
    from debrisflow.numerics.neighbours import build_grid, grid_frame, neighbour_list
    from debrisflow.setup import lower

    eng = Engine(lower(Case.model_validate(case(n_target, 1))))
    dx = 10.0 / math.sqrt(n_target)
    k = eng.names[0]
    eng.pos[k] += JITTER * dx * np.random.default_rng(7).uniform(-1.0, 1.0, eng.pos[k].shape)
    builds = []
    orig = eng._neighbours

    def counting(*a, **kw):
        builds.append(1)
        return orig(*a, **kw)

    eng._neighbours = counting
    for _ in range(3):  # the throughput benchmark's warm-up
        ev = eng.evaluate(eng.pos, eng.vel)
        eng.advance(ev, eng.dt_cfl(ev))
    builds.clear()
    steps = 4
    for _ in range(steps):
        ev = eng.evaluate(eng.pos, eng.vel)
        eng.advance(ev, eng.dt_cfl(ev))
    builds_per_step = len(builds) / steps
    eng._neighbours = orig

    def one_step():
        ev = eng.evaluate(eng.pos, eng.vel)
        eng.advance(ev, eng.dt_cfl(ev))

    solves = sums_per_solve(_sums_counter(), one_step)  # one more step, its solves counted
    ev = eng.evaluate(eng.pos, eng.vel)
    e, s = ev[k], eng.s
    n = e.n
    offs, nbr = e.own
    entries = float(np.diff(offs).mean())
    rows = np.repeat(np.arange(n), np.diff(offs))
    r = np.hypot(*(e.pos[rows] - e.pos[nbr]).T)
    inside = float(np.sum(r < SUPPORT * np.maximum(e.l[rows], e.l[nbr])) / n)
    p = 0.5 * e.geo.gp * e.h * e.h
    c = np.sqrt(e.geo.gp * e.h)
    pk_h = np.random.default_rng(1).random((n, HEIGHT_VALUES))
    pk_f = np.random.default_rng(2).random((n, FORCE_VALUES))
    g_h, g_f = _gather_kernel(HEIGHT_VALUES), _gather_kernel(FORCE_VALUES)
    out = np.empty(n)
    est = np.diff(offs)
    rad = eng._search_radius(k)
    grid = build_grid(e.pos, rad, *grid_frame([e.pos], [rad]))

    def heights():
        h, om, fl = np.empty(n), np.empty(n), np.zeros(n, dtype=np.int64)
        sph.summation_heights(e.pos, e.V, e.l.copy(), eng.l_cap[k], np.full(n, np.inf), n, offs, nbr, s.kernel,
                              s.dim, s.eta, NEWTON_TOL, NEWTON_MAXIT, s.grad_h, h, om, fl)

    def forces():
        sph.momentum_rhs(e.pos, e.vel, e.V, e.h, e.l, e.om, p, c, n, offs, nbr, s.kernel, s.dim, s.alpha, s.beta,
                         np.zeros(n), np.zeros((n, 2)), e.geo.gt, False, e.geo.ginv, np.empty((n, 2)), np.empty(n))

    def build():
        neighbour_list(e.pos, rad, n, e.pos, grid, est, eng._scan_buf)

    items = {"gather floor, heights": lambda: g_h(pk_h, offs, nbr, out),
             "gather floor, forces": lambda: g_f(pk_f, offs, nbr, out),
             "kernel, heights (one sum)": heights, "kernel, forces": forces, "list build": build}
    res = {}
    for threads in (1, 2):
        numba.set_num_threads(threads)
        for name, f in items.items():
            f()
            ts = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                f()
                ts.append(time.perf_counter() - t0)
            res.setdefault(name, {})[threads] = 1e9 * float(np.median(ts)) / nbr.size  # ns per list entry
    return {"particles": n, "entries_per_row": entries, "pairs_in_support_per_row": inside,
            "sums_per_solve": solves, "evaluations_per_step": len(eng.b_tab),
            "builds_per_step": builds_per_step, "ns_per_entry": res, "repeats": repeats}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100000)
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    m = measure(args.n, args.repeats)
    m["date"] = time.strftime("%Y-%m-%d")
    ns, ev, sps = m["ns_per_entry"], m["evaluations_per_step"], m["sums_per_solve"]
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    (res / "floor.json").write_text(json.dumps(m, indent=1))

    def per_step(kind, entries, th, build=False):
        """ns per particle-step of the sums (and the builds) at this many entries per row."""
        t = ev * entries * (ns[f"{kind}, heights" + (" (one sum)" if kind == "kernel" else "")][th] * sps
                            + ns[f"{kind}, forces"][th])
        return t + (m["builds_per_step"] * entries * ns["list build"][th] if build else 0.0)

    lines = [f"# Floor of the default 2D scheme's cost ({m['date']})", "",
             "`python benchmarks/floor.py` (see its docstring): one-phase disordered dam break of "
             f"benchmarks/throughput.py, {m['particles']:,} particles, after its warm-up; RK4 "
             f"({ev} evaluations per step), {m['builds_per_step']:g} list builds per step, "
             f"{m['entries_per_row']:.1f} list entries per row of which {m['pairs_in_support_per_row']:.1f} "
             f"inside the supports, {sps:.3f} height sums per Newton solve. Median of {m['repeats']} runs.", "",
             "| per list entry (ns) | 1 thread | 2 threads |", "|---|---|---|"]
    lines += [f"| {name} | {v[1]:.2f} | {v[2]:.2f} |" for name, v in ns.items()]
    lines += ["", "Per particle-step: evaluations x entries x (height sum x sums/solve + force sum), "
              "+ builds x entries x build; the ceiling is 1 / that, with nothing else costing anything.", "",
              "| what | entries per row | 1 thread: ns/particle-step | updates/s | 2 threads: ns/particle-step | "
              "updates/s |", "|---|---|---|---|---|---|"]
    for label, kind, entries, build in (
            ("gather floor, list as built", "gather floor", m["entries_per_row"], False),
            ("gather floor, no margin", "gather floor", m["pairs_in_support_per_row"], False),
            ("kernels, list as built", "kernel", m["entries_per_row"], False),
            ("kernels, no margin", "kernel", m["pairs_in_support_per_row"], False),
            ("kernels and builds, list as built", "kernel", m["entries_per_row"], True)):
        a, b = per_step(kind, entries, 1, build), per_step(kind, entries, 2, build)
        lines.append(f"| {label} | {entries:.1f} | {a:.0f} | {1e9 / a:.3g} | {b:.0f} | {1e9 / b:.3g} |")
    lines += ["", "Compare benchmarks/results/throughput.md (the same scene, whole steps)."]
    (res / "floor.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
