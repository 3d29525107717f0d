"""Stress matrix: the engine stays stable and keeps its invariants over the
range of parameters a user may give it.

Small cases (1D: 100-400 particles; two 2D cases of 400 and 800), each run for
a stated number of steps (a few tens in 2D, 300 to 10,000 in 1D; the 10^5-step
runs belong in a benchmark). Every case asserts, at every snapshot:

* no NaN or Inf in any field, heights and flow depths > 0;
* the particle count and every particle volume unchanged (mass of each phase
  conserved exactly; the sums to 1e-12 relative);
* no surface speed beyond the free-fall bound
  ``sqrt(2 g (drop + h0)) + sqrt(g cos(theta) h0) + |v0|_max``, with ``drop``
  the vertical distance from the highest particle at t = 0 to the lowest one
  now, ``h0`` the deepest initial flow depth: free fall from the top of the
  column plus the initial wave speed (the exact Ritter front 2 c0 and the
  Mangeney front m t + 2 c0 both satisfy it). The monitor rows (every
  end / 200) are checked too, against the drop of the next snapshot;
* the step count (so that no case passes by not running).

Energy (``energy`` below): kinetic ``1/2 rho V |v|^2`` plus the potential
``rho V (1/2 g cos(theta) h_I - g sin(theta) s_I)`` (the SPH layer energy of
each particle, ``h_I`` its summation flow depth, ``s`` the along-slope
position: z = -s sin(theta) on a plane falling towards +x). For a single phase
without friction it is the conserved energy of the semi-discrete system, lost
only to the artificial viscosity and changed by the time integration error;
with Coulomb friction it can only fall. Its drift is measured as
``max_t (E(t) - E(0)) / (E_layer(0) + max_t KE(t))``. The two-phase model
(Pitman-Le, MODEL.md eqs. 53-54) has no conserved energy: no potential
``P(h_s, h_w)`` generates both the fluid force ``-rho_w g h_w grad h`` and the
solid's buoyancy term unless rho_s = rho_w; the mixture form
``sum rho_a V (1/2 |v|^2 + 1/2 g h)`` (h the flow depth) is then only a
regression guard, and it is exact for phases locked by drag with a uniform
porosity (``test_drag_step_converges_in_dt``).

Measured (this engine, ssprk2, CFL 0.4 unless stated; NUMBA_NUM_THREADS=1):

* energy drift, single phase, 1D frictionless: +6e-6 to +8.5e-5 (flat bed
  and planes of 10-60 deg, thin layers; asserted 3e-4); with Coulomb friction
  it never exceeds E(0) (asserted to 1e-12). 2D column collapse: +2.6e-3 with
  ssprk2 (second order in dt: the 2D smoothing ratio 2 makes the step twice
  the 1D one per particle spacing), none with rk4.
* largest speed / free-fall bound: 0.71 (a 1 mm layer's Ritter front),
  0.3-0.7 for the dam breaks, 0.04-0.13 in boxes.
* largest stable CFL (``scan_limits``: the 1D sloshing box, 20 s, 700 to
  42,000 steps, at dx = 0.1 and 0.05 m; "stable": complete, the largest
  speed after t = 2 s within 3% of the converged 0.946 m/s, the energy never
  rising): euler 0.1 (0.15: +5-6%, 0.2: +22-29% and the energy rises, 0.4:
  4.5-5 times the speed), ssprk2 0.65 (0.7: +5-8%, 0.8: +31%, 1.0: blows up
  after ~7 s), ssprk3 1.2 (1.3 blows up), rk4 1.5 (1.6 blows up). 60 s runs
  (3,800-56,000 steps at dx = 0.05) at ssprk2 0.6, ssprk3 1.1, rk4 1.5 and
  euler 0.1 stay within 1% of the converged speed. V1 (Ritter, behind a
  wall) at fine resolution is stricter: ssprk3 at 1.2 turns noisy from 800
  particles (L1 2.4e-3, 5.1e-3 at 800 / 1,600 against 5.2e-4, 2.7e-4 at
  0.8) and rk4 at 1.5 at 3,200 (7.8e-4 against 1.4e-4 at 1.0-1.4), while
  ssprk3 1.1 and rk4 1.4 still converge at 6,400 (benchmarks/work_precision.md
  has the sweep). The limits enforced (schema.CFL_LIMIT) are therefore euler
  0.1, ssprk2 0.65, ssprk3 1.1, rk4 1.4. (Euler at 0.1 is stable but does
  not converge on V1: L1 9.4e-4 / 1.0e-3 at 1,600 / 3,200 particles.) In the
  2D box (200 particles, 10 s) euler already gains energy at 0.3 and ssprk2
  is noisy at 0.8.
* smallest smoothing ratio (1D Ritter dam break, dx = 0.05 m, 1 s): 0.8, the
  schema's floor, with either kernel (cubic spline: L1 3.5e-3 against 2.2e-3
  at 1.0, lattice noise 5e-7 m; Wendland C2 2.6e-3, 2e-8 m). Forced below
  the floor: cubic 0.75 noise 5e-4 m, 0.7 2.6e-2 m and L1 8e-3, 0.6 fails at
  the first step (summation heights 26 m); Wendland 0.75 still quiet, 0.7
  noise 6.5e-4 m, 0.6 overflows the neighbour grid (an uncaught ValueError).

``python tests/test_stability.py`` reruns the CFL and smoothing-ratio scans
(a few minutes; not part of the suite).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from debrisflow.config.schema import CFL_LIMIT, DEFAULT_CFL, Case
from debrisflow.verification.exact import relative_l1, ritter, stoker_cm
from debrisflow.verification.runner import run_case, run_dict

G = 9.81
RHO_S, RHO_W = 2000.0, 1000.0


# --------------------------------------------------------------- cases
#: the matrix's time integration: SSP-RK2 at CFL 0.4, the default until the
#: work-precision study made it RK4 at 1.0 (the figures in the docstrings were
#: measured so); test_matrix_corners_at_the_default_numerics runs the corners
#: of the matrix at the defaults
MATRIX_NUMERICS = dict(integrator="ssprk2", cfl=0.4)


def _numerics(numerics):
    """MATRIX_NUMERICS updated by ``numerics``; ``numerics=DEFAULTS`` leaves the schema's defaults."""
    if numerics is DEFAULTS:
        return {}
    return {**MATRIX_NUMERICS, **(numerics or {})}


