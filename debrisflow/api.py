"""The Python interface of debrisflow: what the command line and the tests call.

    from debrisflow import api

    loaded = api.load_case("cases/paper/dambreak_4_2_drag.yaml", ["time.end=5"])
    result = api.run_case(loaded, output="runs/drag", progress=False)
    result.status, result.report["phases"]["solid"]["runout_m"]
    again = api.postprocess("runs/drag")        # rebuild report and plots

:func:`run_case` lowers the case, runs the engine with the snapshot writer and
the progress display as observers, finishes (or aborts) the HDF5 file, then
writes ``report.json``, ``report.md`` and the plots. Its guarantees:

* every product is written into ``<output>/incomplete/`` first; a run that
  ends well (``complete``, ``stopped_at_rest``, ``left_dtm``) then moves them
  up into ``<output>/``, replacing the earlier run's
  (debrisflow/io/run_dir.py); any other ending, including an exception or a
  Ctrl-C anywhere while the file is open, leaves them in ``incomplete/``, the
  snapshots as ``snapshots.partial.h5`` marked ``failed`` / ``interrupted``,
  and the earlier complete products untouched (``docs/output_format.md``);
* an interrupted run re-raises :class:`KeyboardInterrupt` after marking the
  file (the command line exits 130);
* a failure while building the report or the plots is logged and named in
  ``RunResult.message``; it never touches the snapshot file.

With ``output.snapshots: false`` only the initial and the final state are
written as snapshots (plus the full time series): the report needs both for
its runout, deposit and mass balance. The final state is held in memory and
written when the run ends, so a run killed hard keeps only the initial one.
"""

from __future__ import annotations

import logging
import os
import pathlib
import traceback
from dataclasses import dataclass, field
from typing import List, Optional, Union

from debrisflow.config.loader import CaseError, LoadedCase, load_case  # noqa: F401
import numpy as np

from debrisflow.io.layout import PARTIAL_FILE, SNAPSHOTS_FILE, SUCCESS, json_text
from debrisflow import signals
from debrisflow.records import RunStats, Snapshot, caused_by_ctrl_c

PathLike = Union[str, os.PathLike]


log = logging.getLogger(__name__)

#: Root attribute ``coordinates`` of the HDF5 file.
COORDINATES = "map"
COORDINATES_DESCRIPTION = (
    "position and velocity are in map coordinates: on an inclined plane the horizontal "
    "projection of the along-slope ones (x_map = s cos(theta) along the downslope direction); "
    "the along-slope (case-frame) positions are in the dataset 'surface_position', present on "
    "inclined planes only"
)


@dataclass
class RunResult:
    """What :func:`run_case` returns.

    ``status``: complete | stopped_at_rest | left_dtm | failed (an interrupted run raises
    KeyboardInterrupt instead). ``message``: why the run stopped, plus any
    report or plot failure. ``snapshots_path``: the HDF5 file written
    (``snapshots.h5``, or ``incomplete/snapshots.partial.h5`` for a failed run).
    ``report``: the report dict (None if it could not be built).
    ``results_dir``: where this run's products are: ``output_dir`` for a run
    that ended well, its ``incomplete/`` folder for one that did not."""

    status: str
    message: str
    output_dir: pathlib.Path
    stats: RunStats
    report: Optional[dict] = None
    report_paths: List[pathlib.Path] = field(default_factory=list)
    plot_paths: List[pathlib.Path] = field(default_factory=list)
    snapshots_path: Optional[pathlib.Path] = None
    results_dir: Optional[pathlib.Path] = None

    @property
    def ok(self) -> bool:
        return self.status in SUCCESS


@dataclass
class PostResult:
    """What :func:`postprocess` returns. ``complete`` is False for results of a
    failed, interrupted or killed run (then ``message`` says why)."""

    complete: bool
    report_paths: List[pathlib.Path]
    plot_paths: List[pathlib.Path]
    message: str
    report: Optional[dict] = None


# ------------------------------------------------------------------ helpers
def _log_failure(what: str) -> None:
    """One line at ERROR for the exception being handled; its traceback at
    INFO, in run.log and behind --verbose, not on the terminal by default."""
    log.error("%s", what)
    log.info("traceback of the above:\n%s", traceback.format_exc())


