"""The five real DTMs (issue 12): energy bound, energy line, mass, finiteness, cost.

    python benchmarks/real_terrain.py [--spacings 5 2.5] [--resample-spacings 5 2.5]
        [--phis 15 25 35] [--dtms kot wog gar hit ryggfonn] [--threads 2] [--fine]

Runs a dry granular mass (density 2000 kg/m^3, porosity 0, Coulomb friction
phi on the total normal stress, no drag) on each real DTM of ../shared/data
(the AvaFrame paths kot, wog, gar, hit with their release polygons and their
``thickness`` attribute, bed.crs EPSG:31287; Ryggfonn with its release
thickness raster), at each friction angle, with the bed's curvature term on
and off, at each particle spacing (5 and 2.5 m by default; ``--fine`` adds
1.25 m, or give ``--spacings`` explicitly). Each run is made in memory
(verification.runner.run_dict, bed.smoothing auto) and records: particles,
steps, wall time (one run each, after a short warm-up run has loaded the JIT
cache: a single number on a shared machine, good to about 10 %), status,
removed volume, release and final volume, the largest energy excess over the
start heads, the travel angles of the centre of mass and of the particles'
mean path (numerics/energy_line.py) minus phi, the largest speed, whether
every snapshot field was finite and the mass balance.

The resolution-independence check: at phi 25 with curvature on, each DTM
resampled (bilinear, rasterio) to 2.5 m and 10 m cells and pre-smoothed with a
Gaussian of half the particle spacing (scipy, normalised over the valid cells
so that NODATA does not bleed in) into temporary GeoTIFFs; the centre of
mass's travel angle against the DTM as given at the same spacing.

Targets (issue 12): excess <= 0.05 m; centre-of-mass travel angle - phi in
[-1.5, 1.5] deg with curvature off, [-1.5, 3] with it on, where no mass left
the DTM; resampling moves it by <= 0.5 deg; status complete or
stopped_at_rest or left_dtm (the whole mass ran off the DTM: no angle to
check); all outputs finite; final + removed volume = release volume
to 1e-9. Writes benchmarks/results/real_terrain.{json,md} after every run (a
partial table while it runs). Needs ../shared/data; exits with a message
where it is absent. About 40 min at the defaults on the shared 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from debrisflow.io.layout import SUCCESS  # noqa: E402
from debrisflow.verification.runner import run_dict  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
DTMS = ("kot", "wog", "gar", "hit", "ryggfonn")
EXCESS_TOL = 0.05  # m of head
BAND = {False: (-1.5, 1.5), True: (-1.5, 3.0)}  # travel angle - phi (deg), curvature off / on
RESAMPLE_TOL = 0.5  # deg
MASS_TOL = 1e-9  # relative
NODATA = -9999.0


def dtm_file(name: str) -> Path:
    return DATA / ("ryggfonn/dtm.tif" if name == "ryggfonn" else f"avaframe/{name}/dtm.asc")


def case(name, phi, curvature, spacing, dtm=None, end=400.0):
    """The case dict: ``dtm`` replaces the DTM file (a resampled copy)."""
    bed = dict(type="dtm", file=str(dtm or dtm_file(name)), curvature=curvature)
    if name == "ryggfonn":
        region = dict(shape="raster", thickness=str(DATA / "ryggfonn" / "release_thickness.asc"))
    else:
        bed["crs"] = "EPSG:31287"
        region = dict(shape="polygons", file=str(DATA / "avaframe" / name / "release.shp"))
    return dict(
        title=f"{name} phi {phi:g} curvature {'on' if curvature else 'off'} dx {spacing:g}",
        dimension=2,
        bed=bed,
        phases=dict(solid=dict(density=2000.0, basal=dict(law="coulomb", friction_angle_deg=float(phi)),
                               basal_normal_stress="total")),
        initial=[dict(region=region, porosity=0.0)],
        numerics=dict(particle_spacing=float(spacing)),
        time=dict(end=end, snapshot_interval=end / 4),
    )


def measure(c: dict, threads: int) -> dict:
    c = dict(c, numerics=dict(c["numerics"], threads=threads))
    t0 = time.perf_counter()
    try:
        run = run_dict(c)
    except Exception as exc:  # a failure is a result here
        return {"status": "error", "message": f"{type(exc).__name__}: {exc}"[:300],
                "wall_s": time.perf_counter() - t0}
    wall = time.perf_counter() - t0
    st = run.stats
    v0 = float(sum(s.phases["solid"]["volume"].sum() for s in run.snapshots[:1]))
    v1 = float(run.snapshots[-1].phases["solid"]["volume"].sum()) if run.snapshots else float("nan")
    removed_v = float(sum(st.removed_volume.values()))
    finite = all(np.isfinite(a).all() for s in run.snapshots for f in s.phases.values()
                 for a in f.values() if isinstance(a, np.ndarray) and a.dtype.kind == "f")
    vmax = max((r.phases["solid"]["max_speed"] for r in run.monitor if "solid" in r.phases), default=None)
    e = st.energy or {}
    return {
        "status": st.status, "message": st.message[:300], "particles": sum(st.particles.values()),
        "steps": st.steps, "simulated_s": st.end_time, "wall_s": wall, "engine_s": st.wall_time,
        "removed_particles": int(sum(st.removed.values())), "removed_volume_m3": removed_v,
        "release_volume_m3": v0, "final_volume_m3": v1,
        "mass_error_rel": abs(v1 + removed_v - v0) / v0 if v0 else None,
        "excess_head_m": (e.get("excess") or {}).get("head_m"), "excess": e.get("excess"),
        "centre_of_mass_deg": e.get("centre_of_mass_deg"), "energy_line_deg": e.get("energy_line_deg"),
        "centre_of_mass_path_m": e.get("centre_of_mass_path_m"),
        "max_speed_m_s": float(vmax) if vmax is not None else None, "finite": bool(finite),
    }


def verdict(row: dict) -> list:
    """The targets a matrix row misses (empty: all met). The travel-angle
    target holds where the flow comes to rest on the DTM: a run whose mass
    (some or all) left the DTM has no angle to miss."""
    miss = []
    if row["status"] not in SUCCESS:
        return [f"status {row['status']}: {row['message'][:120]}"]
    if row["excess_head_m"] is None or row["excess_head_m"] > EXCESS_TOL:
        miss.append(f"excess {row['excess_head_m']}")
    if not row["finite"]:
        miss.append("non-finite output")
    if row["mass_error_rel"] is None or row["mass_error_rel"] > MASS_TOL:
        miss.append(f"mass error {row['mass_error_rel']}")
    if row["removed_volume_m3"] <= 0 and row["centre_of_mass_deg"] is not None:
        lo, hi = BAND[row["curvature"]]
        d = row["centre_of_mass_deg"] - row["phi"]
        if not lo <= d <= hi:
            miss.append(f"alpha - phi {d:+.2f} outside [{lo:+g}, {hi:+g}]")
    return miss


# --------------------------------------------------------------- resampled DTMs
def _read(path: Path):
    import rasterio

    with rasterio.open(path) as src:
        z = src.read(1).astype(np.float64)
        valid = np.ones(z.shape, bool) if src.nodata is None else (z != src.nodata) & np.isfinite(z)
        return z, valid, src.transform, src.crs


def _write(path: Path, z, transform, crs):
    import rasterio

    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1,
                       dtype="float64", transform=transform, crs=crs, nodata=NODATA) as dst:
        dst.write(z, 1)


def resampled(src_path: Path, cell: float, out: Path) -> Path:
    """The DTM on cells of ``cell`` m over the same bounds, bilinear, NODATA kept out."""
    import rasterio
    from rasterio.transform import Affine
    from rasterio.warp import Resampling, reproject

    z, valid, tr, crs = _read(src_path)
    with rasterio.open(src_path) as src:
        b = src.bounds
    w, h = int((b.right - b.left) // cell), int((b.top - b.bottom) // cell)
    dst_tr = Affine(cell, 0.0, b.left, 0.0, -cell, b.top)
    dst = np.full((h, w), NODATA)
    zs = np.where(valid, z, NODATA)
    # any CRS will do for a same-CRS resampling; the case's bed.crs still names the real one
    work_crs = crs or "EPSG:31287"
    reproject(zs, dst, src_transform=tr, src_crs=work_crs, dst_transform=dst_tr, dst_crs=work_crs,
              src_nodata=NODATA, dst_nodata=NODATA, resampling=Resampling.bilinear)
    _write(out, dst, dst_tr, crs)
    return out


def smoothed(src_path: Path, sigma_m: float, out: Path) -> Path:
    """The DTM convolved with a Gaussian of ``sigma_m`` m, normalised over the valid cells."""
    from scipy.ndimage import gaussian_filter

    z, valid, tr, crs = _read(src_path)
    s = sigma_m / abs(tr.a)
    num = gaussian_filter(np.where(valid, z, 0.0), s, mode="nearest")
    den = gaussian_filter(valid.astype(np.float64), s, mode="nearest")
    _write(out, np.where(valid, num / np.maximum(den, 1e-12), NODATA), tr, crs)
    return out


# --------------------------------------------------------------------- output
def _f(x, fmt="{:.2f}"):
    return "-" if x is None else fmt.format(x)


def write(meta, rows, res_rows, stem="real_terrain"):
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{stem}.json").write_text(json.dumps({"meta": meta, "rows": rows, "resampling": res_rows}, indent=1))
    lines = ["# Real DTMs: energy line, energy bound, mass, cost (issue 12)", "",
             f"`{meta['command']}` ({meta['date']}, {meta['machine']}, {meta['cpus']} cores shared with other "
             f"work, Python {meta['python']}, numba {meta['numba']}, {meta['threads']} thread(s); one run per row "
             "after a warm-up run, so wall times are single numbers, good to about 10 %).", "",
             "Dry granular mass, density 2000 kg/m^3, porosity 0, Coulomb phi on the total normal stress, "
             "bed.smoothing auto."]
    if rows:
        lines += [
             "alpha: the centre of mass's travel angle (drop over horizontal path), "
             "EL: the particles' mean energy line (numerics/energy_line.py), both minus phi; '-' where mass "
             "left the DTM. excess: the largest gain of head over the start head (m). mass: "
             "|final + removed - release| / release.", "",
             "| DTM | dx (m) | phi | curv | particles | steps | wall (s) | status | removed (m^3) | release (m^3) "
             "| final (m^3) | excess (m) | alpha-phi | EL-phi | v max (m/s) | finite | mass | targets |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["status"] == "error":
            lines.append(f"| {r['dtm']} | {r['spacing']:g} | {r['phi']:g} | {'on' if r['curvature'] else 'off'} "
                         f"| | | {r['wall_s']:.0f} | error | | | | | | | | | | {r['message'][:100]} |")
            continue
        d = lambda k: None if r[k] is None else r[k] - r["phi"]  # noqa: E731
        miss = verdict(r)
        lines.append(
            f"| {r['dtm']} | {r['spacing']:g} | {r['phi']:g} | {'on' if r['curvature'] else 'off'} | {r['particles']:,} "
            f"| {r['steps']:,} | {r['wall_s']:.0f} | {r['status']} | {r['removed_volume_m3']:.0f} "
            f"| {r['release_volume_m3']:.0f} | {r['final_volume_m3']:.0f} | {_f(r['excess_head_m'], '{:.1e}')} "
            f"| {_f(d('centre_of_mass_deg'), '{:+.2f}')} | {_f(d('energy_line_deg'), '{:+.2f}')} "
            f"| {_f(r['max_speed_m_s'], '{:.0f}')} | {'yes' if r['finite'] else 'NO'} "
            f"| {_f(r['mass_error_rel'], '{:.0e}')} | {'met' if not miss else 'MISSED: ' + '; '.join(miss)} |")
    if res_rows:
        lines += ["", "## Resolution independence (phi 25, curvature on)", "",
                  "Centre-of-mass travel angle on the DTM as given and its change (deg) when the DTM is resampled "
                  "(bilinear) to 2.5 m and 10 m cells or pre-smoothed by a Gaussian of sigma = dx/2. "
                  f"Target: |change| <= {RESAMPLE_TOL} deg.", "",
                  "| DTM | dx (m) | alpha as given | 2.5 m cells | 10 m cells | Gaussian dx/2 | wall (s) | target |",
                  "|---|---|---|---|---|---|---|---|"]
        for r in res_rows:
            keys = ("cells_2.5", "cells_10", "gauss_half_dx")
            left = {k: (r.get("removed") or {}).get(k) or 0.0 for k in keys}
            cells = [_f(r["diff"].get(k), "{:+.2f}") if r["diff"].get(k) is not None or not left[k]
                     else f"n/a ({left[k]:.2g} m^3 left the DTM)" for k in keys]
            bad = [f"{k} {v if v is None else round(v, 2)}" for k, v in r["diff"].items()
                   if (v is None and not left[k]) or (v is not None and abs(v) > RESAMPLE_TOL)]
            lines.append(f"| {r['dtm']} | {r['spacing']:g} | {_f(r['alpha_ref'])} | " + " | ".join(cells)
                         + f" | {r['wall_s']:.0f} | {'MISSED: ' + ', '.join(bad) if bad else 'met'} |")
    ok_rows = [r for r in rows if r["status"] != "error" and not verdict(r)]
    if not rows:
        (out / f"{stem}.md").write_text("\n".join(lines) + "\n")
        return
    lines += ["", "## Summary", "",
              f"{len(ok_rows)} of {len(rows)} runs meet every target; "
              f"{sum(r['status'] not in SUCCESS for r in rows)} failed; "
              f"{sum(r.get('removed_volume_m3', 0) > 0 for r in rows)} lost mass off the DTM (no angle); "
              f"{sum(not r.get('finite', False) for r in rows)} had non-finite output. Missed:", ""]
    for r in rows:
        miss = verdict(r) if r["status"] != "error" else [r["message"][:150]]
        if miss:
            lines.append(f"- {r['dtm']} dx {r['spacing']:g} phi {r['phi']:g} curvature "
                         f"{'on' if r['curvature'] else 'off'}: {'; '.join(miss)}")
    (out / f"{stem}.md").write_text("\n".join(lines) + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spacings", type=float, nargs="*", default=None)
    ap.add_argument("--resample-spacings", type=float, nargs="*", default=None)
    ap.add_argument("--fine", action="store_true", help="add 1.25 m to the default spacings")
    ap.add_argument("--phis", type=float, nargs="*", default=[15.0, 25.0, 35.0])
    ap.add_argument("--dtms", nargs="*", default=list(DTMS))
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--resampling-only", action="store_true",
                    help="only the resolution-independence runs (phi 25, curvature on), written to "
                         "results/real_terrain_resampling.{json,md}")
    ap.add_argument("--stem", default=None, help="name of the results files (default real_terrain)")
    args = ap.parse_args()
    if not DATA.is_dir():
        sys.exit(f"{DATA} is absent: the real DTMs are not shipped (see tests/test_real_terrain.py)")
    spacings = args.spacings or ([5.0, 2.5] + ([1.25] if args.fine else []))
    rs = args.resample_spacings if args.resample_spacings is not None else spacings
    meta = {"command": "python " + " ".join([f"benchmarks/{Path(sys.argv[0]).name}", *sys.argv[1:]]),
            "machine": f"{platform.machine()} {platform.processor() or platform.node()}",
            "cpus": __import__("os").cpu_count(), "python": platform.python_version(),
            "numba": numba.__version__, "threads": args.threads, "date": time.strftime("%Y-%m-%d"),
            "spacings": spacings, "resample_spacings": rs, "phis": args.phis}
    measure(case("kot", 35.0, True, 5.0, end=0.5), args.threads)  # warm the JIT cache
    rows, res_rows = [], []
    tmp = Path(tempfile.mkdtemp(prefix="real_terrain_"))
    stem = args.stem or ("real_terrain_resampling" if args.resampling_only else "real_terrain")
    for dx in spacings:
        for name in args.dtms if not args.resampling_only else ():
            for phi in args.phis:
                for curv in (False, True):
                    r = dict(dtm=name, spacing=dx, phi=phi, curvature=curv,
                             **measure(case(name, phi, curv, dx), args.threads))
                    rows.append(r)
                    print(json.dumps({k: r[k] for k in ("dtm", "spacing", "phi", "curvature", "status", "wall_s")}
                                     | {"alpha": r.get("centre_of_mass_deg"), "miss": verdict(r)
                                        if r["status"] != "error" else r["message"]}), flush=True)
                    write(meta, rows, res_rows, stem)
        if dx not in rs:
            continue
        for name in args.dtms:
            ref = next((r for r in rows if (r["dtm"], r["spacing"], r["phi"], r["curvature"]) == (name, dx, 25.0, True)), None)
            if ref is None:
                ref = dict(**measure(case(name, 25.0, True, dx), args.threads))
            src = dtm_file(name)
            variants = {"cells_2.5": resampled(src, 2.5, tmp / f"{name}_2.5.tif"),
                        "cells_10": resampled(src, 10.0, tmp / f"{name}_10.tif"),
                        "gauss_half_dx": smoothed(src, dx / 2, tmp / f"{name}_g{dx:g}.tif")}
            t0 = time.perf_counter()
            alpha, diff, removed = {}, {}, {}
            for key, path in variants.items():
                m = measure(case(name, 25.0, True, dx, dtm=path), args.threads)
                alpha[key] = m.get("centre_of_mass_deg")
                removed[key] = m.get("removed_volume_m3")
                ok = ref.get("centre_of_mass_deg") is not None and alpha[key] is not None
                diff[key] = alpha[key] - ref["centre_of_mass_deg"] if ok else None
            res_rows.append(dict(dtm=name, spacing=dx, alpha_ref=ref.get("centre_of_mass_deg"), alpha=alpha,
                                 diff=diff, removed=removed, wall_s=time.perf_counter() - t0))
            print(json.dumps(res_rows[-1]), flush=True)
            write(meta, rows, res_rows, stem)


if __name__ == "__main__":
    from debrisflow import process

    process.tune()  # the settings of `debrisflow run` (debrisflow/process.py)
    main()