DEFAULTS = object()  # marker: the schema's default numerics


def _phases(h_s, h_w, phi, *, rho_s=RHO_S, rho_w=RHO_W, stress=None):
    """The phases section: those with a positive height, Coulomb ``phi`` (deg) on the solid."""
    phases = {}
    if h_s > 0:
        phases["solid"] = dict(density=rho_s)
        if stress is not None:
            phases["solid"]["basal_normal_stress"] = stress
        if phi is not None:
            phases["solid"]["basal"] = dict(law="coulomb", friction_angle_deg=phi)
    if h_w > 0:
        phases["fluid"] = dict(density=rho_w)
    return phases


def _bed_and_drag(case, slope, drag):
    """A plane of ``slope`` deg and Anderson drag V_T = ``drag`` (m/s), where given."""
    if slope:
        case["bed"] = dict(type="inclined_plane", angle_deg=slope)
    if drag is not None:
        case["drag"] = dict(law="anderson", terminal_velocity=drag, exponent=1.0)
    return case


def dam_case(h_s, h_w, *, L=5.0, dx=0.025, end=1.0, rho_s=RHO_S, rho_w=RHO_W, phi=None, slope=0.0,
             drag=None, stress="effective", numerics=None, snapshots=10, back_wall=False):
    """A 1D column [-L, 0] released at t = 0 (dry bed ahead, free back unless
    ``back_wall``): h_s / h_w (m), Coulomb ``phi`` (deg) on the solid, Anderson
    ``drag`` V_T (m/s), a plane of ``slope`` deg falling towards +x."""
    case = dict(
        dimension=1,
        phases=_phases(h_s, h_w, phi, rho_s=rho_s, rho_w=rho_w, stress=stress),
        initial=[dict(region=dict(shape="interval", x_min=-L, x_max=0.0), h_s=h_s, h_w=h_w)],
        numerics=dict(particle_spacing=dx, **_numerics(numerics)),
        time=dict(end=end, snapshot_interval=end / snapshots),
    )
    _bed_and_drag(case, slope, drag)
    if back_wall:
        case["walls"] = [dict(type="point", x=-L)]
    return case


def riemann_case(*, rho_s=RHO_S, drag=None, left=(0.32, 0.72), right=(0.84, 0.54), dx=0.05, end=1.0,
                 numerics=None):
    """The layout of the paper's case 4.1 on half its length: two compositions
    (h_s, h_w) side by side between walls at -5 and 5 m (200 particles per
    phase at dx = 0.05 m)."""
    case = dict(
        dimension=1,
        phases=dict(solid=dict(density=rho_s), fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="interval", x_min=-5.0, x_max=0.0), h_s=left[0], h_w=left[1]),
                 dict(region=dict(shape="interval", x_min=0.0, x_max=5.0), h_s=right[0], h_w=right[1])],
        walls=[dict(type="point", x=-5.0), dict(type="point", x=5.0)],
        numerics=dict(particle_spacing=dx, **_numerics(numerics)),
        time=dict(end=end, snapshot_interval=end / 10),
    )
    if drag is not None:
        case["drag"] = dict(law="anderson", terminal_velocity=drag, exponent=1.0)
    return case


