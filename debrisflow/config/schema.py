"""The case-file schema (pydantic v2).

Every field states its unit and default in its description; unknown keys are
errors (``extra="forbid"``); physical laws are discriminated unions keyed by
``law`` (drag, basal friction) or ``type``/``shape`` (bed, walls, regions).
This module only describes and validates: a lowering step (``debrisflow.setup``)
turns a validated :class:`Case` into plain arrays and floats for the engine.
The bed (:mod:`.bed`), the initial regions and walls (:mod:`.regions`) and
the observed event (:mod:`.observed`) have modules of their own, and
:mod:`.base` what all share.
"""

from __future__ import annotations

import math
from typing import Annotated, List, Literal, Optional, Union

from pydantic import Discriminator, Field, StrictBool, StrictInt, Tag, ValidationInfo, field_validator, model_validator

from ..hazard.intensity import DEFAULT_SCHEME, SCHEMES, IntensityScheme
from .base import G_DEFAULT, MAX_GRAVITY, Strict
from .bed import Bed, HorizontalBed
from .observed import Observed
from .regions import Region, Wall
# ----------------------------------------------------------------------- phases
class CoulombFriction(Strict):
    law: Literal["coulomb"] = Field(description="Coulomb basal friction tau = tan(phi_b) sigma_n.")
    friction_angle_deg: float = Field(
        ge=0.0, lt=90.0, description="Basal friction angle phi_b (deg), 0 <= phi_b < 90. Required."
    )


class VoellmyFriction(Strict):
    law: Literal["voellmy"] = Field(
        description="Voellmy: tau = tan(phi_b) sigma_n + rho_s g |v|^2 / xi."
    )
    friction_angle_deg: float = Field(ge=0.0, lt=90.0, description="Coulomb part phi_b (deg). Required.")
    turbulence: float = Field(gt=0.0, description="Turbulent coefficient xi (m/s^2), > 0. Required.")


class NoFriction(Strict):
    law: Literal["none"] = Field("none", description="No basal shear on this phase.")


SolidBasal = Annotated[
    Union[CoulombFriction, VoellmyFriction, NoFriction], Field(discriminator="law")
]


class ManningFriction(Strict):
    law: Literal["manning"] = Field(description="Manning: tau = rho_w g n_M^2 |v| v / h^(1/3).")
    coefficient: float = Field(gt=0.0, description="Manning's n_M (s/m^(1/3)), > 0. Required.")


FluidBasal = Annotated[Union[NoFriction, ManningFriction], Field(discriminator="law")]


class SolidPhase(Strict):
    density: float = Field(gt=0.0, description="Grain density rho_s (kg/m^3), > 0. Required.")
    basal: SolidBasal = Field(
        default_factory=NoFriction,
        description="Basal shear law of the solid: coulomb | voellmy | none. Default none.",
    )
    basal_normal_stress: Literal["effective", "total"] = Field(
        "effective",
        description="Normal stress in the basal friction: 'effective' = (rho_s - rho_w) g_n h_s "
        "(buoyant grains, the paper's section 2.6) or 'total' = rho_s g_n h_s. Without a fluid "
        "phase both are rho_s g_n h_s. Default effective.",
    )


class FluidPhase(Strict):
    density: float = Field(gt=0.0, description="Pore-fluid density rho_w (kg/m^3), > 0. Required.")
    basal: FluidBasal = Field(
        default_factory=NoFriction,
        description="Basal shear law of the fluid: none (inviscid, the paper) | manning. Default none.",
    )


class Phases(Strict):
    solid: Optional[SolidPhase] = Field(None, description="The grains. Omit for a pure-fluid flow.")
    fluid: Optional[FluidPhase] = Field(None, description="The pore fluid. Omit for a dry granular flow.")

    @model_validator(mode="after")
    def _one_phase(self):
        if self.solid is None and self.fluid is None:
            raise ValueError("at least one of 'solid' and 'fluid' must be given")
        if self.solid is not None and self.fluid is not None:
            if self.fluid.density >= self.solid.density:
                raise ValueError(
                    f"fluid density {self.fluid.density} must be below the grain density "
                    f"{self.solid.density} (kg/m^3)"
                )
        return self


