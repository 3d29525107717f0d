"""``report.md``: the human-readable rendering of a report dict
(:func:`debrisflow.postprocess.report.build_report`)."""

from __future__ import annotations

from typing import List, Sequence

#: At most this many rows of the front-against-time table.
FRONT_TABLE_ROWS = 11


def _f(x, digits: int = 5) -> str:
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _table(header: Sequence[str], rows: List[Sequence]) -> List[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(_f(c) if not isinstance(c, str) else c for c in row) + " |" for row in rows]
    return lines + [""]


def _sample(n: int, k: int) -> List[int]:
    """Up to k indices spread evenly over range(n), always with the first and last."""
    if n <= k:
        return list(range(n))
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)})


def render_markdown(report: dict) -> str:
    """The Markdown text of ``report``; incomplete results get a warning first."""
    units = report.get("units", {})
    vol_u, mass_u = units.get("volume", ""), units.get("mass", "")
    phases = report.get("phases", {})
    names = list(phases)
    lines: List[str] = []
    if not report.get("complete", False):
        status = report.get("status")
        why = {"running": "The run never finished (killed, or still running)",
               "interrupted": "The run was interrupted", "failed": "The run failed"}.get(status, f"Status '{status}'")
        msg = f": {report['status_message']}" if report.get("status_message") else ""
        lines += [
            f"> **WARNING: INCOMPLETE RESULTS.** {why}{msg}.",
            f"> The numbers below describe the last snapshot written (t = {_f(report.get('time_final_s'))} s), "
            "not the end of the run.",
        ]
        if report.get("superseded_complete"):
            lines.append(f"> An earlier complete result is still in `{report['superseded_complete']}`.")
        lines.append("")
    title = report.get("case", {}).get("title") or "(untitled case)"
    lines += [f"# Debris-flow run report: {title}", ""]
    cfg = report.get("settings", {})
    v = report.get("versions", {})
    lines += _table(
        ["Item", "Value"],
        [
            ["Status", f"{report.get('status')}" + (f" ({report['status_message']})" if report.get("status_message") else "")],
            ["Complete", _f(bool(report.get("complete")))],
            ["Case hash", _f(report.get("case", {}).get("hash"))],
            ["Run id", _f(report.get("case", {}).get("run_id"))],
            ["Results file", f"`{report.get('source')}`"],
            ["Dimension", _f(cfg.get("dimension"))],
            ["Snapshots", f"{report.get('snapshots')} (t = {_f(report.get('time_initial_s'))} to {_f(report.get('time_final_s'))} s)"],
            ["Runout direction", _f(cfg.get("runout_direction"))],
            ["Front threshold", f"{_f(cfg.get('front_threshold_m'))} m"],
            ["Deposit speed", f"{_f(cfg.get('deposit_speed_m_s'))} m/s"],
            ["Height convention", _f(report.get("height_convention"))],
            ["Versions", f"debrisflow {_f(v.get('debrisflow'))}, numpy {_f(v.get('numpy'))}, numba {_f(v.get('numba'))}, format {_f(v.get('format_version'))}"],
            ["Report generated", _f(report.get("generated"))],
        ],
    )
    if names:
        lines += _phase_tables(phases, names, vol_u, mass_u, cfg)
    if report.get("terrain"):
        lines += _terrain_tables(report["terrain"])
    if report.get("observed"):
        from debrisflow.postprocess.observed_report import observed_rows

        lines += ["## Against the observed event", "",
                  f"Footprint `{report['observed']['footprint']}`, inundated = max flow depth >= "
                  f"{report['observed']['threshold_m']:g} m; counted within the footprint + "
                  f"{report['observed']['region_of_interest']['buffer_m']:g} m (TN, FPR and D2PC depend on it).", ""]
        lines += _table(["Quantity", "Unit", "Value"], observed_rows(report["observed"]))
        lines.append("")
    run = report.get("run")
    if run:
        parts = ", ".join(f"{k} {val}" for k, val in run.get("particles", {}).items())
        removed = ", ".join(f"{k} {val}" for k, val in run.get("removed", {}).items())
        lines += ["## Run statistics", ""]
        lines += _table(
            ["Item", "Value"],
            [
                ["Status", _f(run.get("status")) + (f" ({run['message']})" if run.get("message") else "")],
                ["End time (s)", _f(run.get("end_time_s"))],
                ["Steps", _f(run.get("steps"))],
                ["dt min / max (s)", f"{_f(run.get('dt_min_s'))} / {_f(run.get('dt_max_s'))}"],
                ["Wall time (s)", _f(run.get("wall_time_s"), 4)],
                ["Steps on 1, 2, ... threads", ", ".join(f"{v} on {k}" for k, v in
                                                         run.get("steps_on_threads", {}).items()) or "–"],
                ["Particles", parts or "–"],
                ["Removed particles", removed or "–"],
            ] + [
                [label, ", ".join(f"{k} {_f(val)}" for k, val in run[key].items())]
                for key, label in (("removed_volume", f"Removed volume ({vol_u})"),
                                   ("eroded_volume", f"Eroded volume ({vol_u})"))
                if run.get(key)
            ] + (_energy_rows(run["energy"]) if run.get("energy") else []),
        )
    if report.get("warnings"):
        lines += ["## Warnings", ""] + [f"- {w}" for w in report["warnings"]] + [""]
    return "\n".join(lines)