def box_case(integrator, cfl, end, dx=0.1):
    """1D sloshing box: h = 1 m on [-5, 0], 0.5 m on [0, 5], walls at -5 and 5 m
    (a Stoker dam break that reflects for ever): 100 particles at dx = 0.1."""
    return dict(
        dimension=1,
        phases=dict(fluid=dict(density=RHO_W)),
        initial=[dict(region=dict(shape="interval", x_min=-5.0, x_max=0.0), h_s=0.0, h_w=1.0),
                 dict(region=dict(shape="interval", x_min=0.0, x_max=5.0), h_s=0.0, h_w=0.5)],
        walls=[dict(type="point", x=-5.0), dict(type="point", x=5.0)],
        numerics=dict(particle_spacing=dx, integrator=integrator, cfl=cfl),
        time=dict(end=end, snapshot_interval=end / 20),
    )


#: Stoker plateau speed of the box: u_m = 2 (c0 - c_m) for h 1 | 0.5 m
BOX_UM = 2.0 * (math.sqrt(G) - stoker_cm(1.0, 0.5))
#: the box's largest speed after t = 2 s, converged in dt (rk4 at CFL 0.2, 20 s), with 3%
BOX_SPEED_LATE = 1.03 * 0.946


# --------------------------------------------------------- diagnostics
def _theta(case):
    bed = case.get("bed", {})
    return math.radians(bed["angle_deg"]) if bed.get("type") == "inclined_plane" else 0.0


def _along(f):
    """Along-slope (case-frame) positions, N x d."""
    return f["surface_position"] if "surface_position" in f else f["position"]


def _surface_velocity(case, f):
    """Velocities in the slope frame: the map velocity's downslope part / cos(theta)."""
    v = np.array(f["velocity"], dtype=float)
    v[:, 0] /= math.cos(_theta(case))
    return v


def energy(case, snap):
    """(E, KE, E_layer) of a snapshot (J, J/m in 1D): see the module docstring."""
    th = _theta(case)
    ke = pe = layer = 0.0
    for k, f in snap.phases.items():
        rho = case["phases"][k]["density"]
        m = rho * f["volume"]
        v = _surface_velocity(case, f)
        ke += 0.5 * float(np.sum(m * (v * v).sum(axis=1)))
        lay = 0.5 * G * math.cos(th) * float(np.sum(m * f["flow_depth"]))
        layer += lay
        pe += lay - G * math.sin(th) * float(np.sum(m * _along(f)[:, 0]))
    return ke + pe, ke, layer


def energy_drift(case, run):
    """max_t (E(t) - E(0)) / (E_layer(0) + max_t KE(t)) over the snapshots."""
    es = [energy(case, s) for s in run.snapshots]
    e0, _, layer0 = es[0]
    ke_max = max(e[1] for e in es)
    return max(e[0] - e0 for e in es) / (layer0 + ke_max)


def check_invariants(case, run, min_steps):
    """The per-snapshot invariants of the module docstring; returns the largest
    speed / bound ratio seen (for the messages and the docstrings)."""
    st = run.stats
    assert st.status == "complete", st.message
    assert st.steps >= min_steps, f"only {st.steps} steps"
    assert len(run.snapshots) >= 2 and run.last.time == pytest.approx(case["time"]["end"])
    th = _theta(case)
    first = run.snapshots[0].phases
    assert set(first) == {k for k in ("solid", "fluid") if k in case["phases"]}
    h0 = max(float(f["flow_depth"].max()) for f in first.values())
    z_top = max(float((-_along(f)[:, 0] * math.sin(th)).max()) for f in first.values())
    v0 = max(float(np.sqrt((_surface_velocity(case, f) ** 2).sum(axis=1)).max()) for f in first.values())
    c0 = math.sqrt(G * math.cos(th) * h0)
    worst, bounds = 0.0, []
    for snap in run.snapshots:
        drop = 0.0
        for k, f in snap.phases.items():
            for name, a in f.items():
                assert np.isfinite(a).all(), (snap.time, k, name)
            assert f["height"].min() > 0.0 and f["flow_depth"].min() > 0.0, (snap.time, k)
            assert f["volume"].size >= first[k]["volume"].size, (snap.time, k)  # more where a front split
            v0sum = first[k]["volume"].sum()
            assert abs(f["volume"].sum() - v0sum) <= 1e-12 * v0sum
            drop = max(drop, z_top - float((-_along(f)[:, 0] * math.sin(th)).min()))
        bound = math.sqrt(2.0 * G * (drop + h0)) + c0 + v0
        bounds.append((snap.time, bound))
        for k, f in snap.phases.items():
            speed = float(np.sqrt((_surface_velocity(case, f) ** 2).sum(axis=1)).max())
            assert speed <= bound, (snap.time, k, speed, bound)
            worst = max(worst, speed / bound)
    for row in run.monitor:
        bound = next((b for t, b in bounds if t >= row.time - 1e-9), bounds[-1][1])
        for k, p in row.phases.items():
            assert math.isfinite(p["max_speed"]) and p["max_speed"] <= bound, (row.time, k, p["max_speed"], bound)
            assert p["volume"] == pytest.approx(float(first[k]["volume"].sum()), rel=1e-12)
    return worst


# ------------------------------------------------------------ drag range
@pytest.mark.parametrize("layout, vt", [("riemann", vt) for vt in (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)]
                         + [("dam_coulomb", vt) for vt in (1e-5, 1e-3, 1.0)])
