"""Work-precision study: error against wall time for the checks with exact
answers (MODEL.md V1, V3, V5, V6), over particle spacing, integrator, CFL,
kernel / smoothing ratio and shock capturing.

    NUMBA_NUM_THREADS=1 python benchmarks/work_precision.py [--repeats 3] [--threads 1]
        [--checks V1 V3 V5 V6] [--settings NAME ...] [--quick] [--fresh]

Design (not the full cross product): a default-centred, one-factor-at-a-time
sweep at every resolution (four or more spacings, halving):

* integrator x CFL: euler at 0.1, ssprk2 at 0.2, 0.4 and 0.65, ssprk3 at 0.6,
  0.8 and 1.1, rk4 at 0.75, 1.0 and 1.4 (CFL_SWEEP: up to each one's stability limit,
  debrisflow.config.schema.CFL_LIMIT, which the schema enforces; rk4 at 1.0
  is the default, chosen from this table: until 2026-12-15 it was ssprk2 at
  0.4);
* kernel / smoothing ratio: cubic_spline and wendland_c2, each at its default
  smoothing ratio for the dimension and at one other;
* shock capturing: Monaghan (alpha 0.5, beta 1, the default), none, and a
  stronger one (alpha 1, beta 2);
* V5 only, the paper's scheme as a baseline: rk4 with every term explicit
  (``numerics.source_terms: explicit``: drag and friction in the explicit
  right-hand side, the time step limited by the drag's stiffness). Skipped,
  with a note, while the schema has no such option.

Timing: for each (check, setting), one warm-up run at the coarsest spacing
(loads the JIT cache for that setting's code paths), then ``repeats`` timed
runs per spacing and the median; a run whose first timed repetition takes
longer than ``--single-above`` seconds is timed once (the budget of the full
study, about 25 minutes on the 2-core machine, does not allow three of every
long run; ``n_timed`` in the rows says which). ``wall_s`` is the engine loop
(``RunStats.wall_time``); ``wall_total_s`` adds validation and set-up.
Unstable settings are cut off at 4x the default's steps (scaled by the CFL
and smoothing ratio) and marked failed.

Errors of the depth against the exact answer, with the particle weights
``dx = V / h`` of the tests (plan area in 2D), over the window the tests
compare (V3: rarefaction, front and 5 m of plateau; the others: all
particles): L1 = sum |h - he| dx / sum he dx; L2 = sqrt(sum (h - he)^2 dx /
sum he^2 dx); max = max |h - he| / max he. On V5 these are of the flow depth
at the fluid particles (the README's headline figure); the solid particles'
depth error and the h_s, h_w errors are kept as well.

Writes benchmarks/results/work_precision.{csv,json,md,png}. A run with a
subset of checks or settings merges its rows into the existing JSON
(replacing the (check, setting) pairs it ran) unless --fresh; --quick (a
smoke run) writes to /tmp/work_precision_quick unless --output-dir is given.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import platform
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from debrisflow.config.schema import (CFL_LIMIT, DEFAULT_CFL, DEFAULT_INTEGRATOR, DEFAULT_KERNEL,  # noqa: E402
                                      DEFAULT_SMOOTHING_RATIO, Numerics)
from debrisflow.verification.exact import (RIEMANN_41, mangeney, paraboloid, relative_l1, riemann_41,  # noqa: E402
                                           ritter)
from debrisflow.verification.runner import run_dict  # noqa: E402
from test_verification_swe import _ritter_case  # noqa: E402
from test_verification_two_phase import riemann_41_case  # noqa: E402

G = 9.81
RESULTS = ROOT / "benchmarks" / "results"
BASELINE = "rk4 explicit (paper)"


# ------------------------------------------------------------------ the cases
def v3_case(dx):
    """As tests/test_verification_two_phase.py::test_v3_granular_dam_break_on_incline."""
    return dict(
        dimension=1,
        bed=dict(type="inclined_plane", angle_deg=22.0),
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=21.0))),
        initial=[dict(region=dict(shape="interval", x_min=-50.0, x_max=0.0), h_s=1.0, h_w=0.0)],
        numerics=dict(particle_spacing=dx),
        time=dict(end=5.0),
    )


def v6_case(dx):
    """As the v6_run fixture of tests/test_verification_2d.py."""
    return dict(
        dimension=2,
        phases=dict(fluid=dict(density=1000.0)),
        initial=[dict(region=dict(shape="disk", center=[0.0, 0.0], radius=1.0), h_s=0.0, h_w=1.0,
                      profile="paraboloid")],
        numerics=dict(particle_spacing=dx),
        time=dict(end=0.5),
    )


def _norms(h, he, w, mask=None):
    h, he, w = np.asarray(h, float), np.asarray(he, float), np.asarray(w, float)
    if mask is not None:
        h, he, w = h[mask], he[mask], w[mask]
    d = h - he
    return dict(L1=float(np.sum(np.abs(d) * w) / np.sum(he * w)),
                L2=float(math.sqrt(np.sum(d * d * w) / np.sum(he * he * w))),
                max=float(np.max(np.abs(d)) / np.max(he)))


def err_v1(snap):
    f = snap.phases["fluid"]
    h, V = f["height"], f["volume"]
    return _norms(h, ritter(f["position"][:, 0], snap.time)[0], V / h)


def err_v3(snap):
    f = snap.phases["solid"]
    s, h, V = f["surface_position"][:, 0], f["height"], f["volume"]
    t, th = snap.time, math.radians(22.0)
    m = G * math.sin(th) - G * math.cos(th) * math.tan(math.radians(21.0))
    window = s - 0.5 * m * t * t > -math.sqrt(G * math.cos(th)) * t - 5.0
    return _norms(h, mangeney(s, t)[0], V / h, window)


def err_v5(snap):
    p = RIEMANN_41
    out = {}
    for phase, frac in (("fluid", lambda n: n), ("solid", lambda n: 1 - n)):
        f = snap.phases[phase]
        x = f["position"][:, 0]
        he, ne = riemann_41(x, snap.time)
        hd, dx = f["flow_depth"], f["volume"] / f["height"]
        nrm = _norms(hd, he, dx)
        if phase == "fluid":
            out.update(nrm)
        out[f"L1_h_at_{phase}"] = nrm["L1"]
        out[f"L1_h{phase[0]}"] = relative_l1(f["height"], he * frac(ne), f["volume"])
        w = (x > p["shock"] * snap.time - 0.5) & (x < p["contact"] * snap.time - 0.2)
        out[f"overshoot_{phase}"] = float(hd[w].max() / p["h_star_L"] - 1) if w.any() else float("nan")
    return out


def err_v6(snap):
    f = snap.phases["fluid"]
    r = np.hypot(f["position"][:, 0], f["position"][:, 1])
    h, V = f["height"], f["volume"]
    return _norms(h, paraboloid(r, snap.time)[0], V / h)


CHECKS = {
    "V1": dict(title="V1 Ritter dam break (1D, t = 1 s)", dim=1, target=1e-3,
               build=lambda dx: _ritter_case(round(10.0 / dx)), err=err_v1,
               spacings=[10 / 200, 10 / 400, 10 / 800, 10 / 1600], resolution="particles in the 10 m reservoir"),
    "V3": dict(title="V3 granular dam break on a 22 deg incline (1D, t = 5 s)", dim=1, target=2e-3,
               build=v3_case, err=err_v3, spacings=[0.2, 0.1, 0.05, 0.025],
               resolution="particles in the 50 m reservoir"),
    "V5": dict(title="V5 two-phase Riemann problem, paper 4.1 (1D, t = 2 s)", dim=1, target=2e-3,
               build=lambda dx: riemann_41_case(dx=dx), err=err_v5, spacings=[0.08, 0.04, 0.02, 0.01],
               resolution="particles per phase"),
    "V6": dict(title="V6 radial paraboloid (2D, t = 0.5 s)", dim=2, target=1e-2, max_particles=20000,
               build=v6_case, err=err_v6, spacings=[0.2, 0.1, 0.05, 0.025], default_only=[0.0125],
               resolution="particles"),
}
QUICK_SPACINGS = {"V1": [10 / 200, 10 / 400], "V3": [0.2, 0.1], "V5": [0.08, 0.04], "V6": [0.2, 0.1]}
QUICK_SETTINGS = ["default", "euler cfl0.1", "ssprk3 cfl1.1", "wendland_c2 eta1.3", "viscosity none", BASELINE]
#: CFL numbers per integrator, up to each one's stability limit (schema.CFL_LIMIT)
CFL_SWEEP = {"euler": (0.1,), "ssprk2": (0.2, 0.4, 0.65), "ssprk3": (0.6, 0.8, 1.1), "rk4": (0.75, 1.0, 1.4)}


def settings_for(check):
    """[(name, group, numerics overrides)] of the one-factor-at-a-time design."""
    dim = CHECKS[check]["dim"]
    out = [("default", "default", {})]
    for integ, cfls in CFL_SWEEP.items():
        for cfl in cfls:
            if (integ, cfl) != (DEFAULT_INTEGRATOR, DEFAULT_CFL[DEFAULT_INTEGRATOR]):
                out.append((f"{integ} cfl{cfl}", "integrator", dict(integrator=integ, cfl=cfl)))
    other_eta = {("cubic_spline", 1): 1.2, ("wendland_c2", 1): 1.0,
                 ("cubic_spline", 2): 1.5, ("wendland_c2", 2): 1.6}
    for kern in ("cubic_spline", "wendland_c2"):
        for eta in (DEFAULT_SMOOTHING_RATIO[(kern, dim)], other_eta[(kern, dim)]):
            if kern == DEFAULT_KERNEL[dim] and eta == DEFAULT_SMOOTHING_RATIO[(kern, dim)]:
                continue  # that is the default
            out.append((f"{kern} eta{eta}", "kernel", dict(kernel=kern, smoothing_ratio=eta)))
    out.append(("viscosity none", "viscosity", dict(viscosity=dict(type="none"))))
    out.append(("viscosity strong (alpha 1, beta 2)", "viscosity",
                dict(viscosity=dict(type="monaghan", alpha=1.0, beta=2.0))))
    if check == "V5":
        out.append((BASELINE, "baseline", dict(integrator="rk4", source_terms="explicit")))
    return out


def baseline_available():
    return "source_terms" in Numerics.model_fields


def describe(check, over):
    """The settings in force (integrator, cfl, kernel, eta, viscosity, source terms)."""
    dim = CHECKS[check]["dim"]
    kern = over.get("kernel", DEFAULT_KERNEL[dim])
    visc = over.get("viscosity", dict(type="monaghan", alpha=0.5, beta=1.0))
    vs = "none" if visc["type"] == "none" else f"monaghan {visc.get('alpha', 0.5)}/{visc.get('beta', 1.0)}"
    integ = over.get("integrator", DEFAULT_INTEGRATOR)
    return dict(integrator=integ, cfl=over.get("cfl", DEFAULT_CFL[integ]), kernel=kern,
                eta=over.get("smoothing_ratio", DEFAULT_SMOOTHING_RATIO[(kern, dim)]), viscosity=vs,
                source_terms=over.get("source_terms", "implicit"))


# ------------------------------------------------------------------ running
def make_case(check, dx, over, threads, max_steps=None, end=None):
    case = CHECKS[check]["build"](dx)
    case["numerics"].update(over)
    case["numerics"]["threads"] = threads
    if max_steps is not None:
        case["time"]["max_steps"] = int(max_steps)
    if end is not None:
        case["time"]["end"] = end
    return case


def timed(case, repeats, single_above):
    walls, totals, runs = [], [], []
    for i in range(repeats):
        t0 = time.perf_counter()
        run = run_dict(case)
        totals.append(time.perf_counter() - t0)
        walls.append(run.stats.wall_time)
        runs.append(run)
        if run.stats.status != "complete" or (i == 0 and walls[0] > single_above):
            break
    med = statistics.median(walls)
    pick = runs[min(range(len(walls)), key=lambda j: abs(walls[j] - med))]
    return pick, med, statistics.median(totals), walls


def measure(check, name, group, over, dx, args, max_steps):
    case = make_case(check, dx, over, args.threads, max_steps)
    run, wall, total, walls = timed(case, args.repeats, args.single_above)
    st = run.stats
    n = sum(st.particles.values())
    row = dict(check=check, setting=name, group=group, **describe(check, over), dx=dx, particles=n,
               particles_per_phase=max(st.particles.values()), steps=st.steps, status=st.status,
               message=st.message[:200], end_time=st.end_time, wall_s=wall, wall_total_s=total,
               n_timed=len(walls), wall_all_s=walls, updates_per_s=n * st.steps / wall if wall > 0 else None,
               stage_times={k: v for k, v in st.stage_times.items()}, date=time.strftime("%Y-%m-%d %H:%M"))
    try:
        e = CHECKS[check]["err"](run.last)
    except Exception as exc:  # a failed run's last state may be unusable
        e = dict(L1=float("nan"), L2=float("nan"), max=float("nan"), error_note=str(exc)[:100])
    row.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in e.items()})
    if st.status != "complete":
        row["valid"] = False
    else:
        row["valid"] = all(row.get(k) is not None for k in ("L1", "L2", "max"))
    return row


def run_check(check, args, only):
    spec = CHECKS[check]
    spacings = QUICK_SPACINGS[check] if args.quick else spec["spacings"]
    extra = [] if args.quick else spec.get("default_only", [])
    rows, default_steps = [], {}
    for name, group, over in settings_for(check):
        if only and name not in only:
            continue
        if group == "baseline" and not baseline_available():
            print(f"[{check}] NOTE: skipping '{name}': numerics.source_terms is not in "
                  "debrisflow/config/schema.py yet (rerun with --checks V5 once it is)", flush=True)
            continue
        # the baseline's step is set by the drag, not dx (~16,500 steps at any
        # spacing): its three coarsest spacings span the default's errors
        sp = spacings[:1] if group == "baseline" and args.quick else spacings[:3] if group == "baseline" else spacings
        sp = sp + (extra if name == "default" else [])
        # warm-up at the coarsest spacing: loads this setting's compiled code
        warm_end = 0.05 if group == "baseline" else None
        run_dict(make_case(check, sp[0], over, args.threads, end=warm_end))
        d = describe(check, over)
        for dx in sp:
            cap = None
            if group != "baseline" and name != "default" and dx in default_steps:
                dd = describe(check, {})
                cap = 4 * default_steps[dx] * (dd["cfl"] / d["cfl"]) * max(1.0, dd["eta"] / d["eta"]) + 200
            row = measure(check, name, group, over, dx, args, cap)
            if name == "default":
                default_steps[dx] = row["steps"]
            rows.append(row)
            l1 = row["L1"]
            print(f"[{check}] {name:38s} dx={dx:<8.5g} N={row['particles']:<6d} steps={row['steps']:<6d} "
                  f"wall={row['wall_s']:7.2f}s x{row['n_timed']} L1={'nan' if l1 is None else f'{l1:.3e}'} "
                  f"{row['status']}", flush=True)
    return rows


# ------------------------------------------------------------------ analysis
def fit_rate(rows, key="L1", finest=None):
    """-slope of log(err) against log(dx) (least squares) over the valid rows
    (the ``finest`` few only, if given); None below 3 points."""
    pts = sorted([(r["dx"], r[key]) for r in rows if r["valid"] and r.get(key) and r[key] > 0])
    if finest:
        pts = pts[:finest]
    if len(pts) < 3:
        return None
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    return float(np.polyfit(x, y, 1)[0])


def meets(r):
    """Whether a row reaches the README's accuracy target of its check."""
    spec = CHECKS[r["check"]]
    if not r["valid"] or r["L1"] is None:
        return False
    if r["particles"] > spec.get("max_particles", 10**12):
        return False
    if r["check"] == "V5":  # as the test: h at both phases' particles, h_s and h_w
        return (r["L1_h_at_fluid"] <= 2e-3 and r["L1_h_at_solid"] <= 2e-3
                and r["L1_hs"] <= 5e-3 and r["L1_hf"] <= 5e-3)
    return r["L1"] <= spec["target"]


