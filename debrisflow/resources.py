"""What a case will need, estimated from the case file before anything is allocated.

:func:`check` estimates the particles (from the regions' areas and the particle
spacing), the snapshots (from ``time``) and the memory they take, refuses
with :class:`CaseError` (exit 2, the field named, the estimate and the
machine's available memory given) what cannot fit, and returns warnings for
what is merely large. The estimates are upper bounds where the region is a
file (its bounding box) and ignore particle splitting (at most
``numerics.splitting.max_particles_factor`` more).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import List, Optional

#: Peak memory per particle (bytes, all phases counted), measured at 100,000
#: particles per phase on two threads: 4.65 kB with two phases, 3.5 kB with
#: one (process.keep_freed_memory); rounded up.
BYTES_PER_PARTICLE = 5000
#: Memory per snapshot time before the run (the list of times, bytes).
BYTES_PER_SNAPSHOT_TIME = 100
#: Compute time per particle-step on one core (s): the Sham-Tseng-like case,
#: 16 ms a step at 1,510 particles (docs/performance.md).
SECONDS_PER_PARTICLE_STEP = 1.0e-5
#: Above these a run is large: a warning, not a refusal.
WARN_PARTICLES = 1_000_000
WARN_SNAPSHOTS = 1_000
WARN_SECONDS = 3600.0
#: The share of the available memory a run may plan to use.
MEMORY_SHARE = 0.9


@dataclass
class Estimate:
    """Particles (all phases), snapshot times, memory (bytes), compute time (s, None: unknown)."""

    particles: float
    snapshots: float
    memory: float
    seconds: Optional[float]
    thin_regions: List[str] = field(default_factory=list)


def available_memory() -> Optional[int]:
    """The memory this machine can give a new process (bytes): MemAvailable of
    /proc/meminfo, else the physical memory; None where neither is known."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        import os

        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None


def _region_size(reg, dim: int, base_dir: Path):
    """(measure, narrowest extent) of a region's plan: length (1D) or area (2D, m^2), and m."""
    s = reg.region
    if s.shape == "interval":
        w = s.x_max - s.x_min
        return w, w
    if s.shape == "rectangle":
        w, h = s.x_max - s.x_min, s.y_max - s.y_min
        return w * h, min(w, h)
    if s.shape == "disk":
        return math.pi * s.radius**2, 2.0 * s.radius
    if s.shape == "polygon":
        v = s.vertices
        area = 0.5 * abs(sum(v[i][0] * v[i - 1][1] - v[i - 1][0] * v[i][1] for i in range(len(v))))
        xs, ys = [p[0] for p in v], [p[1] for p in v]
        return area, min(max(xs) - min(xs), max(ys) - min(ys))
    from debrisflow.terrain_setup import region_bbox  # a file: its bounding box

    x0, x1, y0, y1 = region_bbox(reg, 0, base_dir)
    return (x1 - x0) * (y1 - y0), min(x1 - x0, y1 - y0)