def test_anderson_drag_range(layout, vt):
    """Anderson drag V_T = 1e-5 to 1 m/s (relaxation rates ~1e6 to 10 1/s,
    the step set by the CFL condition alone). 'riemann': the two compositions
    of case 4.1 between walls, 200 particles per phase, 1 s (277-308 steps);
    'dam_coulomb': a saturated column (h_s = h_w = 0.5 m, 200 particles per
    phase) on a dry bed, Coulomb 30 deg, 1 s (320 steps). Speeds reach 0.08-0.10
    (riemann) and 0.55-0.57 (dam) of the bound. With V_T <= 1e-3 the two
    phases' largest speeds agree to 5% (they move together)."""
    if layout == "riemann":
        case, min_steps = riemann_case(drag=vt), 250
    else:
        case, min_steps = dam_case(0.5, 0.5, drag=vt, phi=30.0), 250
    run = run_dict(case)
    check_invariants(case, run, min_steps)
    # the drag is at work: the phases' speeds stay close where it is strong
    s, f = run.last.phases["solid"], run.last.phases["fluid"]
    if vt <= 1e-3:
        assert abs(np.abs(s["velocity"]).max() - np.abs(f["velocity"]).max()) <= 0.05 * np.abs(f["velocity"]).max()


# ------------------------------------------------------- basal friction
@pytest.mark.parametrize("phi", [0.0, 15.0, 30.0, 45.0, 60.0])
def test_basal_friction_flat(phi):
    """Coulomb friction 0 to 60 deg on a dry granular column (h = 1 m, 200
    particles, flat bed, 1 s, 320 steps). Frictionless: energy drift measured
    +8.5e-5 (asserted 3e-4); with friction the energy never exceeds E(0)
    (measured: it only falls; asserted to 1e-12 of the scale). The column
    moves in every case (largest speed 5.2 m/s at 0 deg down to 2.6 m/s at
    60 deg, asserted > 1 m/s); speed / bound 0.69 down to 0.34."""
    case = dam_case(1.0, 0.0, phi=phi if phi > 0 else None)
    run = run_dict(case)
    check_invariants(case, run, 250)
    drift = energy_drift(case, run)
    assert drift <= (3e-4 if phi == 0 else 1e-12), drift
    assert max(r.phases["solid"]["max_speed"] for r in run.monitor) > 1.0


# ---------------------------------------------------------------- slopes
SLOPES = [0.0, 10.0, 22.0, 30.0, 45.0, 60.0]


@pytest.mark.parametrize("theta, friction", [(t, f) for t in SLOPES for f in ("none", "below", "above")
                                              if not (t == 0.0 and f == "below")])  # no angle below a flat bed
def test_slopes(theta, friction):
    """A dry column (h = 1 m, 200 particles) on planes of 0 to 60 deg, 1 s
    (230 to 660 steps): frictionless, Coulomb at half the slope ('below') and
    10 deg above it ('above'). Frictionless: energy drift (potential
    -g sin(theta) s included) measured +8.5e-5 (flat) down to +6e-6 (60 deg),
    asserted 3e-4; with friction it never exceeds E(0). Speed / bound 0.18
    (60 deg, 70 deg friction) to 0.70 (60 deg, frictionless). Friction above the
    slope: the column spreads and decelerates, its kinetic energy falling
    monotonically after its peak (at 0.2-0.85 s; 0.8-0.9 of the peak is left
    at 1 s on the gentler planes, and every particle stops exactly by 2 s at
    45-60 deg and by 3 s at 22-30 deg)."""
    phi = {"none": None, "below": theta / 2, "above": theta + 10.0}[friction]
    case = dam_case(1.0, 0.0, slope=theta, phi=phi)
    run = run_dict(case)
    check_invariants(case, run, 200)
    drift = energy_drift(case, run)
    assert drift <= (3e-4 if phi is None else 1e-12), drift
    if friction == "above":  # past its peak the kinetic energy only falls (monitor rows every 5 ms)
        ke = np.array([row.kinetic_energy for row in run.monitor])
        peak = int(np.argmax(ke))
        assert ke[-1] < ke[peak] and np.all(np.diff(ke[peak:]) <= 1e-12 * ke[peak]), (peak, ke[-1])
    if friction != "above" and theta > 0:  # it slides: the front travels downslope
        s = run.last.phases["solid"]["surface_position"][:, 0]
        assert s.max() > 1.0


