"""The run loop around the engine: steps until the end time or rest, the
observers' callbacks (snapshots, monitor rows, progress), the stop criteria,
and how a run ends (complete, stopped_at_rest, left_dtm, interrupted, failed),
always with the last good state emitted.

    stats = run_loop.run(setup, observers=[writer, progress])
"""

from __future__ import annotations

import time as _time
from typing import List

import numba

from . import signals
from .engine import Engine, LeftDTM, RunFailed, StageClock
from .records import RunStats, caused_by_ctrl_c
from .setup import Setup
from .threads import ThreadTuner, first_choice


def run(setup: Setup, observers: List = (), log=None) -> RunStats:
    """Run a lowered case to its end (or rest), calling the observers.

    Returns the statistics; ``status`` is complete | stopped_at_rest |
    left_dtm (every particle of a phase ran off the DTM) | interrupted |
    failed. A failure or Ctrl-C still emits the last good state
    as a snapshot before returning.
    """
    previous_threads = numba.get_num_threads()
    numba.set_num_threads(first_choice(setup))
    try:
        return _run(setup, observers)
    finally:
        numba.set_num_threads(previous_threads)


def _run(setup: Setup, observers) -> RunStats:
    eng = Engine(setup)
    stats = RunStats(particles={k: p.n for k, p in setup.phases.items()})
    if not eng.names:
        stats.status, stats.message = "failed", "no particles: every region has zero height"
        return stats

    def emit(kind, *args):
        for ob in observers:
            fn = getattr(ob, kind, None)
            if fn is not None:
                fn(*args)

    mismatch = eng.match_initial_heights()
    note = ""
    if mismatch > 1e-6:
        note = (f"the initial heights of the surface-elevation regions match the surface to {mismatch:.2g} "
                "(relative) only: a slope break of the bed at the particle scale; a lake at rest may move")
    if setup.rasters:
        from .io.rasters import RasterAccumulator

        eng.rasters = RasterAccumulator(setup.terrain.terrain, eng.rho, setup.front_threshold)
        eng.rasters.erosion = eng.erosion
        eng.rasters.set_release(eng.grid_phases(), setup.release_input)
        stats.outputs["rasters"] = eng.rasters
    eng.clock = clk = StageClock()  # the loop only (not the set-up above)
    tuner = ThreadTuner.for_run(setup)  # automatic threads: the faster of one and all, measured
    t0 = t_step = _time.perf_counter()
    snaps = list(setup.snapshot_times)
    isnap = 0
    next_mon = 0.0
    ke_peak = 0.0
    ev = None
    try:
        while True:
            signals.check()  # an interrupt whose exception was lost in a callback (debrisflow/signals.py)
            ev = eng.evaluate(eng.pos, eng.vel)
            if setup.split_enabled:
                done = eng.split_stretched(ev)
                if done:
                    for k, m in done.items():
                        stats.splits[k] = stats.splits.get(k, 0) + m
                    ev = eng.evaluate(eng.pos, eng.vel)
            clk.start()
            eng.check_energy(ev)
            eps_t = 1e-9 * max(1.0, setup.t_end)
            wrote = isnap < len(snaps) and eng.t >= snaps[isnap] - eps_t
            if wrote:
                emit("on_snapshot", eng.snapshot(ev))
                while isnap < len(snaps) and eng.t >= snaps[isnap] - eps_t:
                    isnap += 1
            dt = min(eng.dt_cfl(ev), setup.dt_max)
            if eng.t >= next_mon - eps_t or eng.t >= setup.t_end - eps_t:
                emit("on_monitor", eng.monitor(ev, dt))
                next_mon = eng.t + setup.monitor_interval
            ke = eng.kinetic_energy() if setup.stop_ke_fraction > 0 else 0.0
            ke_peak = max(ke_peak, ke)
            clk.lap("output")
            if eng.t >= setup.t_end - eps_t:
                stats.status = "complete"
                break
            if (setup.stop_ke_fraction > 0 and eng.t >= setup.stop_min_time and ke_peak > 0
                    and ke <= setup.stop_ke_fraction * ke_peak and eng.step > 0
                    and eng.max_speed(ev, setup.stop_min_height) <= setup.stop_max_speed):
                stats.status = "stopped_at_rest"
                stats.message = (f"flow at rest at t = {eng.t:.4g} s: kinetic energy {ke:.3g} J below "
                                 f"{setup.stop_ke_fraction:g} of its peak {ke_peak:.3g} J and no particle "
                                 + (f"deeper than {setup.stop_min_height:g} m " if setup.stop_min_height > 0 else "")
                                 + f"faster than {setup.stop_max_speed:g} m/s")
                if isnap == 0 or snaps[isnap - 1] < eng.t - eps_t:
                    emit("on_snapshot", eng.snapshot(ev))
                emit("on_monitor", eng.monitor(ev, dt))
                break
            if eng.step >= setup.max_steps:
                stats.status = "failed"
                stats.message = f"reached time.max_steps = {setup.max_steps} at t = {eng.t:.6g} s"
                emit("on_snapshot", eng.snapshot(ev))
                break
            if dt < setup.dt_min:
                raise RunFailed(f"time step collapsed to {dt:.3g} s (< numerics.dt_min = {setup.dt_min:g} s) "
                                f"at t = {eng.t:.6g} s")
            target = snaps[isnap] if isnap < len(snaps) else setup.t_end
            if eng.t + dt > target - eps_t:
                dt = target - eng.t
            elif eng.t + 1.5 * dt > target:
                dt = 0.5 * (target - eng.t)
            eng.advance(ev, dt)
            if eng.metric:
                clk.start()
                shift = eng.follow_terrain()
                if shift is not None:
                    eng.regrid(shift)
                if eng.erosion is not None:
                    eng.erode(dt)
                clk.lap("terrain")
                if eng.rasters is not None:
                    eng.rasters.update(eng.t, eng.grid_phases())
                clk.lap("output")
            stats.dt_min = min(stats.dt_min, dt)
            stats.dt_max = max(stats.dt_max, dt)
            clk.start()
            n_now = sum(eng.V[k].size for k in eng.names)
            emit("on_progress", eng.t, setup.t_end, dt, eng.step, n_now)
            clk.lap("output")
            if tuner is not None:
                now = _time.perf_counter()
                tuner.step(now - t_step, n_now, eng.step, timed=not wrote,
                           remaining=(setup.t_end - eng.t) / dt if dt > 0 else 0.0)
                t_step = now
    except KeyboardInterrupt:
        signals.acknowledge()
        stats.status, stats.message = "interrupted", f"interrupted ({signals.describe(signals.received())}) at t = {eng.t:.6g} s"
        _emit_last(eng, emit)
    except RunFailed as exc:
        stats.status, stats.message = "failed", str(exc)
        _emit_last(eng, emit)
    except LeftDTM as exc:
        stats.status, stats.message = "left_dtm", str(exc)
        _emit_last(eng, emit)
    except OSError as exc:  # an observer cannot write (a full disk, a file-size limit): nothing more is written
        stats.status, stats.message = "failed", exc.strerror or str(exc)
    except Exception as exc:
        if not caused_by_ctrl_c(exc):  # a Ctrl-C re-raised by Numba as a SystemError is still a Ctrl-C
            raise
        signals.acknowledge()
        stats.status, stats.message = "interrupted", f"interrupted ({signals.describe(signals.received())}) at t = {eng.t:.6g} s"
        _emit_last(eng, emit)
    if eng.rasters is not None:
        eng.rasters.set_final(eng.grid_phases(), setup.deposit_speed)
    if eng.erosion is not None:
        stats.eroded_volume = {k: float(eng.erosion.eroded_volume.get(k, 0.0)) for k in eng.names}
    stats.stage_times = dict(clk.total)
    stats.threads = tuner.as_dict() if tuner is not None else {"steps_on": {str(numba.get_num_threads()): eng.step},
                                                               "trials": []}
    stats.end_time = eng.t
    stats.steps = eng.step
    stats.wall_time = _time.perf_counter() - t0
    stats.removed = {k: eng.removed.get(k, 0) for k in eng.names}
    stats.particle_steps, stats.asleep_particle_steps, stats.woken = eng.particle_steps, eng.slept, eng.woken
    stats.removed_volume = {k: eng.removed_volume.get(k, 0.0) for k in eng.names}
    if eng.energy is not None:
        stats.energy = eng.energy.as_dict()
    if any(stats.removed.values()):
        stats.message = (stats.message + "; " if stats.message else "") + "left the DTM or reached NODATA: " + ", ".join(
            f"{stats.removed[k]} {k} particles ({stats.removed_volume[k]:.4g} m^3)" for k in eng.names if stats.removed[k])
    if stats.splits:
        stats.message = (stats.message + "; " if stats.message else "") + "split " + ", ".join(
            f"{m} {k} particles" for k, m in stats.splits.items())
    if eng.slept:
        stats.message = (stats.message + "; " if stats.message else "") + (
            f"{eng.slept / max(eng.particle_steps, 1):.0%} of the particle-steps skipped asleep (deposit at rest)")
    if eng.wall_hits:
        stats.message = (stats.message + "; " if stats.message else "") + f"{eng.wall_hits} wall crossings corrected"
    if note:
        stats.message = (stats.message + "; " if stats.message else "") + note
    return stats


def _emit_last(eng: Engine, emit) -> None:
    """Emit the last good state (the one at the start of the failed step)."""
    try:
        emit("on_snapshot", eng.snapshot(eng.evaluate(eng.pos, eng.vel)))
    except Exception:  # the state itself is broken: nothing good left to write
        pass