def _signal_name() -> str:
    return signals.describe(signals.received())


def height_convention(case) -> str:
    """How the stored heights are measured: normal to the bed on an inclined
    plane and on a DTM with the default bed-normal pressure, vertical on a
    flat bed and with ``bed.pressure: vertical`` (the engine's cos is 1)."""
    if case.bed.type == "inclined_plane":
        return "bed_normal"
    if case.bed.type == "dtm" and case.bed.pressure != "vertical":
        return "bed_normal"
    return "vertical"


def root_attributes(loaded: LoadedCase, threads: Optional[int] = None) -> dict:
    """The root attributes of ``snapshots.h5`` for ``loaded`` (docs/output_format.md);
    ``threads``: the numba threads the run uses (default: the current count)."""
    import numba
    import numpy as np

    import debrisflow

    case = loaded.case
    inclined = case.bed.type == "inclined_plane"
    attrs = {
        "debrisflow_version": debrisflow.__version__,
        "case_hash": loaded.case_hash,
        "case_yaml": loaded.yaml_text,
        "case_file": str(loaded.path),
        "overrides": json_text(list(loaded.overrides)),
        "title": case.title,
        "dimension": int(case.dimension),
        "numpy_version": np.__version__,
        "numba_version": numba.__version__,
        "numba_threads": int(threads if threads is not None else numba.get_num_threads()),
        "height_convention": height_convention(case),
        "coordinates": COORDINATES,
        "coordinates_description": COORDINATES_DESCRIPTION,
        "gravity": float(case.gravity),
    }
    if case.bed.type == "dtm":
        attrs["bed_type"] = "dtm"
        attrs["dtm_source"] = (str(loaded.resolve(case.bed.file)) if case.bed.file is not None
                               else f"generated: {case.bed.generated.name}")
    if inclined:
        attrs["slope_angle_deg"] = float(case.bed.angle_deg)
        attrs["slope_direction_deg"] = float(case.bed.direction_deg)
    for name in ("solid", "fluid"):
        phase = getattr(case.phases, name)
        if phase is not None:
            attrs[f"{name}_density"] = float(phase.density)
    return attrs


class _EndpointSnapshots:
    """Observer for ``output.snapshots: false``: passes every monitor row to the
    writer but only the first and the last snapshot (the last is held in memory
    until :meth:`flush`)."""

    def __init__(self, writer):
        self.writer = writer
        self.first_written = False
        self.pending: Optional[Snapshot] = None

    def on_snapshot(self, snap: Snapshot) -> None:
        if not self.first_written:
            self.writer.write_snapshot(snap)
            self.first_written = True
        else:
            self.pending = snap

    def on_monitor(self, row) -> None:
        self.writer.write_monitor(row)

    def on_progress(self, *args) -> None:
        pass

    def flush(self) -> None:
        if self.pending is not None and not self.writer.closed:
            snap, self.pending = self.pending, None
            self.writer.write_snapshot(snap)