# ----------------------------------------------------------- thin layers
@pytest.mark.parametrize("h", [1e-3, 1e-2])
@pytest.mark.parametrize("kind", ["fluid", "solid_slope", "mixture_drag", "mixture_free"])
def test_thin_layers(h, kind):
    """Layers of 1 mm and 1 cm, 2 m long at dx = 1 cm (200 particles per
    phase): water until its front has run ~2 m (450 steps, energy drift
    +7.7e-5, asserted 3e-4, speed / bound 0.71), dry grains on a 30 deg plane
    with 20 deg friction (1 s, 258 / 309 steps), a saturated layer with
    Anderson drag 1e-3 on the same plane and friction (1 s, 510 / 561 steps)
    and one on a flat bed without drag or friction (439 steps; its mixture
    energy falls, asserted 1e-3)."""
    c0 = math.sqrt(G * h)
    if kind == "fluid":
        case, steps = dam_case(0.0, h, L=2.0, dx=0.01, end=2.0 / c0), 300
    elif kind == "solid_slope":
        case, steps = dam_case(h, 0.0, L=2.0, dx=0.01, end=1.0, slope=30.0, phi=20.0), 200
    elif kind == "mixture_drag":
        case, steps = dam_case(h / 2, h / 2, L=2.0, dx=0.01, end=1.0, drag=1e-3, slope=30.0, phi=20.0), 200
    else:
        case, steps = dam_case(h / 2, h / 2, L=2.0, dx=0.01, end=2.0 / c0), 300
    run = run_dict(case)
    check_invariants(case, run, steps)
    drift = energy_drift(case, run)
    assert drift <= {"fluid": 3e-4, "solid_slope": 1e-12, "mixture_drag": 1e-12, "mixture_free": 1e-3}[kind], drift


# ------------------------------------------------------- density ratios
@pytest.mark.parametrize("drag", [None, 1e-3])
@pytest.mark.parametrize("ratio", [1.1, 1.5, 2.0, 3.0])
def test_density_ratio(ratio, drag):
    """rho_s / rho_w = 1.1 to 3 on the two compositions of case 4.1 (200
    particles per phase, walls, 1 s, 267-361 steps), without drag and with
    V_T = 1e-3 m/s. The mixture energy is not an invariant without drag (see
    the module docstring); its drift at 1 s: 0, +7.7e-4, +2.3e-3, +4.3e-3 for
    ratios 1.1, 1.5, 2, 3 without drag (the buoyancy term does work; +7.4e-3
    at 2 s for 3), and it only falls with drag. Asserted as a guard: the
    mixture energy stays below 1.01 E(0)."""
    case = riemann_case(rho_s=ratio * RHO_W, drag=drag)
    run = run_dict(case)
    check_invariants(case, run, 250)
    es = [energy(case, s)[0] for s in run.snapshots]
    assert max(es) / es[0] - 1.0 <= 1e-2


@pytest.mark.parametrize("drag", [None, 1e-3])
@pytest.mark.parametrize("n", [0.99, 0.999])
def test_thin_solid_under_water(n, drag):
    """The buoyancy term's singular limit (MODEL.md section 2, regularised
    below numerics.min_solid_fraction = 0.05): 1 m of water over a solid
    fraction of 1% / 0.1% on the left, a 50% mixture (1 m) on the right,
    walls, dx = 0.1 m (100 particles per phase), 0.5 s (without drag 278 /
    696 steps, with drag 98 / 110). Without drag the thin solid is shoved
    away from the porosity jump as a pile running at 3.1 m/s (n = 0.99) /
    4.0 m/s (0.999) while the water moves at < 0.7 m/s, and the mixture
    energy grows by 2.2e-2 / 2.6e-2 (not asserted: see the module docstring);
    the speeds stay within the bound (0.41 / 0.52 of it). (Run on to 2 s at
    dx = 0.05, the pile reaches the wall at 1.4 s, is compressed 40-fold and
    drives the step down 100-fold, to 2.4e-5 s.) With drag (V_T = 1e-3) the
    phases move together, as one mixture 1,010 kg/m3 dense beside one of
    1,500: largest speeds 0.533 (solid) and 0.485 / 0.502 m/s (fluid) (rk4
    at 1.0: 0.605 / 0.503), asserted below 0.7 m/s and within 20% of each
    other."""
    hs = 1.0 - n
    case = riemann_case(drag=drag, left=(hs, n), right=(0.5, 0.5), end=0.5, dx=0.1)
    run = run_dict(case)
    check_invariants(case, run, 80)
    if drag is not None:
        top = {k: max(r.phases[k]["max_speed"] for r in run.monitor) for k in ("solid", "fluid")}
        assert max(top.values()) < 0.7 and abs(top["solid"] - top["fluid"]) <= 0.2 * max(top.values()), top


# ------------------------------------------------------- integrators, CFL
def box_speeds(run):
    """(largest speed over the run, largest after t = 2 s) from the monitor rows
    (every 0.1 s at 20 s): the first includes the start-up transient of the
    dam break (1.06 u_m converged in dt), the second the sloshing, where an
    unstable integrator shows."""
    rows = [(r.time, r.phases["fluid"]["max_speed"]) for r in run.monitor]
    return max(v for _, v in rows), max(v for t, v in rows if t > 2.0)