def _curve(rows):
    """(log L1, log wall) of a setting's valid rows, sorted by error."""
    pts = sorted((math.log(r["L1"]), math.log(r["wall_s"])) for r in rows if r["valid"] and r["L1"])
    return [p[0] for p in pts], [p[1] for p in pts]


def wall_at_error(rows, err):
    """Wall time at L1 error ``err`` on the piecewise-linear log-log error-vs-wall
    curve of ``rows``; None if err is outside the errors the rows span."""
    le, lw = _curve(rows)
    t = math.log(err)
    if len(le) < 2 or not le[0] <= t <= le[-1]:
        return None
    return float(math.exp(np.interp(t, le, lw)))


def baseline_ratio(rows):
    """At equal V5 L1 error, baseline wall / default wall. Where the default's
    errors span a baseline row's error, the default's curve is interpolated
    there (log-log, piecewise linear); where the baseline's errors span a
    default row's error, the other way round. Without overlap: both curves
    fitted as power laws wall = C L1^-q (least squares in log-log) and
    compared at the baseline's errors (marked extrapolated)."""
    d = [r for r in rows if r["check"] == "V5" and r["setting"] == "default" and r["valid"]]
    b = [r for r in rows if r["check"] == "V5" and r["setting"] == BASELINE and r["valid"]]
    out = []
    for r in b:
        w = wall_at_error(d, r["L1"])
        if w:
            out.append(dict(L1=r["L1"], how="default interpolated at the baseline's error", dx_b=r["dx"],
                            dx_d=None, base_wall=r["wall_s"], default_wall=w, ratio=r["wall_s"] / w))
    for r in d:
        w = wall_at_error(b, r["L1"])
        if w:
            out.append(dict(L1=r["L1"], how="baseline interpolated at the default's error", dx_b=None,
                            dx_d=r["dx"], base_wall=w, default_wall=r["wall_s"], ratio=w / r["wall_s"]))
    if not out and len(d) >= 2 and len(b) >= 2:
        fits = []
        for rs in (d, b):
            le, lw = _curve(rs)
            fits.append(np.polyfit(le, lw, 1))
        for r in b:
            t = math.log(r["L1"])
            w = float(math.exp(np.polyval(fits[0], t)))
            out.append(dict(L1=r["L1"], how="extrapolated: power-law fits of both curves", dx_b=r["dx"], dx_d=None,
                            base_wall=r["wall_s"], default_wall=w, ratio=r["wall_s"] / w))
    return sorted(out, key=lambda x: -x["L1"])