def _output_dir(loaded: LoadedCase, output: Optional[PathLike]) -> pathlib.Path:
    out = pathlib.Path(output).expanduser() if output is not None else loaded.output_dir
    out = out.resolve()
    if out.exists() and not out.is_dir():
        raise CaseError(f"output directory {out} exists and is not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CaseError(f"cannot create the output directory {out}: {exc.strerror or exc}") from None
    return out


def _reports(snap_path: pathlib.Path, out: pathlib.Path, plots: bool):
    """Build and write the report (and the plots) of the run whose snapshot
    file is ``snap_path``, beside it; ``out``: the output directory, whose
    ``snapshots.h5`` an incomplete run's report names as the earlier complete
    result. Returns (report, report_paths, plot_paths, problems); failures are
    logged and returned as text."""
    from debrisflow.io import SnapshotReader
    from debrisflow.postprocess.report import build_report, write_reports

    folder = snap_path.parent
    problems: List[str] = []
    report, report_paths, plot_paths = None, [], []
    try:
        results = SnapshotReader(snap_path)
        if not results.complete and (out / SNAPSHOTS_FILE).is_file():
            results.superseded = out / SNAPSHOTS_FILE
    except Exception as exc:  # noqa: BLE001 - reported, the snapshots stay
        _log_failure(f"cannot read the results in {snap_path}")
        return None, [], [], [f"cannot read the results: {type(exc).__name__}: {exc}"]
    try:
        report = build_report(results)
        report_paths = write_reports(report, folder)
    except Exception as exc:  # noqa: BLE001
        _log_failure(f"the report of {snap_path} failed")
        problems.append(f"report failed: {type(exc).__name__}: {exc}")
    if plots:
        try:
            from debrisflow.postprocess.plots import draw_plots

            plot_paths = draw_plots(results, folder)
        except Exception as exc:  # noqa: BLE001
            _log_failure(f"the plots of {snap_path} failed")
            problems.append(f"plots failed: {type(exc).__name__}: {exc}")
    return report, report_paths, plot_paths, problems


# ------------------------------------------------------------------ run_case
def run_case(loaded: LoadedCase, output: Optional[PathLike] = None, progress: bool = True) -> RunResult:
    """Run a loaded case; write snapshots, report and plots into the output directory.

    ``output``: the output directory (default: ``output.directory`` of the
    case, relative to the case file). ``progress``: show the progress bar (only
    on a terminal). Returns a :class:`RunResult`; raises :class:`CaseError`
    for an unusable output directory and :class:`KeyboardInterrupt` after
    marking the results of an interrupted run incomplete."""
    from debrisflow.setup import lower

    from debrisflow import resources
    from debrisflow.terrain import TerrainError

    case = loaded.case
    try:
        large = resources.check(loaded)  # refuses what cannot fit, before anything is allocated
    except TerrainError as exc:
        raise CaseError(f"{loaded.path}: {exc}") from None
    for w in large:
        log.warning("%s: %s", loaded.path, w)
    out = _output_dir(loaded, output)
    try:
        setup = lower(case, loaded.directory)
    except TerrainError as exc:  # a DTM or raster the case names cannot be used: one message
        raise CaseError(f"{loaded.path}: {exc}") from None
    for w in setup.warnings:
        log.warning("%s: %s", loaded.path, w)
    if not any(p.n for p in setup.phases.values()):
        raise CaseError(f"{loaded.path}: the release is empty: no region of initial gives a particle (every "
                        "height is zero, or every raster cell is zero or NODATA); nothing to run")
    return _run(loaded, out, setup, progress, large + list(setup.warnings))


def _run(loaded: LoadedCase, out: pathlib.Path, setup, progress: bool, warnings=()) -> RunResult:
    """run_case after lowering: the writer's whole life, then the reports, all
    in the staging folder, with every message in its run.log; its products
    replace the earlier run's only once all of them are written
    (debrisflow/io/run_dir.py). ``warnings``: those given before, for run.log."""
    from debrisflow import logs
    from debrisflow.io.run_dir import RUN_LOG, RunDirectory, new_run_id
    from debrisflow.io.snapshots import OutputBusyError

    rundir = RunDirectory(out)
    try:
        note = rundir.prepare()
    except OutputBusyError as exc:
        raise CaseError(str(exc)) from None
    except OSError as exc:
        raise CaseError(f"cannot write in {rundir.stage}: {exc.strerror or exc}") from None
    run_id = new_run_id()
    try:
        run_log = logs.RunLog(rundir.stage / RUN_LOG).open()  # moved up with the other products
    except OSError as exc:
        raise CaseError(f"cannot write {rundir.stage / RUN_LOG}: {exc.strerror or exc}") from None
    try:
        log.info("run %s of %s (case hash %s) into %s", run_id, loaded.path, loaded.case_hash, out)
        for w in warnings:
            log.info("warning: %s", w)
        if note:
            log.warning("%s", note)
        result = _run_staged(loaded, rundir, run_id, setup, progress)
        log.info("status: %s%s", result.status, f" ({result.message})" if result.message else "")
    except KeyboardInterrupt as exc:
        log.info("status: interrupted (%s)", exc)
        raise
    finally:
        run_log.close()
    return result


def _run_staged(loaded: LoadedCase, rundir, run_id: str, setup, progress: bool) -> RunResult:
    """The run inside its prepared staging folder (see _run)."""
    from debrisflow import run_loop
    from debrisflow.io import SnapshotWriter
    from debrisflow.io.snapshots import OutputBusyError, OutputWriteError
    from debrisflow.logs import ProgressLog
    from debrisflow.progress import ProgressDisplay
    from debrisflow.threads import first_choice

    case = loaded.case
    out = rundir.out
    threads = first_choice(setup)
    attrs = root_attributes(loaded, threads)
    attrs["run_id"] = run_id
    if setup.release_top is not None:  # R: the origin of the fronts and travel distances on a DTM
        attrs["release_top"] = [float(c) for c in setup.release_top]
    try:
        writer = SnapshotWriter(rundir.snapshots, attrs, reserve=_reserve_bytes(setup))
    except OutputBusyError as exc:
        raise CaseError(str(exc)) from None
    except OSError as exc:
        raise CaseError(f"cannot write in {rundir.stage}: {exc.strerror or exc}") from None
    log.info("%s particles (%s), %s, to t = %g s",
             f"{sum(p.n for p in setup.phases.values()):,}", ", ".join(f"{p.n:,} {k}" for k, p in setup.phases.items()),
             f"{threads} thread(s)" if setup.threads > 0 else f"threads automatic (starting on {threads})",
             setup.t_end)

    sink = writer if case.output.snapshots else _EndpointSnapshots(writer)
    label = case.title or loaded.path.stem
    crashed = False
    try:
        try:
            with ProgressDisplay(enabled=progress, label=label) as display:
                stats = run_loop.run(setup, observers=[sink, display, ProgressLog(label)])
        except Exception as exc:  # noqa: BLE001 - a bug or a breakdown: mark the file, report it
            crashed = True
            if caused_by_ctrl_c(exc):  # outside the engine's loop (its set-up): the user's Ctrl-C
                stats = RunStats(status="interrupted", message=f"interrupted ({_signal_name()})",
                                 particles={k: p.n for k, p in setup.phases.items()})
            elif isinstance(exc, OSError):  # a write error (debrisflow.io.snapshots.OutputWriteError): one line
                stats = RunStats(status="failed", message=exc.strerror if isinstance(exc, OutputWriteError)
                                 else f"cannot write the results: {exc.strerror or exc}",
                                 particles={k: p.n for k, p in setup.phases.items()})
            else:
                _log_failure(f"the run of {loaded.path} raised {type(exc).__name__}: {exc}")
                stats = RunStats(status="failed", message=f"{type(exc).__name__}: {exc}",
                                 particles={k: p.n for k, p in setup.phases.items()})
        if isinstance(sink, _EndpointSnapshots):
            try:  # the final (or last good) state
                sink.flush()
            except Exception:  # noqa: BLE001 - e.g. the writer broke in the crash
                if not crashed:
                    raise
        if stats.status in SUCCESS:
            snap_path = writer.finish(stats)
        else:
            snap_path = writer.abort(stats)
    except BaseException as exc:
        if not writer.closed:  # a Ctrl-C or an error outside run_loop.run
            status = "interrupted" if isinstance(exc, KeyboardInterrupt) else "failed"
            try:
                writer.abort(RunStats(status=status, message=f"{type(exc).__name__}: {exc}"
                                      if status == "failed" else f"interrupted ({_signal_name()})"))
            except Exception:  # noqa: BLE001 - never mask the original exception
                pass
        raise

    stage = rundir.stage
    if not stage.is_dir():  # the output directory was deleted or moved while the run was going
        if stats.status == "interrupted":
            raise KeyboardInterrupt(stats.message)
        return RunResult(status="failed", message=f"{stats.message}; {stage} is gone: nothing more was written",
                         output_dir=out, stats=stats, snapshots_path=pathlib.Path(snap_path), results_dir=stage)
    if writer.broken:  # HDF5 failed to write: the file cannot be read back, and the disk is likely full
        if stats.status == "interrupted":
            raise KeyboardInterrupt(stats.message)
        return RunResult(status="failed", message=f"{stats.message}; no report or rasters were written",
                         output_dir=out, stats=stats, snapshots_path=pathlib.Path(snap_path), results_dir=stage)
    identity = {"run_id": attrs["run_id"], "case_hash": attrs["case_hash"], "run_status": stats.status}
    problems = _terrain_outputs(stage, setup, stats, pathlib.Path(snap_path), identity)
    if stats.status == "interrupted":  # the rasters and the report of the last good state, no plots
        _reports(pathlib.Path(snap_path), out, False)
        raise KeyboardInterrupt(stats.message)
    report, report_paths, plot_paths, more = _reports(pathlib.Path(snap_path), out, case.output.plots)
    problems += more
    results_dir = stage
    if stats.status in SUCCESS:
        signals.check()  # an interrupt lost during the reports: the products stay in incomplete/
        try:
            rundir.commit()
        except OSError as exc:
            _log_failure(f"moving the products of {stage} failed")
            problems.append(f"the complete results stay in {stage}: moving them to {out} failed: "
                            f"{exc.strerror or exc}")
        else:
            results_dir = out
            snap_path = out / pathlib.Path(snap_path).name
            report_paths = [out / p.name for p in report_paths]
            plot_paths = [out / p.name for p in plot_paths]
    message = "; ".join([m for m in [stats.message] + problems if m])
    return RunResult(status=stats.status, message=message, output_dir=out, stats=stats, report=report,
                     report_paths=list(report_paths), plot_paths=list(plot_paths),
                     snapshots_path=pathlib.Path(snap_path), results_dir=results_dir)


def _reserve_bytes(setup) -> int:
    """Free space the snapshot writer keeps for what is written after the last
    snapshot: closing the file, the report, the plots (a few MB) and, on a
    DTM, the rasters (float32, at most about 16 of them on the window's grid;
    compressed, they take less)."""
    from debrisflow.io.snapshots import DEFAULT_RESERVE

    plots = 4 << 20
    rasters = 0
    if setup.rasters and setup.terrain is not None:
        ny, nx = setup.terrain.terrain.z.shape
        rasters = 16 * 4 * ny * nx
    return DEFAULT_RESERVE + plots + rasters


def _terrain_outputs(folder: pathlib.Path, setup, stats: RunStats, snap_path: pathlib.Path,
                     identity: dict) -> List[str]:
    """The GeoTIFFs of <folder>/rasters/ (DTM runs; for a run that did not end
    well, those of its last good state) and, after a run that ended well,
    snapshots.xdmf beside the HDF5 file. Each raster carries ``identity`` as
    tags. Each file is written atomically; a failure is logged and returned
    as a problem, never raised."""
    problems = []
    acc = stats.outputs.get("rasters")
    if acc is not None:
        try:
            from debrisflow.io.geotiff import write_band

            rasters = folder / "rasters"
            acc.write(rasters, identity)
            lost = acc.summary().get("off_grid_volume_max_m3", 0.0)
            if lost > 0.0:  # kernel footprints reaching past the DTM's edge
                problems.append(f"rasters: up to {lost:.3g} m^3 of a step's particle volume fell off the DTM "
                                "grid (particles within a smoothing length of its edge); the thickness rasters "
                                "miss that much")
            t = setup.terrain
            write_band(rasters / "elevation.tif", t.terrain, t.z_original, "bed elevation of the DTM window "
                       "the run used, before any erosion", "m", tags=identity)
            _hazard_outputs(folder, acc, identity, setup.intensity)
        except Exception as exc:  # noqa: BLE001
            _log_failure(f"the rasters of {folder} failed")
            problems.append(f"rasters failed: {type(exc).__name__}: {exc}")
    if stats.status not in SUCCESS:
        return problems
    try:
        from debrisflow.io.xdmf import write_xdmf

        write_xdmf(snap_path)
    except ImportError:
        pass
    except Exception as exc:  # noqa: BLE001
        _log_failure(f"the XDMF file of {folder} failed")
        problems.append(f"xdmf failed: {type(exc).__name__}: {exc}")
    return problems


def _hazard_outputs(folder: pathlib.Path, acc, identity: dict, scheme) -> None:
    """A DTM run's ``rasters/intensity_class.tif`` (``scheme``, the case's
    output.intensity, from its max depth, velocity, h v and pressure; none if
    None) and ``outlines.gpkg``: layers ``inundated`` (max flow depth >= the
    threshold) and ``deposit`` (deposit thickness >= the threshold)."""
    from debrisflow.hazard.intensity import classify, write_intensity
    from debrisflow.hazard.outlines import write_outlines

    r = acc.rasters()
    depth = r["max_flow_depth"][0]
    if scheme is not None:
        classes = classify(scheme, depth, max_velocity=r["max_velocity"][0], max_hv=r["max_specific_discharge"][0],
                           max_pressure_pa=r["max_pressure"][0])
        write_intensity(folder / "rasters" / "intensity_class.tif", acc.grid, classes, scheme, tags=identity)
    thr = acc.threshold
    layers = {"inundated": np.nan_to_num(depth, nan=0.0) >= thr}
    own = {"inundated": {"definition": f"max flow depth >= {thr:g} m"}}
    if "deposit_thickness" in r:
        layers["deposit"] = np.nan_to_num(r["deposit_thickness"][0], nan=0.0) >= thr
        own["deposit"] = {"definition": f"deposit thickness >= {thr:g} m"}
    from debrisflow.io.run_dir import OUTLINES_FILE

    write_outlines(folder / OUTLINES_FILE, layers, acc.grid.transform, acc.grid.crs,
                   attributes={k: str(v) for k, v in identity.items()}, layer_attributes=own)


# --------------------------------------------------------------- postprocess
def postprocess(output_dir: PathLike) -> PostResult:
    """Rebuild ``report.json``, ``report.md`` and the plots of the latest run
    in ``output_dir`` (see :func:`debrisflow.io.open_results`), beside its
    snapshot file: in ``output_dir`` for a complete run, in its
    ``incomplete/`` folder for one that did not end well.

    Raises FileNotFoundError when the directory holds no snapshot file, and
    :class:`CaseError` when the file cannot be read or the rasters beside it
    are another run's."""
    from debrisflow.io import open_results
    from debrisflow.io.run_dir import COMMIT_FILE, INCOMPLETE_DIR, MixedRunsError, RunDirectory
    from debrisflow.postprocess.plots import draw_plots
    from debrisflow.postprocess.report import build_report, write_reports
    from debrisflow.postprocess.terrain_report import has_rasters, load_rasters

    out = pathlib.Path(output_dir).expanduser()
    if not out.is_dir():
        raise FileNotFoundError(f"{out} is not a directory of results (no such directory)")
    if (out / INCOMPLETE_DIR / COMMIT_FILE).is_file():  # a complete run's products, their move cut short
        RunDirectory(out).commit()
    try:
        results = open_results(out)
    except FileNotFoundError:
        raise FileNotFoundError(
            f"neither {SNAPSHOTS_FILE} nor {INCOMPLETE_DIR}/{PARTIAL_FILE} is in {out}: is it the output "
            "directory of a `debrisflow run` (its output.directory, or --output)?"
        ) from None
    except OSError as exc:
        raise CaseError(str(exc)) from None
    folder = results.path.parent
    if has_rasters(folder):
        try:
            load_rasters(folder, str(results.attrs.get("run_id", "")))
        except MixedRunsError as exc:
            raise CaseError(f"{results.path}: {exc}") from None
        except (OSError, ValueError) as exc:
            raise CaseError(f"cannot read the rasters beside {results.path}: {exc}") from None
    from debrisflow.io.xdmf import write_xdmf

    try:
        report = build_report(results)
        plot_paths = draw_plots(results, folder)
        if results.path.name == SNAPSHOTS_FILE:
            write_xdmf(results.path)
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:  # h5py on damaged bytes, above all
        raise CaseError(f"{results.path}: postprocessing failed ({type(exc).__name__}: {exc}); the file is "
                        "probably damaged. No report was written") from None
    report_paths = write_reports(report, folder)
    return PostResult(complete=bool(results.complete), report_paths=list(report_paths),
                      plot_paths=list(plot_paths), message=results.describe_status(), report=report)