@pytest.mark.parametrize(
    "integrator, cfl, end, min_steps",
    [("euler", 0.08, 8.0, 5000), ("ssprk2", 0.6, 20.0, 1500), ("ssprk3", 1.1, 20.0, 850), ("rk4", 1.4, 20.0, 650)],
)
def test_integrators_below_cfl_limit(integrator, cfl, end, min_steps):
    """Each integrator just below its largest stable CFL (module docstring) on
    the 1D sloshing box (100 particles; euler 8 s, 5,400 steps; the others
    20 s, 1,770 / 970 / 760 steps). After the start-up (t > 2 s) the largest
    speed stays within 3% of the converged run's 0.946 m/s (rk4 at CFL 0.2;
    measured 0.965 / 0.946 / 0.941 / 0.944), over the whole run within 12%
    of the Stoker plateau speed u_m = 0.923 m/s (the start-up transient:
    1.06 u_m converged, measured 1.107 / 1.075 / 1.066 / 1.063), and the
    energy never rises from one snapshot to the next by more than 1e-5 of
    E(0) (measured: it only falls, 8% in 20 s at the reflected bores)."""
    case = box_case(integrator, cfl, end)
    run = run_dict(case)
    check_invariants(case, run, min_steps)
    v_all, v_late = box_speeds(run)
    assert v_late <= BOX_SPEED_LATE, v_late
    assert v_all <= 1.12 * BOX_UM, v_all
    es = np.array([energy(case, s)[0] for s in run.snapshots])
    assert np.diff(es).max() <= 1e-5 * es[0]


@pytest.mark.parametrize("integrator, cfl", [("euler", 0.4), ("ssprk2", 1.0), ("ssprk3", 1.3), ("rk4", 1.6)])
def test_cfl_above_the_stability_limit_is_refused(integrator, cfl):
    """Above its largest stable CFL (the scan of the module docstring; the box
    runs at 4.5-5 times the converged speed with euler at 0.4 and blows up
    with ssprk2 at 1.0) the schema refuses the case, naming the limit; each
    integrator's default CFL is below its limit and runs the box stably
    (test_integrators_below_cfl_limit covers the limits themselves)."""
    with pytest.raises(Exception, match=rf"numerics.cfl[\s\S]*cfl <= {CFL_LIMIT[integrator]:g} with {integrator}"):
        Case.model_validate(box_case(integrator, cfl, 1.0))
    case = box_case(integrator, None, 4.0)
    del case["numerics"]["cfl"]
    assert Case.model_validate(case).numerics.cfl == DEFAULT_CFL[integrator] < CFL_LIMIT[integrator]
    run = run_dict(case)
    check_invariants(case, run, 100)
    assert box_speeds(run)[1] <= BOX_SPEED_LATE


# ------------------------------------------------------ smoothing ratio
@pytest.mark.parametrize("kernel", ["cubic_spline", "wendland_c2"])
def test_smallest_smoothing_ratio(kernel):
    """The schema's floor, numerics.smoothing_ratio = 0.8, is stable on the 1D
    Ritter dam break (10 m reservoir behind a wall, dx = 0.05 m, 200
    particles, 1 s, 227 / 220 steps): relative L1 error of the depth measured
    3.5e-3 (cubic spline; 2.2e-3 at the default 1.0) / 2.6e-3 (Wendland C2),
    asserted 5e-3; lattice noise (rms second difference of h in the still
    reservoir) 5e-7 / 2e-8 m, asserted 1e-5 m (0.75, forced past the schema,
    gives 5e-4 m); energy drift +4.2e-5, asserted 3e-4. A ratio below the
    floor is refused by the schema."""
    case = dam_case(0.0, 1.0, L=10.0, dx=0.05, back_wall=True, snapshots=20,
                    numerics=dict(kernel=kernel, smoothing_ratio=0.8))
    run = run_dict(case)
    check_invariants(case, run, 180)
    assert energy_drift(case, run) <= 3e-4
    f = run.last.phases["fluid"]
    x, h = f["position"][:, 0], f["height"]
    he, _ = ritter(x, run.last.time)
    assert relative_l1(h, he, f["volume"]) <= 5e-3
    still = x < -4.0
    assert np.sqrt(np.mean(np.diff(h[still], 2) ** 2)) <= 1e-5
    case["numerics"]["smoothing_ratio"] = 0.79
    with pytest.raises(Exception, match="smoothing_ratio"):
        Case.model_validate(case)


# --------------------------------------------------------------------- 2D
def _column_2d(h_s, h_w, *, slope=0.0, phi=None, drag=None, numerics=None):
    case = dict(
        dimension=2,
        phases=_phases(h_s, h_w, phi),
        initial=[dict(region=dict(shape="rectangle", x_min=-0.5, x_max=0.5, y_min=-0.5, y_max=0.5),
                      h_s=h_s, h_w=h_w)],
        numerics=dict(particle_spacing=0.05, **_numerics(numerics)),
        time=dict(end=0.5, snapshot_interval=0.05),
    )
    return _bed_and_drag(case, slope, drag)