# ------------------------------------------------------------------------- drag
class NoDrag(Strict):
    law: Literal["none"] = Field("none", description="No interphase drag: the phases move independently.")


class DarcyDrag(Strict):
    law: Literal["darcy"] = Field(description="Darcy drag C_d = n^2 mu_w / k (Pa s/m^2).")
    permeability: float = Field(gt=0.0, description="Intrinsic permeability k (m^2), > 0. Required.")
    viscosity: float = Field(1.0e-3, gt=0.0, description="Fluid dynamic viscosity mu_w (Pa s), > 0. Default 1e-3.")


class AndersonDrag(Strict):
    law: Literal["anderson"] = Field(
        description="Anderson drag C_d = n (1-n) (rho_s - rho_w) g / (V_T n^m)."
    )
    terminal_velocity: float = Field(gt=0.0, description="Terminal velocity V_T (m/s), > 0. Required.")
    exponent: float = Field(1.0, ge=0.0, description="Exponent m (-), >= 0. Default 1.")


Drag = Annotated[Union[NoDrag, DarcyDrag, AndersonDrag], Field(discriminator="law")]


# --------------------------------------------------------------------- erosion
class NoErosion(Strict):
    law: Literal["none"] = Field("none", description="No erosion (costs nothing).")


class GrowthRateErosion(Strict):
    law: Literal["growth_rate"] = Field(
        description="Hungr et al. (2005): entrainment rate e_R = E h |v| (m/s of bed), so that the flow "
        "grows as dV/ds = E V along its path; limited by the erodible depth left; the entrained bed "
        "(porosity `bed_porosity`) joins the phases at rest (paper eqs. 43, 53-55). DTM beds only."
    )
    growth_rate: float = Field(ge=0.0, description="E (1/m), >= 0. Required.")
    erodible_depth: Optional[float] = Field(
        None, ge=0.0, description="Uniform erodible depth, vertical (m). Give this or `erodible_depth_file`."
    )
    erodible_depth_file: Optional[str] = Field(
        None, description="Raster of the erodible depth, vertical (m), path relative to the case file."
    )
    bed_porosity: float = Field(
        0.4, ge=0.0, le=1.0, description="Porosity of the erodible bed (-): its fluid share. Default 0.4."
    )
    reproject: StrictBool = Field(False, description="Reproject the depth raster if in another CRS. Default false.")

    @model_validator(mode="after")
    def _depth(self):
        if (self.erodible_depth is None) == (self.erodible_depth_file is None):
            raise ValueError("give either 'erodible_depth' (a number) or 'erodible_depth_file' (a raster)")
        return self


Erosion = Annotated[Union[NoErosion, GrowthRateErosion], Field(discriminator="law")]


# -------------------------------------------------------------------- numerics
class MonaghanViscosity(Strict):
    type: Literal["monaghan"] = Field("monaghan", description="Monaghan artificial viscosity (shock capturing).")
    alpha: float = Field(0.5, ge=0.0, le=5.0, description="Linear coefficient alpha (-). Default 0.5.")
    beta: float = Field(1.0, ge=0.0, le=10.0, description="Quadratic coefficient beta (-). Default 1.")


class NoViscosity(Strict):
    type: Literal["none"] = Field(description="No shock capturing (wiggles at shocks).")


def _viscosity_type(value) -> str:
    """The viscosity's ``type``; monaghan, the documented default, when it is not given (``--set
    numerics.viscosity.alpha=1``)."""
    if isinstance(value, dict):
        return value.get("type", "monaghan")
    return getattr(value, "type", "monaghan")


Viscosity = Annotated[Union[Annotated[MonaghanViscosity, Tag("monaghan")], Annotated[NoViscosity, Tag("none")]],
                      Discriminator(_viscosity_type)]