def estimate(case, base_dir: Path) -> Estimate:
    """The :class:`Estimate` of a validated case (``base_dir``: the case file's folder)."""
    d = case.dimension
    dx = case.numerics.particle_spacing
    phases = sum(p is not None for p in (case.phases.solid, case.phases.fluid))
    particles, thin, h_max, v_max = 0.0, [], 0.0, 0.0
    for i, reg in enumerate(case.initial):
        measure, narrow = _region_size(reg, d, Path(base_dir))
        particles += phases * max(1.0, measure / dx**d)
        if narrow < 2.0 * dx:
            thin.append(f"initial[{i}].region is {narrow:.4g} m across, less than two particle spacings "
                        f"(numerics.particle_spacing = {dx:g} m): it is seeded with a few particles at most, "
                        "too few for SPH to resolve it")
        h = (reg.height or 0.0) + (reg.h_s or 0.0) + (reg.h_w or 0.0)
        h_max = max(h_max, h)
        for v in (reg.velocity, reg.solid_velocity, reg.fluid_velocity):
            if v:
                v_max = max(v_max, math.sqrt(sum(c * c for c in v)))
    t = case.time
    if t.snapshot_times is not None:
        snapshots = float(len(t.snapshot_times) + 2)
    else:
        snapshots = math.floor(t.end / (t.snapshot_interval or t.end / 10.0)) + 2.0
    seconds = None
    if h_max > 0.0:  # the initial time step, so at least this many steps (the flow speeds up)
        cfl = case.numerics.cfl if case.numerics.cfl is not None else 0.4
        dt0 = cfl * dx / (math.sqrt(case.gravity * h_max) + v_max)
        seconds = t.end / dt0 * particles * SECONDS_PER_PARTICLE_STEP
    memory = particles * BYTES_PER_PARTICLE + snapshots * BYTES_PER_SNAPSHOT_TIME
    return Estimate(particles=particles, snapshots=snapshots, memory=memory, seconds=seconds, thin_regions=thin)


def _gb(n: float) -> str:
    return f"{n / 1e9:.3g} GB"


def check(loaded) -> List[str]:
    """Refuse (CaseError) a case that cannot fit in this machine's memory;
    return the warnings for a large one (and for regions thinner than the
    particle spacing)."""
    from debrisflow.config.loader import CaseError

    case = loaded.case
    est = estimate(case, loaded.directory)
    where = loaded.path
    avail = available_memory()
    dx = case.numerics.particle_spacing
    t = case.time
    snap_field = ("time.snapshot_times" if t.snapshot_times is not None else
                  f"time.snapshot_interval = {t.snapshot_interval:g} s with time.end = {t.end:g} s"
                  if t.snapshot_interval else f"time.end = {t.end:g} s")
    if avail is not None:
        limit = MEMORY_SHARE * avail
        if est.particles * BYTES_PER_PARTICLE > limit:
            raise CaseError(
                f"{where}: numerics.particle_spacing = {dx:g} m means about {est.particles:.3g} particles, "
                f"which need about {_gb(est.particles * BYTES_PER_PARTICLE)} of memory; this machine has "
                f"{_gb(avail)} available. Use a larger spacing (the particles grow as 1/spacing^{case.dimension})")
        if est.snapshots * BYTES_PER_SNAPSHOT_TIME > limit:
            raise CaseError(
                f"{where}: {snap_field} means {est.snapshots:.3g} snapshots, whose times alone need about "
                f"{_gb(est.snapshots * BYTES_PER_SNAPSHOT_TIME)} of memory; this machine has {_gb(avail)} "
                "available. Use a larger time.snapshot_interval")
        if est.memory > limit:
            raise CaseError(
                f"{where}: about {est.particles:.3g} particles (numerics.particle_spacing = {dx:g} m) and "
                f"{est.snapshots:.3g} snapshots need about {_gb(est.memory)} of memory; this machine has "
                f"{_gb(avail)} available")
    warnings = list(est.thin_regions)
    if est.particles > WARN_PARTICLES:
        warnings.append(f"numerics.particle_spacing = {dx:g} m means about {est.particles:.3g} particles "
                        f"(about {_gb(est.particles * BYTES_PER_PARTICLE)} of memory): a large run")
    if est.snapshots > WARN_SNAPSHOTS:
        warnings.append(f"{snap_field} means {est.snapshots:.3g} snapshots: a large snapshot file "
                        "(about the particles' size in memory for each); fewer snapshots would do for most uses")
    if est.seconds is not None and est.seconds > WARN_SECONDS:
        warnings.append(f"the run is expected to take at least {est.seconds / 3600:.2g} h on one core "
                        f"({est.particles:.3g} particles, about {SECONDS_PER_PARTICLE_STEP * 1e6:g} us a "
                        "particle-step, at least time.end / the initial time step steps)")
    return warnings