def _energy_rows(en: dict) -> List[List[str]]:
    """The largest v^2/2g + z over a particle's start head and the travel
    angles of the mass (numerics/energy_line.py)."""
    e = en["excess"]
    if not e.get("head_m"):
        excess = "0 (no particle above its start head)"
    else:
        excess = (f"{_f(e['head_m'])} ({e['phase']} at t = {_f(e['time_s'])} s: {_f(e['speed_m_s'])} m/s where a "
                  f"frictionless drop gives {_f(e['free_fall_speed_m_s'])} m/s)")
    gone = "– (mass left the DTM)"
    return [["Energy excess (m of head)", excess],
            ["Energy-line angle (deg)", gone if en.get("energy_line_deg") is None else _f(en["energy_line_deg"])],
            ["Centre-of-mass travel angle (deg)",
             gone if en.get("centre_of_mass_deg") is None else _f(en["centre_of_mass_deg"])]]


def _phase_tables(phases, names, vol_u, mass_u, cfg) -> List[str]:
    def row(label, unit, get):
        return [label, unit] + [get(phases[p]) for p in names]

    header = ["Quantity", "Unit"] + names
    lines = ["## Fronts and runout", ""]
    measured = next((r.get("fronts_measured") for r in phases.values() if r.get("fronts_measured")), None)
    if measured:
        runout = ("the final front" if measured.startswith("horizontal distance")
                  else "final front - initial front")
        lines += [f"Fronts, rears and extents: {measured}; runout: {runout}.", ""]
    lines += _table(
        header,
        [
            row("Density", "kg/m^3", lambda r: r.get("density_kg_m3")),
            row("Initial rear / front", "m", lambda r: f"{_f(r['initial_rear_m'])} / {_f(r['initial_front_m'])}"),
            row("Final rear", "m", lambda r: r["rear_m"]),
            row("Final front", "m", lambda r: r["front_m"]),
            row("Final extent (front - rear)", "m", lambda r: r["extent_m"]),
            row("**Runout**", "m", lambda r: r["runout_m"]),
            row("Maximum speed", "m/s", lambda r: r["max_speed_m_s"]),
            row("  at time", "s", lambda r: r["max_speed_time_s"]),
            row("Particles (initial / final)", "-", lambda r: f"{r['particles_initial']} / {r['particles_final']}"),
        ],
    )
    lines += [
        "## Deposit",
        "",
        f"Particles slower than {_f(cfg.get('deposit_speed_m_s'))} m/s with height at least "
        f"{_f(cfg.get('front_threshold_m'))} m at the last snapshot.",
        "",
    ]
    lines += _table(
        header,
        [
            row("Particles", "-", lambda r: r["deposit"]["particles"]),
            row("Rear", "m", lambda r: r["deposit"]["rear_m"]),
            row("Front", "m", lambda r: r["deposit"]["front_m"]),
            row("Extent", "m", lambda r: r["deposit"]["extent_m"]),
            row("Volume", vol_u, lambda r: r["deposit"]["volume"]),
            row("Maximum height", "m", lambda r: r["deposit"]["max_height_m"]),
        ],
    )
    lines += ["## Mass balance", ""]
    lines += _table(
        header,
        [
            row("Initial mass", mass_u, lambda r: r["mass"]["initial"]),
            row("Final mass", mass_u, lambda r: r["mass"]["final"]),
            row("Lost", mass_u, lambda r: r["mass"]["lost"]),
            row("Lost, relative", "-", lambda r: r["mass"]["relative_loss"]),
        ],
    )
    lines += _front_table(phases, names)
    return lines


