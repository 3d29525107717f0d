"""Throughput of the engine in 2D, 1,000 to 1,000,000 particles: particle
updates per second, wall time per step split by stage, peak memory per
particle, one thread against two.

    python benchmarks/throughput.py [--sizes 1000 10000 100000 1000000] [--steps 10] [--threads 1 2]
                                    [--layouts lattice disordered]

The scene: a flat-bed dam break, a square column 1 m deep released at rest
(one phase: water; two phases: solid and water with Anderson drag, Coulomb
30 deg), Wendland C2 at eta 2 (the 2D defaults), RK4 at the CFL step the
engine takes (numerics.cfl 1.0). Two layouts: ``lattice``, the particles as
set up (a square lattice, on which every branch of the sums is predictable
and the bulk's smoothing lengths are equal), and ``disordered``, each
particle moved by up to 0.2 dx in x and y (uniform), as particles are once
a flow has run: what a real run costs. Each (layout, size, phases, threads)
runs in its own process (so its peak RSS is its own): the case is lowered,
the engine built and run for a few warm-up steps (JIT cache loaded,
neighbour bounds settled), then ``steps`` steps are timed with the engine's
stage clock (engine.StageClock). Particle updates per second count every
phase's particles: particles x steps / wall time. Memory: peak RSS of the
process minus that of the same process after importing and compiling (a run
of 400 particles), per particle. Also recorded: the neighbour sums per
Newton solve of the heights (``sums_per_solve``, from a counting replay of
the last timed step's solves). Writes benchmarks/results/throughput.{json,md}.
The machine is shared (2 cores): ratios within one run are what to read.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def case(n_target: int, phases: int) -> dict:
    """A square column of about n_target particles per phase."""
    side = 10.0
    dx = side / math.sqrt(n_target)
    ph = {"fluid": {"density": 1000.0}}
    heights = {"h_s": 0.0, "h_w": 1.0}
    extra = {}
    if phases == 2:
        ph["solid"] = {"density": 2000.0, "basal": {"law": "coulomb", "friction_angle_deg": 30.0}}
        heights = {"h_s": 0.4, "h_w": 0.6}
        extra["drag"] = {"law": "anderson", "terminal_velocity": 1e-2, "exponent": 1.0}
    return dict(dimension=2, phases=ph, **extra,
                initial=[dict(region=dict(shape="rectangle", x_min=-side / 2, x_max=side / 2, y_min=-side / 2,
                                          y_max=side / 2), **heights)],
                numerics=dict(particle_spacing=dx), time=dict(end=100.0))


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


LAYOUTS = ("lattice", "disordered")
JITTER = 0.2  # the disordered layout: each particle moved by up to this times dx in x and y


def _sums_counter():
    """A jitted replay of sph._height_row's Newton iteration that counts its
    neighbour sums (the engine's own kernel does not count)."""
    import math

    from numba import njit, prange

    from debrisflow.numerics.sph import _own_sums, newton_l

    @njit(parallel=True)
    def count(pos, V, l, l_cap, l_list, n, offs, nbr, kernel, dim, eta, tol, maxit, out):
        taylor = math.sqrt(tol)
        for i in prange(n):
            li = l[i]
            target = V[i] * eta**dim
            cap = min(l_cap[i], l_list[i])
            c = 0
            for _ in range(maxit):
                sums = _own_sums(i, li, pos, V, offs, nbr, kernel, dim)
                c += 1
                lnew = newton_l(li, sums[0], sums[1], V[i], target, eta, dim, cap)
                if abs(lnew - li) <= taylor * li:
                    break
                li = lnew
            out[i] = c
    return count


def sums_per_solve(count, step):
    """Run ``step()`` with each Newton solve of the heights replayed first by
    ``count`` (from _sums_counter); the mean neighbour sums per solve (None
    if it made none)."""
    import numpy as np

    from debrisflow.numerics import sph

    solves = []
    heights = sph.summation_heights

    def counted(pos, V, l, l_cap, l_list, nreal, offs, nbr, kernel, dim, eta, tol, maxit, *rest):
        out = np.zeros(nreal, dtype=np.int64)
        count(pos, V, l.copy(), l_cap, l_list, nreal, offs, nbr, kernel, dim, eta, tol, maxit, out)
        solves.append(float(out.mean()))
        return heights(pos, V, l, l_cap, l_list, nreal, offs, nbr, kernel, dim, eta, tol, maxit, *rest)

    sph.summation_heights = counted
    try:
        step()
    finally:
        sph.summation_heights = heights
    return float(np.mean(solves)) if solves else None


def one(n_target: int, phases: int, threads: int, steps: int, layout: str) -> dict:
    """Run in this process and return the measurements."""
    import numba
    import numpy as np

    from debrisflow.config.schema import Case
    from debrisflow.engine import Engine, StageClock
    from debrisflow.setup import lower

    numba.set_num_threads(threads)

    def engine_for(n):
        eng = Engine(lower(Case.model_validate(case(n, phases))))
        if layout == "disordered":
            dx = 10.0 / math.sqrt(n)
            for i, k in enumerate(eng.names):
                eng.pos[k] += JITTER * dx * np.random.default_rng(7 + i).uniform(-1.0, 1.0, eng.pos[k].shape)
        return eng

    def advance(eng, k):
        for _ in range(k):
            ev = eng.evaluate(eng.pos, eng.vel)
            eng.advance(ev, eng.dt_cfl(ev))

    small = engine_for(400)
    advance(small, 3)  # compile / load every kernel
    count = _sums_counter()
    base = rss_mb()
    eng = engine_for(n_target)
    n = sum(eng.V[k].size for k in eng.names)
    advance(eng, 3)
    eng.clock = StageClock()
    t0 = time.perf_counter()
    advance(eng, steps)
    wall = time.perf_counter() - t0
    stages = {k: v / steps for k, v in eng.clock.total.items()}
    peak = rss_mb()
    solves = sums_per_solve(count, lambda: advance(eng, 1))  # one more step, untimed
    return {"target": n_target, "phases": phases, "threads": threads, "layout": layout, "particles": n,
            "steps": steps, "wall_s": wall, "per_step_s": wall / steps, "updates_per_s": n * steps / wall,
            "ns_per_particle_step": 1e9 * wall / (n * steps),
            "stages_per_step_s": stages,
            "sums_per_solve": solves,
            "peak_rss_mb": peak, "rss_above_base_mb": peak - base,
            "bytes_per_particle": (peak - base) * 1024 * 1024 / n}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[1000, 10000, 100000, 1000000])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--phases", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--layouts", nargs="*", choices=LAYOUTS, default=list(LAYOUTS))
    ap.add_argument("--one", nargs=4, metavar=("N", "PHASES", "THREADS", "LAYOUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        n, phases, threads, layout = args.one
        print(json.dumps(one(int(n), int(phases), int(threads), args.steps, layout)))
        return
    rows = []
    for layout in args.layouts:
        for phases in args.phases:
            for n in args.sizes:
                for th in args.threads:
                    steps = max(3, min(args.steps, int(args.steps * 100000 / max(n, 1)) or 3))
                    out = subprocess.run([sys.executable, __file__, "--one", str(n), str(phases), str(th), layout,
                                          "--steps", str(steps)], check=True, capture_output=True, text=True,
                                         env={**os.environ, "NUMBA_NUM_THREADS": str(max(args.threads))})
                    row = json.loads(out.stdout.strip().splitlines()[-1])
                    rows.append(row)
                    print(json.dumps({k: row[k] for k in ("layout", "particles", "phases", "threads", "per_step_s",
                                                          "updates_per_s", "sums_per_solve")}), flush=True)
    res = ROOT / "benchmarks" / "results"
    res.mkdir(parents=True, exist_ok=True)
    old = res / "throughput.json"
    for r in rows:
        r["date"] = time.strftime("%Y-%m-%d")
    if old.is_file():  # keep the rows of other (layout, target, phases, threads), e.g. a separate 10^6 run
        key = lambda r: (r["layout"], r["target"], r["phases"], r["threads"])  # noqa: E731
        done = {key(r) for r in rows}
        # rows without a layout are of the protocol before 2026-12-16 (lattice only, dt capped at 0.01 s)
        rows = [r for r in json.loads(old.read_text())["rows"] if "layout" in r and key(r) not in done] + rows
    rows.sort(key=lambda r: (LAYOUTS.index(r["layout"]), r["phases"], r["target"], r["threads"]))
    old.write_text(json.dumps({"rows": rows}, indent=1))
    stages = ("neighbours", "heights", "interpolation", "forces", "integration", "local_step", "output")
    lines = ["# Throughput, 2D flat-bed dam break", "",
             "`python benchmarks/throughput.py` (shared 2-core machine; one process per row; timed steps after "
             "3 warm-up steps, at the engine's CFL step; rows run separately keep their own date). Updates/s count "
             f"every phase's particles. Layout: `lattice` as set up, `disordered` each particle moved by up to "
             f"{JITTER} dx (what a flow that has run costs). Sums/solve: neighbour sums per Newton solve of the "
             "heights (one more step, replayed).",
             "", "| date | layout | phases | particles | threads | steps | s/step | updates/s | ns/particle-step | "
             "bytes/particle | sums/solve | " + " | ".join(f"{s} (ms/step)" for s in stages) + " |",
             "|" + "---|" * (11 + len(stages))]
    for r in rows:
        st = r["stages_per_step_s"]
        lines.append(f"| {r['date']} | {r['layout']} | {r['phases']} | {r['particles']:,} | {r['threads']} | {r['steps']} | "
                     f"{r['per_step_s']:.4g} | {r['updates_per_s']:.3g} | {r['ns_per_particle_step']:.0f} | "
                     f"{r['bytes_per_particle']:.0f} | {r['sums_per_solve']:.2f} | "
                     + " | ".join(f"{1e3 * st.get(s, 0.0):.3g}" for s in stages) + " |")
    (res / "throughput.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