#: smoothing ratio eta by (kernel, dimension): in 2D fewer neighbours than these
#: let a lake at rest in a box drift into a growing (pairing) mode within 10 s.
DEFAULT_SMOOTHING_RATIO = {
    ("cubic_spline", 1): 1.0,
    ("cubic_spline", 2): 1.2,
    ("wendland_c2", 1): 1.3,
    ("wendland_c2", 2): 2.0,
}
#: kernel by dimension (benchmarks/channel_front_2d.md, README "Defaults and why")
DEFAULT_KERNEL = {1: "cubic_spline", 2: "wendland_c2"}
#: the largest CFL number at which each integrator is stable (tests/test_stability.py:
#: a 1D box of sloshing water, 20 s, 700 to 42,000 steps, and V1 up to 6,400
#: particles, where ssprk3 at 1.2 and rk4 at 1.5 turn noisy; README "Stability
#: limits"); a larger numerics.cfl is refused
CFL_LIMIT = {"euler": 0.1, "ssprk2": 0.65, "ssprk3": 1.1, "rk4": 1.4}
#: numerics.cfl when the case does not give it (benchmarks/results/work_precision.md)
DEFAULT_CFL = {"euler": 0.05, "ssprk2": 0.4, "ssprk3": 0.8, "rk4": 1.0}
#: numerics.integrator when the case does not give it: RK4 at CFL 1.0 reaches the
#: V1, V3 and V5 targets with half the particles of SSP-RK2 at 0.4, at 2 to 4 times
#: less wall time (benchmarks/results/work_precision.md; README "Defaults and why")
DEFAULT_INTEGRATOR = "rk4"


class Splitting(Strict):
    """Particle splitting where a 2D flow stretches its particles (a thin front)."""

    enabled: StrictBool = Field(
        True,
        description="Split in two the leading particles the flow stretches along its velocity "
        "(numerics/splitting.py): with particles of fixed mass a thin front is too coarse to reach as far as "
        "it should (the 1D dry column's runout 15.4 m against 18.0 m, 18.3 m with it; the 2D channel dam "
        "break's 1 cm front 4.07 m against 5.32 m exact, 5.29 m with it). Default true.",
    )
    area_ratio: float = Field(
        4.0,
        gt=1.0,
        le=100.0,
        description="2D: split a leading particle whose plan area V/h exceeds this multiple of dx^2 (-). "
        "Default 4 (benchmarks/results/channel_front_2d.md).",
    )
    length_ratio: float = Field(
        32.0,
        gt=1.0,
        le=1000.0,
        description="1D: split a leading particle whose length V/h exceeds this multiple of dx (-). Default 32: "
        "the paper's dam-break runouts move towards their references while V1 and V3 stay as accurate "
        "(docs/accuracy.md).",
    )
    min_height: float = Field(
        0.01, gt=0.0, description="Never split particles thinner than this (m): a sheet thinner than the 1 cm "
        "front threshold defines no front, and splitting mm-thin sheets of thousands of m^2 (their daughters "
        "tens of metres apart) set off a runaway on a real DTM (hit, phi 35). Default 0.01."
    )
    max_particles_factor: float = Field(
        3.0,
        ge=1.0,
        description="Stop splitting once a phase has this many times its initial particles (-). Default 3.",
    )


class Sleeping(Strict):
    """Deposited particles whose neighbourhood is at rest are skipped (asleep)."""

    enabled: StrictBool = Field(
        True,
        description="Put to sleep the particles that have been exactly at rest (a Coulomb deposit) for "
        "`after_steps` steps, held by friction with a 10 % reserve, with no particle in motion within two "
        "neighbour rings: their neighbour searches, heights and forces are skipped, their last heights kept "
        "for their neighbours' sums. A particle moving within reach wakes them. The same answer as without "
        "to 1e-3 of the particle spacing (tests/test_sleeping.py, benchmarks/results/sleeping.md). Default true.",
    )
    after_steps: StrictInt = Field(
        10, ge=1, le=100_000, description="Steps at rest before a particle may sleep (-). Default 10."
    )