def fmt(x, f="{:.2e}"):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)


def summary(rows, meta):
    lines = [f"# Work-precision study ({meta['date']}; `python benchmarks/work_precision.py`)", "",
             f"{meta['threads']} thread(s) (NUMBA_NUM_THREADS={meta['numba_threads']}), median of {meta['repeats']} "
             f"timed runs after a warm-up (runs above {meta['single_above']} s timed once; `n_timed` in the CSV); "
             f"wall = engine loop (`RunStats.wall_time`). Run time of the study: {meta['runtime']}. "
             "The machine is shared (2 cores, other jobs running): compare within a check, and read the "
             "fastest settings within about 20 % as ties.", "",
             "Errors of the depth against the exact answer, weights dx = V/h (plan area in 2D) as in the tests: "
             "L1 = sum |h - he| dx / sum he dx (the tests' and README's figure), L2 = sqrt(sum (h - he)^2 dx / "
             "sum he^2 dx), max = max |h - he| / max he; over the tests' window (V3: rarefaction, front and "
             "5 m of plateau; else everything). V5: the flow depth at the fluid particles; max errors at a "
             "shock are O(the jump) at any resolution and do not converge. Rate = -slope of log error "
             "against log particle spacing (least squares over the valid resolutions; in 2D the particle count "
             "grows as dx^-2). Design: one factor at a time around the defaults (RK4, CFL 1.0, cubic "
             "spline eta 1.0 in 1D / Wendland C2 eta 2.0 in 2D, Monaghan alpha 0.5 beta 1), each "
             "integrator at CFL numbers up to its stability limit ("
             + ", ".join(f"{k} {v:g}" for k, v in CFL_LIMIT.items()) + "; settings above it, run before the "
             "limits were lowered to what V1 shows here, are marked and left out of the cheapest). "
             + (meta["relabelled"] + ". " if meta.get("relabelled") else "") + "Runs that fail (unstable: cut at 4x the default's steps, or "
             "non-finite) are marked `failed` and left out of fits and targets.", ""]
    for check, spec in CHECKS.items():
        rs = [r for r in rows if r["check"] == check]
        if not rs:
            continue
        names = list(dict.fromkeys(r["setting"] for r in rs))
        dxs = sorted({r["dx"] for r in rs}, reverse=True)
        cell = {(r["setting"], r["dx"]): r for r in rs}
        lines += [f"## {spec['title']}", "",
                  f"Target (README, Accuracy): L1 <= {spec['target']:g}"
                  + (" of h at both phases' particles, h_s and h_w <= 5e-3" if check == "V5" else "")
                  + (f", with at most {spec['max_particles']:,} particles" if "max_particles" in spec else "")
                  + ". Cells: L1 / wall (s); `*` meets the target.", ""]
        npart = {dx: next((cell[(n, dx)]["particles_per_phase"] for n in names if (n, dx) in cell), 0) for dx in dxs}
        hdr = ("| setting | rate L1 | rate L1, 3 finest | rate L2 | rate max | "
               + " | ".join(f"dx {dx:g} ({npart[dx]:,})" for dx in dxs) + " |")
        lines += [f"Columns: particle spacing (m) and {spec['resolution']}.", "", hdr,
                  "|" + "---|" * (5 + len(dxs))]
        for n in names:
            sr = [r for r in rs if r["setting"] == n]
            cells = []
            for dx in dxs:
                r = cell.get((n, dx))
                if r is None:
                    cells.append("")
                elif not r["valid"]:
                    cells.append(f"failed ({r['wall_s']:.2f} s)")
                else:
                    cells.append(f"{r['L1']:.2e} / {r['wall_s']:.2f}{' *' if meets(r) else ''}")
            above = sr[0]["cfl"] > CFL_LIMIT[sr[0]["integrator"]]
            label = f"{n} (above the limit: refused)" if above else n
            lines.append(f"| {label} | {fmt(fit_rate(sr), '{:.2f}')} | {fmt(fit_rate(sr, finest=3), '{:.2f}')} | "
                         f"{fmt(fit_rate(sr, 'L2'), '{:.2f}')} | {fmt(fit_rate(sr, 'max'), '{:.2f}')} | "
                         + " | ".join(cells) + " |")
        ok = sorted([r for r in rs if meets(r) and r["cfl"] <= CFL_LIMIT[r["integrator"]]], key=lambda r: r["wall_s"])
        lines.append("")
        if ok:
            best = ok[0]
            lines.append(f"**Cheapest setting reaching the target: {best['setting']}** at dx = {best['dx']:g} "
                         f"({best['particles_per_phase']:,} {spec['resolution']}): L1 {best['L1']:.2e}, "
                         f"{best['wall_s']:.2f} s, {best['steps']} steps.")
            others = [f"{r['setting']} at dx {r['dx']:g} ({r['wall_s']:.2f} s, L1 {r['L1']:.2e})" for r in ok[1:4]]
            if others:
                lines.append("Next: " + "; ".join(others) + ".")
            dflt = [r for r in ok if r["setting"] == "default"]
            if dflt and dflt[0] is not best:
                lines.append(f"The default reaches it at dx = {dflt[0]['dx']:g} in {dflt[0]['wall_s']:.2f} s "
                             f"({dflt[0]['wall_s'] / best['wall_s']:.2f} x the cheapest).")
        else:
            lines.append("No setting reaches the target at these resolutions.")
        # the default's stage split at its finest resolution
        d = [r for r in rs if r["setting"] == "default" and r["valid"]]
        if d:
            r = min(d, key=lambda r: r["dx"])
            tot = sum(r["stage_times"].values()) or 1.0
            parts = ", ".join(f"{k} {100 * v / tot:.0f} %" for k, v in sorted(r["stage_times"].items(),
                                                                          key=lambda kv: -kv[1]) if v > 0.005 * tot)
            lines.append(f"Default at dx = {r['dx']:g}: {r['particles']:,} particles, {r['steps']} steps, "
                         f"{r['updates_per_s']:.3g} particle steps/s; stages: {parts}.")
        bad = [r for r in rs if not r["valid"]]
        if bad:
            lines.append("Failed: " + "; ".join(f"{r['setting']} at dx {r['dx']:g} ({r['status']}: "
                                                 f"{r['message'][:80]})" for r in bad) + ".")
        lines.append("")
        if check == "V5":
            lines += baseline_lines(rows)
    lines += ["Data: `work_precision.csv` / `.json` (every run: settings, particles, steps, wall times, "
              "particle steps/s, L1/L2/max errors, V5's per-phase errors and overshoot, stage times); "
              "figure `work_precision.png` (L1 error against wall time, one panel per check).", ""]
    return lines