def _front_table(phases, names) -> List[str]:
    series = {p: phases[p]["front_vs_time"]["data"] for p in names}
    base = series[names[0]]
    if not base:
        return []
    same = all(len(series[p]) == len(base) for p in names)
    cols = names if same else names[:1]
    rows = []
    for i in _sample(len(base), FRONT_TABLE_ROWS):
        rows.append([base[i][0]] + [series[p][i][1] for p in cols])
    src = phases[names[0]]["front_vs_time"]["source"]
    return (
        ["## Front position against time", "", f"Sampled from the {src} (full series in report.json).", ""]
        + _table(["t (s)"] + [f"{p} front (m)" for p in cols], rows)
    )


def _xyz(p) -> str:
    return "–" if not p else f"({_f(p['x_m'], 8)}, {_f(p['y_m'], 8)}, {_f(p['z_m'], 6)})"


def _terrain_tables(t: dict) -> List[str]:
    """The ``terrain`` section (runs on a DTM): runout, travel angle, areas, volumes."""
    r, rel, dep, mx, run = t["runout"], t["release"], t["deposit"], t["maxima"], t["run"]
    ero = t.get("erosion")

    def pair(a, b):
        return f"{_f(a)} / {_f(b)}"

    def per_phase(d):
        return ", ".join(f"{k} {_f(v)}" for k, v in d.items()) or "–"

    rows = [
        ["Highest release point R (x, y, z)", "m", _xyz(r["release_point"])],
        ["Farthest deposit point D (x, y, z)", "m", _xyz(r["deposit_point"])],
        ["**Runout length** L = \\|D - R\\| (horizontal)", "m", _f(r["horizontal_m"])],
        ["Drop dZ = z(R) - z(D)", "m", _f(r["drop_m"])],
        ["Travel angle alpha = atan(dZ / L)", "deg", _f(r["travel_angle_deg"], 4)],
    ]
    if r.get("observed_travel_angle_deg") is not None:
        rows += [["Observed travel angle", "deg", _f(r["observed_travel_angle_deg"], 4)],
                 ["Computed - observed", "deg", _f(r["travel_angle_difference_deg"], 4)]]
    rows += [
        ["Runout along the flow path (surface)", "m", _f(r["along_path_m"])],
        ["  same path, horizontal", "m", _f(r["along_path_horizontal_m"])],
        ["Release area / volume", "m^2 / m^3", pair(rel["area_m2"], rel["volume_m3"])],
        ["Deposit area / volume", "m^2 / m^3", pair(dep["area_m2"], dep["volume_m3"])],
        ["Maximum deposit thickness", "m", _f(dep["max_thickness_m"])],
        ["Inundated area (max flow depth >= threshold)", "m^2", _f(t["inundated_area_m2"])],
        ["Maximum flow depth / speed", "m / m/s", pair(mx["flow_depth_m"], mx["velocity_m_s"])],
        ["Maximum pressure", "Pa", _f(mx["pressure_pa"])],
        ["Last arrival time", "s", _f(mx["arrival_time_s"])],
    ]
    if ero:
        rows.append(["Eroded area / volume (erosion_depth.tif)", "m^2 / m^3", pair(ero["area_m2"], ero["volume_m3"])])
    rows += [["Removed volume (left the DTM / NODATA)", "m^3", per_phase(run["removed_volume_m3"])],
             ["Eroded volume (run statistics)", "m^3", per_phase(run["eroded_volume_m3"])]]
    lines = [
        "## Terrain (DTM)",
        "",
        f"From `rasters/` (cell size {_f(t['cell_size_m'])} m, threshold {_f(t['threshold_m'])} m). "
        "The flow path runs from R through the centre of mass of the flow at each snapshot to D "
        f"({r['path_points']} points, {r['path_source'] or 'none'}).",
        "",
    ]
    lines += _table(["Quantity", "Unit", "Value"], rows)
    phases = t.get("phases") or {}
    if phases:
        names = list(phases)
        keys = [("Deposit area", "m^2", "deposit_area_m2"), ("Deposit volume", "m^3", "deposit_volume_m3"),
                ("Inundated area", "m^2", "inundated_area_m2"), ("Maximum flow depth", "m", "max_flow_depth_m"),
                ("Maximum pressure", "Pa", "max_pressure_pa")]
        lines += ["### Terrain, per phase", ""]
        lines += _table(["Quantity", "Unit"] + names, [[k, u] + [phases[p][key] for p in names] for k, u, key in keys])
    return lines