class Numerics(Strict):
    particle_spacing: float = Field(
        gt=0.0, description="Initial lattice spacing dx of the particles (m), > 0. Required."
    )
    kernel: Optional[Literal["cubic_spline", "wendland_c2"]] = Field(
        None,
        description="SPH kernel, support 2 l: cubic_spline | wendland_c2. Default: cubic_spline in 1D, "
        "wendland_c2 in 2D (free of the pairing instability at the larger smoothing ratio 2D needs).",
    )
    smoothing_ratio: Optional[float] = Field(
        None,
        ge=0.8,
        le=3.0,
        description="eta = l / dx, smoothing length over particle spacing (-), l = eta (V/h)^(1/d). "
        "Default by kernel and dimension (see DEFAULT_SMOOTHING_RATIO): cubic_spline 1.0 in 1D, 1.2 in 2D; "
        "wendland_c2 1.3 in 1D, 2.0 in 2D.",
    )
    max_smoothing_growth: float = Field(
        100.0,
        ge=1.0,
        le=10000.0,
        description="Cap on l as a multiple of its initial value (-): at a thin front l = eta (V/h)^(1/d) "
        "grows as the particles spread; a low cap starves the front of neighbours and makes it lag. Default 100.",
    )
    grad_h: StrictBool = Field(True, description="Apply the grad-h (variable smoothing length) correction. Default true.")
    integrator: Literal["euler", "ssprk2", "ssprk3", "rk4"] = Field(
        DEFAULT_INTEGRATOR,
        description="Explicit scheme for the hyperbolic part: euler | ssprk2 | ssprk3 | rk4 (the paper's). "
        "Default rk4.",
    )
    cfl: Optional[float] = Field(
        None,
        gt=0.0,
        validate_default=True,
        description="CFL number C: dt = C min(l / (sqrt(g_n h) + |v|)) (-), at most the integrator's "
        "stability limit (euler 0.1, ssprk2 0.65, ssprk3 1.1, rk4 1.4). Default by integrator: euler 0.05, "
        "ssprk2 0.4, ssprk3 0.8, rk4 1.0.",
    )
    dt_max: float = Field(
        0.5,
        gt=0.0,
        description="Largest time step (s). The CFL condition sets the step while the flow moves; this caps "
        "it where the flow is slow (a deposit coming to rest, a draining film), where the stopping distance "
        "has an error of order v dt (V8 energy line: travel 0.996 H/mu at 0.1 s, 1.009 at 0.5). Default 0.5 "
        "(at 0.1 the Sham-Tseng-like case took 1,234 steps instead of 596, for a front within 0.3 m).",
    )
    dt_min: float = Field(
        1.0e-9, gt=0.0, description="A step below this is a collapse: the run stops with a message (s). Default 1e-9."
    )
    viscosity: Viscosity = Field(
        default_factory=MonaghanViscosity, description="Shock capturing: monaghan (alpha, beta) | none. Default monaghan, alpha 0.5, beta 1."
    )
    cross_gradient: Literal["auto", "conservative", "consistent"] = Field(
        "auto",
        description="Gradient of the other phase's height in the momentum equations: 'conservative' "
        "(sum_K V_K gradW: pair by pair antisymmetric, the mixture momentum exact), 'consistent' "
        "(minus h_b sum_K V_K/h_K gradW: exact for a uniform other phase, so a phase sliding through a "
        "still one feels no lattice ripple), or 'auto': conservative with drag (the phases move together), "
        "consistent without. Default auto.",
    )
    source_terms: Literal["implicit", "explicit"] = Field(
        "implicit",
        description="Drag and basal friction: 'implicit', one local implicit step per particle after the "
        "explicit part (drag exact, Coulomb as a projection: the time step is set by the CFL condition "
        "alone and a deposit stops exactly), or 'explicit', added to the right-hand side of every stage as "
        "the paper does, with the time step also limited by the drag's stiffness (a baseline for the "
        "benchmarks; a stopped deposit chatters). Default implicit.",
    )
    min_solid_fraction: float = Field(
        0.05,
        gt=0.0,
        lt=1.0,
        description="Below this solid fraction 1-n the buoyancy term of the solid is capped at its value there (-). Default 0.05.",
    )
    splitting: Splitting = Field(
        default_factory=Splitting,
        description="Particle splitting at stretched 2D fronts (after Vacondio et al. 2013): a particle "
        "stretched along its velocity becomes two of half its volume, mass and momentum exactly kept.",
    )
    sleeping: Sleeping = Field(
        default_factory=Sleeping,
        description="Skip the deposit at rest: particles at rest in a neighbourhood at rest sleep until "
        "something moves near them.",
    )
    calibrate_volumes: StrictBool = Field(
        True, description="Scale initial volumes so the summed height equals the intended one on the lattice. Default true."
    )
    threads: StrictInt = Field(
        0, ge=0, description="Numba threads; 0 = automatic: one below 1,000 particles in 2D and 4,000 in 1D; above, "
        "the run starts on all cores, times its own steps on one thread and on all cores and keeps the faster, "
        "trying again as the flow changes; the results are the same on any count. Default 0."
    )

    @field_validator("cfl")
    @classmethod
    def _cfl_within_limit(cls, v, info: ValidationInfo):
        integ = info.data.get("integrator", DEFAULT_INTEGRATOR)
        if v is None:
            return DEFAULT_CFL[integ]
        if v > CFL_LIMIT[integ]:
            raise ValueError(f"above the stability limit of integrator {integ!r} (measured, README 'Stability "
                             f"limits'); allowed: 0 < cfl <= {CFL_LIMIT[integ]:g} with {integ}, or up to "
                             f"{max(CFL_LIMIT.values()):g} with another integrator")
        return v

    def eta(self, dimension: int) -> float:
        """The smoothing ratio in force: the given one or the default of DEFAULT_SMOOTHING_RATIO."""
        if self.smoothing_ratio is not None:
            return self.smoothing_ratio
        return DEFAULT_SMOOTHING_RATIO[(self.kernel_for(dimension), dimension)]

    def kernel_for(self, dimension: int) -> str:
        """The kernel in force: the given one or DEFAULT_KERNEL of the dimension."""
        return self.kernel if self.kernel is not None else DEFAULT_KERNEL[dimension]


