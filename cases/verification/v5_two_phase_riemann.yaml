# MODEL.md check V5: the paper's case 4.1 (cases/paper/riemann_4_1.yaml) up to
# t = 2 s, before the waves reach the walls (t < 2.69 s).
#
#   debrisflow run cases/verification/v5_two_phase_riemann.yaml
#
# Two saturated states meet at a gate at x = 0 between walls at -10 and 10 m;
# the strong Anderson drag (V_T = 1e-3 m/s) locks the phases together, so the
# exact answer is the variable-density shallow-water Riemann solution:
#   left shock at -3.71224 m/s, from h = 1.04 m to h = 1.26670 m;
#   contact at u* = -0.66438 m/s, where h jumps to 1.14206 m (rho_m h^2
#   continuous) and the porosity jumps from 0.692 (left) to 0.391 (right);
#   rarefaction from 2.68280 to 3.67937 m/s back to h = 1.38 m.
# (Without the grad n buoyancy term one would get a single state h = 1.20383 m,
# u = -0.48574 m/s instead.) Accuracy target (tests) at t = 2 s with 1,000
# particles per phase: relative L1 error of the flow depth at most 2e-3, of h_s
# and h_w at most 5e-3, overshoot at the shock below 0.5 %.

title: "V5: two-phase Riemann problem (paper 4.1) to t = 2 s"
description: >-
  1D, flat frictionless bed, walls at -10 and 10 m, gate at 0. Left h_s = 0.32,
  h_w = 0.72 m; right h_s = 0.84, h_w = 0.54 m; rho_s 2000, rho_w 1000 kg/m^3;
  Anderson drag V_T = 1e-3 m/s, m = 1. 1,000 particles per phase; end 2 s,
  before the waves reach the walls. Exact answer: MODEL.md check V5.

dimension: 1                   # profiles along x (m)
gravity: 9.81                  # g (m/s^2)

bed:
  type: horizontal             # flat bed z = 0

phases:
  solid:
    density: 2000.0            # grain density rho_s (kg/m^3)
    basal:
      law: none                # tan(phi) = 0: no basal friction
  fluid:
    density: 1000.0            # pore-fluid density rho_w (kg/m^3)

drag:
  law: anderson                # C_d = n (1-n) (rho_s - rho_w) g / (V_T n^m)
  terminal_velocity: 1.0e-3    # V_T (m/s)
  exponent: 1.0                # m (-)

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # left state (m)
    h_s: 0.32                  # solid height (m)
    h_w: 0.72                  # fluid height (m): h = 1.04 m, n = 0.692
  - region: {shape: interval, x_min: 0.0, x_max: 10.0}    # right state (m)
    h_s: 0.84                  # (m)
    h_w: 0.54                  # (m): h = 1.38 m, n = 0.391

walls:                         # reflecting walls at x (m)
  - {type: point, x: -10.0}
  - {type: point, x: 10.0}

numerics:
  particle_spacing: 0.02       # dx (m): 1,000 particles per phase over 20 m
  # Everything else (kernel, smoothing ratio, integrator, CFL number, shock
  # capturing) takes the defaults of docs/case_reference.md (RK4 at CFL 1.0,
  # the paper's integrator).

time:
  end: 2.0                     # (s): the waves reach the walls at 2.69 s
  snapshot_times: [0.5, 1.0, 1.5, 2.0]   # (s); t = 0 is always written

output:
  directory: runs/v5_two_phase_riemann  # relative to this file