def baseline_lines(rows):
    if not any(r["check"] == "V5" and r["setting"] == BASELINE for r in rows):
        note = ("not measured: `numerics.source_terms` is not in the schema yet" if not baseline_available() else
                "not measured in this run: rerun `python benchmarks/work_precision.py --checks V5 "
                "--settings default \"rk4 explicit (paper)\"`")
        return [f"**Baseline, the paper's scheme** (rk4, drag and friction explicit, dt limited by the drag): {note}.",
                ""]
    out = ["**Baseline, the paper's scheme** (rk4 with drag and friction in the explicit right-hand side, dt "
           "limited by the drag's stiffness) against the default, at equal L1 error of h. Where the default's "
           "errors span a baseline run's error, the default's wall time there is read off its error-vs-wall "
           "curve (piecewise linear in log-log between resolutions); where the baseline's errors span a "
           "default run's error, the baseline's curve is read the same way; ratio = baseline wall / default "
           "wall at that error.", "",
           "| L1 of h | how | baseline wall (s) | default wall (s) | ratio |", "|---|---|---|---|---|"]
    ratios = baseline_ratio(rows)
    if not ratios:
        out.append("| - | the two curves' errors do not overlap and there are too few points to extrapolate | | | |")
    for x in ratios:
        at = f" (baseline dx {x['dx_b']:g})" if x["dx_b"] else f" (default dx {x['dx_d']:g})"
        out.append(f"| {x['L1']:.2e} | {x['how']}{at} | {x['base_wall']:.2f} | {x['default_wall']:.2f} | "
                   f"{x['ratio']:.1f} |")
    b = [r for r in rows if r["check"] == "V5" and r["setting"] == BASELINE]
    if b:
        out += ["", "Baseline runs: " + "; ".join(
            f"dx {r['dx']:g}: {r['steps']} steps (dt {r['end_time'] / max(r['steps'], 1):.2g} s mean), "
            f"L1 {fmt(r['L1'])}, {r['wall_s']:.1f} s" for r in sorted(b, key=lambda r: -r["dx"])) + "."]
    return out + [""]


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    checks = [c for c in CHECKS if any(r["check"] == c for r in rows)]
    if not checks:
        return
    ncol = 2 if len(checks) > 1 else 1
    nrow = math.ceil(len(checks) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(7.5 * ncol, 5.6 * nrow), squeeze=False)
    icol = {"euler": "tab:blue", "ssprk2": "tab:green", "ssprk3": "tab:orange", "rk4": "tab:purple"}
    imark = ["v", "o", "^"]  # by position in CFL_SWEEP
    handles = {}
    for ax, check in zip(axes.flat, checks):
        rs = [r for r in rows if r["check"] == check and r["valid"]]
        for n in dict.fromkeys(r["setting"] for r in rs):
            sr = sorted([r for r in rs if r["setting"] == n], key=lambda r: -r["dx"])
            g = sr[0]["group"]
            if n == "default":
                kw = dict(color="k", lw=2.5, marker="o", zorder=5)
            elif g == "integrator":
                sweep = CFL_SWEEP[sr[0]["integrator"]]
                mk = imark[sweep.index(sr[0]["cfl"]) % 3] if sr[0]["cfl"] in sweep else "x"
                kw = dict(color=icol[sr[0]["integrator"]], marker=mk, lw=1, ms=5)
            elif g == "kernel":
                own = sr[0]["eta"] == DEFAULT_SMOOTHING_RATIO[(sr[0]["kernel"], CHECKS[check]["dim"])]
                kw = dict(color="tab:brown" if sr[0]["kernel"] == "cubic_spline" else "tab:olive", ls="--",
                          marker="s", lw=1, ms=4, mfc=None if own else "none")
            elif g == "viscosity":
                kw = dict(color="tab:gray" if "none" in n else "tab:cyan", ls=":", marker="D", lw=1.2, ms=4)
            else:
                kw = dict(color="tab:red", lw=2.5, marker="*", ms=10)
            (h,) = ax.loglog([r["wall_s"] for r in sr], [r["L1"] for r in sr], label=n, **kw)
            handles.setdefault(n, h)
        ax.axhline(CHECKS[check]["target"], color="r", lw=0.8, ls="--")
        ax.set_title(CHECKS[check]["title"], fontsize=10)
        ax.set_xlabel("wall time of the engine loop (s), 1 thread")
        ax.set_ylabel("relative L1 error of h")
        ax.grid(True, which="both", alpha=0.3)
    for ax in list(axes.flat)[len(checks):]:
        ax.axis("off")
    fig.legend(list(handles.values()), list(handles.keys()), loc="center right", fontsize=7.5, frameon=False)
    fig.tight_layout(rect=(0, 0, 0.8, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


CSV_KEYS = ["check", "setting", "group", "integrator", "cfl", "kernel", "eta", "viscosity", "source_terms", "dx",
            "particles", "particles_per_phase", "steps", "status", "valid", "wall_s", "wall_total_s", "n_timed",
            "updates_per_s", "L1", "L2", "max", "L1_h_at_fluid", "L1_h_at_solid", "L1_hs", "L1_hf",
            "overshoot_fluid", "overshoot_solid", "date"]


def write(rows, meta, outdir):
    outdir.mkdir(parents=True, exist_ok=True)
    stages = sorted({k for r in rows for k in r["stage_times"]})
    fits = [dict(check=c, setting=n, rate_L1=fit_rate(sr), rate_L1_finest3=fit_rate(sr, finest=3),
                 rate_L2=fit_rate(sr, "L2"), rate_max=fit_rate(sr, "max"))
            for c in CHECKS for n in dict.fromkeys(r["setting"] for r in rows if r["check"] == c)
            for sr in [[r for r in rows if r["check"] == c and r["setting"] == n]]]
    (outdir / "work_precision.json").write_text(json.dumps(dict(meta=meta, fits=fits,
                                                                baseline_ratio=baseline_ratio(rows), rows=rows),
                                                           indent=1))
    with open(outdir / "work_precision.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_KEYS + [f"stage_{s}_s" for s in stages] + ["wall_all_s", "message"])
        for r in rows:
            w.writerow([r.get(k, "") for k in CSV_KEYS] + [f"{r['stage_times'].get(s, 0.0):.4g}" for s in stages]
                       + [" ".join(f"{x:.3f}" for x in r["wall_all_s"]), r["message"]])
    (outdir / "work_precision.md").write_text("\n".join(summary(rows, meta)))
    plot(rows, outdir / "work_precision.png")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--checks", nargs="+", default=list(CHECKS), choices=list(CHECKS))
    ap.add_argument("--settings", nargs="+", default=None, help="run only these settings (names as in the table)")
    ap.add_argument("--quick", action="store_true", help="smoke run: two coarse spacings, a few settings, 1 repeat")
    ap.add_argument("--single-above", type=float, default=5.0,
                    help="time a run once if its first timed run takes longer than this (s); default 5")
    ap.add_argument("--fresh", action="store_true", help="do not merge into the existing results")
    ap.add_argument("--output-dir", type=Path, default=None)
    ap.add_argument("--report-only", action="store_true", help="rewrite the csv/md/png from the existing json")
    args = ap.parse_args()
    if args.quick:
        args.repeats = 1
    outdir = args.output_dir or (Path("/tmp/work_precision_quick") if args.quick else RESULTS)
    if args.report_only:
        data = json.loads((outdir / "work_precision.json").read_text())
        write(data["rows"], data["meta"], outdir)
        return
    only = set(args.settings) if args.settings else (set(QUICK_SETTINGS) if args.quick else None)
    if numba.config.NUMBA_NUM_THREADS > max(1, args.threads):
        print(f"note: NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}; set NUMBA_NUM_THREADS={args.threads} "
              "for the published numbers", flush=True)
    if not baseline_available():
        print("note: numerics.source_terms is not in debrisflow/config/schema.py: the paper's explicit baseline "
              "is skipped", flush=True)
    t0 = time.perf_counter()
    new = []
    for check in args.checks:
        new += run_check(check, args, only)
    runtime = time.perf_counter() - t0
    rows = []
    old = outdir / "work_precision.json"
    if old.exists() and not args.fresh:
        ran = {(r["check"], r["setting"]) for r in new}
        rows = [r for r in json.loads(old.read_text())["rows"] if (r["check"], r["setting"]) not in ran]
        prev = json.loads(old.read_text())["meta"]
    else:
        prev = {}
    rows += new
    order = {c: i for i, c in enumerate(CHECKS)}
    setting_order = {c: {n: i for i, (n, _, _) in enumerate(settings_for(c))} for c in CHECKS}
    rows.sort(key=lambda r: (order[r["check"]], setting_order[r["check"]].get(r["setting"], 99), -r["dx"]))
    invocation = dict(command="python benchmarks/work_precision.py " + " ".join(sys.argv[1:]),
                      date=time.strftime("%Y-%m-%d %H:%M"), runtime_s=round(runtime, 1), checks=args.checks)
    runs = prev.get("runs", []) + [invocation]
    rt = "; ".join(f"{r['runtime_s'] / 60:.1f} min (`{r['command']}`, {r['date']})" for r in runs)
    meta = dict(python=platform.python_version(), numba=numba.__version__, threads=args.threads,
                numba_threads=numba.config.NUMBA_NUM_THREADS, machine=platform.machine(),
                date=time.strftime("%Y-%m-%d"), repeats=args.repeats, single_above=args.single_above,
                quick=args.quick, baseline_available=baseline_available(), runs=runs, runtime=rt)
    write(rows, meta, outdir)
    print(f"wrote {outdir}/work_precision.{{csv,json,md,png}} in {runtime:.0f} s", flush=True)


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