# ------------------------------------------------------------------------ time
class StopCriterion(Strict):
    kinetic_energy_fraction: float = Field(
        1.0e-4,
        ge=0.0,
        lt=1.0,
        description="Stop when the kinetic energy falls below this fraction of its peak (-) and no particle "
        "moves faster than `max_speed`; 0 disables. Default 1e-4.",
    )
    max_speed: float = Field(
        0.01,
        gt=0.0,
        description="...and every particle is slower than this (m/s): a thin front still running carries "
        "little energy but can add metres of runout. Default 0.01.",
    )
    min_time: float = Field(
        0.0, ge=0.0, description="Never stop before this simulated time (s). Default 0."
    )
    min_height: float = Field(
        0.0,
        ge=0.0,
        description="Only particles at least this deep (m, the phase's height) count for `max_speed`: "
        "with pore water draining from a deposit in a film of millimetres, set it to the front threshold "
        "(0.01) so that the run stops once everything deeper is at rest. Default 0 (every particle).",
    )


class Time(Strict):
    end: float = Field(gt=0.0, description="End time (s), > 0. Required.")
    snapshot_interval: Optional[float] = Field(
        None, gt=0.0, description="Write a snapshot every this many seconds (s). Default: end / 10."
    )
    snapshot_times: Optional[List[float]] = Field(
        None,
        description="Explicit snapshot times (s), each >= 0; overrides snapshot_interval. Times after `end` "
        "are not reached and are skipped (so `--set time.end=...` can shorten any case); t = 0 and the end "
        "are always written.",
    )
    stop: Optional[StopCriterion] = Field(
        None, description="Stop criterion for a flow at rest. Default: none (run to `end`)."
    )
    max_steps: StrictInt = Field(10_000_000, gt=0, description="Safety cap on the number of steps (-). Default 1e7.")

    @model_validator(mode="after")
    def _times(self):
        if self.snapshot_times is not None:
            bad = [t for t in self.snapshot_times if t < 0]
            if bad:
                raise ValueError(f"snapshot_times {bad} are negative; times are >= 0 s")
        return self