@pytest.mark.parametrize("integrator, cfl, tol", [("ssprk2", 0.4, 5e-3), ("rk4", 1.4, 1e-4)])
def test_2d_column_collapse(integrator, cfl, tol):
    """2D: a 1 x 1 m water column 0.5 m deep (400 particles, 2D defaults:
    Wendland C2 at smoothing ratio 2) collapses on a flat bed for 0.5 s
    (26 steps with ssprk2 at 0.4, 10 with rk4 at 1.4). Energy drift measured
    +2.6e-3 (ssprk2; second order in dt: +4.9e-3 of E(0) at CFL 0.4, 1.1e-3
    at 0.2, 2.3e-4 at 0.1) and none with rk4 (E falls by 3.5e-5), asserted
    5e-3 and 1e-4; speed / bound 0.57. Splitting off: this is the time
    integration's drift (the next test has the splitting's share)."""
    case = _column_2d(0.0, 0.5, numerics=dict(integrator=integrator, cfl=cfl, splitting=dict(enabled=False)))
    run = run_dict(case)
    check_invariants(case, run, 8)
    assert energy_drift(case, run) <= tol


def test_2d_column_collapse_with_its_fronts_split():
    """The rk4 column of the test above with the default splitting (188 of
    the leading particles split by 0.5 s): a split keeps mass, momentum and
    kinetic energy exactly, but the summation heights around the new pair
    change, and with them the pressure's energy: the drift rises from
    -3.5e-5 to +1.8e-4 of E(0) (asserted <= 3e-4), small beside what the
    front gains (a second-order scheme drifts 2.6e-3 here)."""
    case = _column_2d(0.0, 0.5, numerics=dict(integrator="rk4", cfl=1.4))
    run = run_dict(case)
    check_invariants(case, run, 8)
    assert run.stats.splits.get("fluid", 0) > 100
    assert energy_drift(case, run) <= 3e-4


def test_2d_mixture_on_slope():
    """2D: a saturated 1 x 1 m column (h_s = h_w = 0.25 m, 400 particles per
    phase) on a 30 deg plane with Coulomb 20 deg and Anderson drag 1e-3,
    0.5 s (34 steps): invariants, and the energy (potential of the slope
    included) never exceeds E(0) (friction and drag only take energy)."""
    case = _column_2d(0.25, 0.25, slope=30.0, phi=20.0, drag=1e-3)
    run = run_dict(case)
    check_invariants(case, run, 25)
    assert energy_drift(case, run) <= 1e-12
    assert run.last.phases["solid"]["surface_position"][:, 0].max() > 1.0  # it slides


# ------------------------------------------ the corners at the defaults
CORNERS = {
    "riemann, V_T 1e-5": (lambda: riemann_case(drag=1e-5, numerics=DEFAULTS), None),
    "riemann, V_T 1": (lambda: riemann_case(drag=1.0, numerics=DEFAULTS), None),
    "dry column, Coulomb 60 deg": (lambda: dam_case(1.0, 0.0, phi=60.0, numerics=DEFAULTS), 1e-12),
    "60 deg plane, frictionless": (lambda: dam_case(1.0, 0.0, slope=60.0, numerics=DEFAULTS), 3e-4),
    "60 deg plane, Coulomb 70 deg": (lambda: dam_case(1.0, 0.0, slope=60.0, phi=70.0, numerics=DEFAULTS), 1e-12),
    "1 mm of water": (lambda: dam_case(0.0, 1e-3, L=2.0, dx=0.01, end=2.0 / math.sqrt(G * 1e-3),
                                       numerics=DEFAULTS), 3e-4),
    "1 mm mixture, drag, 30 deg, Coulomb 20": (lambda: dam_case(5e-4, 5e-4, L=2.0, dx=0.01, drag=1e-3, slope=30.0,
                                                               phi=20.0, numerics=DEFAULTS), 1e-12),
    "density ratio 3, drag 1e-3": (lambda: riemann_case(rho_s=3.0 * RHO_W, drag=1e-3, numerics=DEFAULTS), None),
    "0.1 % solid under water, drag": (lambda: riemann_case(drag=1e-3, left=(0.001, 0.999), right=(0.5, 0.5),
                                                           end=0.5, dx=0.1, numerics=DEFAULTS), None),
    "2D mixture on a 30 deg plane": (lambda: _column_2d(0.25, 0.25, slope=30.0, phi=20.0, drag=1e-3,
                                                        numerics=DEFAULTS), 1e-12),
}


@pytest.mark.parametrize("name", list(CORNERS))
def test_matrix_corners_at_the_default_numerics(name):
    """The extremes of the matrix above (weakest and strongest drag, 60 deg
    friction and slopes, millimetre layers, density ratio 3, the buoyancy
    limit, 2D) at the default numerics (RK4 at CFL 1.0): the invariants of
    check_invariants (at least 10 steps), and the energy drift where it is
    an invariant: at most 3e-4 without friction, never above E(0) with it.
    Measured: 19 (2D) to 265 steps; speed / bound 0.08 (between walls) to
    0.71 (1 mm of water); the energy never above E(0) in any case with an
    energy invariant (ssprk2 at 0.4 gains up to +8.5e-5 without friction);
    the mixture energy of the 0.1 % solid under water +3.8e-4 (no invariant)."""
    build, drift_tol = CORNERS[name]
    case = build()
    assert "integrator" not in case["numerics"]
    run = run_dict(case)
    check_invariants(case, run, 10)
    if drift_tol is not None:
        assert energy_drift(case, run) <= drift_tol