# ---------------------------------------------------------------------- output
class Output(Strict):
    directory: str = Field(
        "results", description="Output directory, relative to the case file (path). Default 'results'."
    )
    snapshots: StrictBool = Field(True, description="Write snapshots.h5. Default true.")
    plots: StrictBool = Field(True, description="Draw the PNG plots at the end of `run`. Default true.")
    front_threshold: float = Field(
        0.01, gt=0.0, description="A front is where a phase's height falls below this (m). Default 0.01."
    )
    deposit_speed: float = Field(
        0.01, gt=0.0, description="A particle slower than this is deposited (m/s). Default 0.01."
    )
    monitor_interval: Optional[float] = Field(
        None, gt=0.0, description="Interval of the front/energy time series (s). Default: end / 200."
    )
    rasters: StrictBool = Field(
        True, description="On a DTM bed, write the GeoTIFFs of rasters/ (maximum depth, velocity and "
        "pressure, arrival time, release and deposit thickness, erosion). Default true."
    )
    intensity: Union[str, IntensityScheme, None] = Field(
        DEFAULT_SCHEME.name,
        description="On a DTM bed, the intensity classes of rasters/intensity_class.tif: the name of a built-in "
        f"scheme ({', '.join(sorted(SCHEMES))}), a scheme of your own ({{name, reference, classes: [...]}}, "
        "docs/hazard.md), or null for none. Default the Swiss guideline of 1997 for debris flows.",
    )

    @field_validator("intensity", mode="before")
    @classmethod
    def _intensity_scheme(cls, v):
        if isinstance(v, str) and v not in SCHEMES:
            raise ValueError(f"intensity: unknown scheme {v!r}; known: {', '.join(sorted(SCHEMES))}, a scheme "
                             "{name, reference, classes} or null")
        return v

    def intensity_scheme(self) -> Optional[IntensityScheme]:
        """The scheme of ``intensity`` (a built-in one by its name), None for none."""
        return SCHEMES[self.intensity] if isinstance(self.intensity, str) else self.intensity

    observed_travel_angle_deg: Optional[float] = Field(
        None, gt=0.0, lt=90.0,
        description="An observed travel angle (deg), 0..90, printed in the report beside the computed one."
    )
    runout_direction: Optional[List[float]] = Field(
        None,
        description="Direction along which fronts and runout are measured, [x] or [x, y] (-). "
        "Default: +x, or downslope on an inclined plane.",
    )


# ------------------------------------------------------------------------ case
class Case(Strict):
    title: str = Field("", description="Free text.")
    description: str = Field("", description="Free text.")
    dimension: Literal[1, 2] = Field(description="1 (profiles along x) or 2 (plan view x, y). Required.")

    @field_validator("dimension", mode="before")
    @classmethod
    def _dimension_is_a_number(cls, v):
        if isinstance(v, bool) or isinstance(v, float):  # YAML true / false, 2.0 would pass as 1 / 0, 2
            raise ValueError(f"dimension must be the integer 1 or 2, got {v!r}")
        return v

    gravity: float = Field(G_DEFAULT, gt=0.0, le=MAX_GRAVITY,
                           description=f"Gravity g (m/s^2), at most {MAX_GRAVITY:g}. Default 9.81.")
    bed: Bed = Field(default_factory=HorizontalBed, description="horizontal | inclined_plane | dtm. Default horizontal.")
    phases: Phases = Field(description="solid and/or fluid. Required.")
    drag: Drag = Field(default_factory=NoDrag, description="none | darcy | anderson. Default none.")
    initial: List[Region] = Field(min_length=1, description="Regions of initial mass. Required, at least one.")
    walls: List[Wall] = Field(default_factory=list, description="Reflecting walls. Default none.")
    erosion: Erosion = Field(default_factory=NoErosion, description="none | growth_rate (DTM beds). Default none.")
    numerics: Numerics = Field(description="Discretisation. Required (particle_spacing).")
    time: Time = Field(description="Time span and snapshots. Required (end).")
    output: Output = Field(default_factory=Output, description="Where and what to write.")
    observed: Optional[Observed] = Field(
        None, description="An observed event (DTM beds): the report scores the run's inundated area against its "
        "footprint (CSI, TPR, FPR, F1, D2PC) and its runout against the farthest point. Default none.")

    @model_validator(mode="after")
    def _consistency(self):
        d = self.dimension
        for i, r in enumerate(self.initial):
            s = r.region
            if d == 1 and s.shape != "interval":
                raise ValueError(f"initial[{i}]: a 1D case takes 'interval' regions, got '{s.shape}'")
            if d == 2 and s.shape == "interval":
                raise ValueError(f"initial[{i}]: a 2D case takes rectangle, polygon or disk regions, got 'interval'")
            for key in ("velocity", "solid_velocity", "fluid_velocity"):
                v = getattr(r, key)
                if v is not None and len(v) != d:
                    raise ValueError(f"initial[{i}].{key} needs {d} component(s), got {len(v)}")
            if r.profile == "paraboloid" and s.shape not in ("disk", "interval"):
                raise ValueError(f"initial[{i}]: profile 'paraboloid' needs a disk or an interval region")
            hs, hw = r.phase_heights()
            if hs > 0 and self.phases.solid is None:
                raise ValueError(f"initial[{i}] has solid (h_s = {hs:g} m) but phases.solid is absent")
            if hw > 0 and self.phases.fluid is None:
                raise ValueError(f"initial[{i}] has fluid (h_w = {hw:g} m) but phases.fluid is absent")
        for i, w in enumerate(self.walls):
            if d == 1 and w.type != "point":
                raise ValueError(f"walls[{i}]: a 1D case takes 'point' walls, got '{w.type}'")
            if d == 2 and w.type != "polyline":
                raise ValueError(f"walls[{i}]: a 2D case takes 'polyline' walls, got '{w.type}'")
        dtm = self.bed.type == "dtm"
        if dtm and d != 2:
            raise ValueError("bed type 'dtm' needs dimension: 2")
        for i, r in enumerate(self.initial):
            if r.region.shape in ("raster", "polygons", "geojson") and not dtm:
                raise ValueError(f"initial[{i}]: a '{r.region.shape}' region needs bed type 'dtm'")
        for i, r in enumerate(self.initial):
            if r.surface_elevation is not None and not dtm:
                raise ValueError(f"initial[{i}]: 'surface_elevation' needs bed type 'dtm'")
        if dtm and self.bed.pressure == "vertical" and self.phases.solid is not None:
            raise ValueError("bed.pressure 'vertical' is for a fluid phase alone (floods, lakes); a case with "
                             "a solid phase takes 'bed_normal'")
        if self.observed is not None and not dtm:
            raise ValueError("'observed' (a footprint to score against) needs bed type 'dtm'")
        if self.erosion.law != "none" and not dtm:
            raise ValueError(f"erosion law '{self.erosion.law}' needs bed type 'dtm'")
        if self.bed.type == "inclined_plane" and d == 1:
            if not (math.isclose(self.bed.direction_deg % 360.0, 0.0) or math.isclose(self.bed.direction_deg % 360.0, 180.0)):
                raise ValueError(f"bed.direction_deg must be 0 or 180 in 1D, got {self.bed.direction_deg}")
        if self.output.runout_direction is not None and len(self.output.runout_direction) != d:
            raise ValueError(f"output.runout_direction needs {d} component(s)")
        # resolve the dimension-dependent defaults so that the canonical case records what runs
        if self.numerics.kernel is None:
            self.numerics.kernel = self.numerics.kernel_for(d)
        if self.numerics.smoothing_ratio is None:
            self.numerics.smoothing_ratio = self.numerics.eta(d)
        if not isinstance(self.drag, NoDrag) and (self.phases.solid is None or self.phases.fluid is None):
            raise ValueError(f"drag law '{self.drag.law}' needs both phases; use law: none for a single phase")
        return self