# ----------------------------------------------------------- drag and dt
def test_drag_step_converges_in_dt():
    """Phases locked by drag (V_T = 1e-3) with a uniform porosity are plain
    shallow water of density rho_m: Ritter (10 m reservoir behind a wall,
    200 particles per phase, 1 s). Refining dt must not make the answer worse
    nor pump energy into it: the local step's slip is the difference of the
    two phases' interpolated velocities (numerics/local_step.py). Measured,
    CFL 0.4 / 0.1 / 0.05 (166 / 642 / 1,276 steps): L1 of the flow depth
    1.98e-3 / 1.74e-3 / 1.74e-3, mixture energy never above E(0); asserted
    L1 <= 2.5e-3 at each, the finer within 5% of each other, drift <= 1e-12.
    (With the slip formed from the particle's own velocity, as before,
    the interpolation's smoothing error was removed once per step: 3.8e-3 /
    1.0e-2 / 1.9e-2 and drift +5.2e-4 / +7.2e-3.)"""
    out = {}
    for cfl in (0.4, 0.1, 0.05):
        case = dam_case(0.5, 0.5, L=10.0, dx=0.05, back_wall=True, drag=1e-3, numerics=dict(cfl=cfl))
        run = run_dict(case)
        check_invariants(case, run, 150)
        f = run.last.phases["fluid"]
        he, _ = ritter(f["position"][:, 0], run.last.time)
        l1 = relative_l1(f["flow_depth"], he, f["volume"] * f["flow_depth"] / f["height"])
        out[cfl] = (l1, energy_drift(case, run))
    assert all(l1 <= 2.5e-3 and drift <= 1e-12 for l1, drift in out.values()), out
    assert abs(out[0.05][0] - out[0.1][0]) <= 0.05 * out[0.1][0], out


# ----------------------------------------------- the scans (run by hand)
def scan_limits():  # pragma: no cover - run by hand: python tests/test_stability.py
    """Largest stable CFL per integrator (sloshing box, 20 s) and smallest
    smoothing ratio (Ritter, 1 s), as reported in the module docstring."""
    ref = 0.946  # largest speed after 2 s, rk4 at CFL 0.2
    for integrator, cfls in (("euler", (0.05, 0.1, 0.15, 0.2, 0.4)), ("ssprk2", (0.5, 0.6, 0.65, 0.7, 0.8, 1.0)),
                             ("ssprk3", (1.0, 1.1, 1.2, 1.3)), ("rk4", (1.3, 1.4, 1.5, 1.6, 1.7))):
        for dx in (0.1, 0.05):
            for cfl in cfls:
                case = box_case(integrator, cfl, 20.0, dx)
                run = run_dict(case)
                es = np.array([energy(case, s)[0] for s in run.snapshots])
                vmax = box_speeds(run)[1] if run.stats.status == "complete" else float("inf")
                ok = run.stats.status == "complete" and vmax <= 1.03 * ref and np.diff(es).max() <= 0.0
                print(f"{integrator:7s} dx={dx:4.2f} cfl={cfl:4.2f} {run.stats.status:8s} steps={run.stats.steps:6d} "
                      f"vmax/ref={vmax / ref:.3f} rise={np.diff(es).max() / es[0]:+.1e} {'stable' if ok else 'UNSTABLE'}",
                      flush=True)
    for kernel in ("cubic_spline", "wendland_c2"):
        for eta in (0.6, 0.7, 0.75, 0.8, 0.9, 1.0, 1.2):
            case = dam_case(0.0, 1.0, L=10.0, dx=0.05, back_wall=True, numerics=dict(kernel=kernel, smoothing_ratio=1.0))
            c = Case.model_validate(case)
            object.__setattr__(c.numerics, "smoothing_ratio", eta)  # past the schema's floor on purpose
            try:
                run = run_case(c)
            except Exception as exc:  # below ~0.5 the neighbour grid overflows
                print(f"{kernel} eta={eta}: {exc}")
                continue
            f = run.last.phases["fluid"]
            x, h = f["position"][:, 0], f["height"]
            l1 = relative_l1(h, ritter(x, run.last.time)[0], f["volume"]) if run.last.time > 0 else float("nan")
            noise = np.sqrt(np.mean(np.diff(h[x < -4.0], 2) ** 2))
            print(f"{kernel} eta={eta:4.2f} {run.stats.status} L1={l1:.2e} noise={noise:.1e} m {run.stats.message[:60]}",
                  flush=True)


if __name__ == "__main__":  # pragma: no cover
    scan_limits()
