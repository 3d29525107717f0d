# Pastor et al. (2017), section 4.1 = MODEL.md check V5: the two-phase Riemann
# problem of Pelanti, Bouchut & Mangeney (2008).
#
#   debrisflow run cases/paper/riemann_4_1.yaml
#
# A gate at x = 0 separates two saturated states between walls at x = -10 and
# 10 m; the bed is flat and frictionless. The Anderson drag with V_T = 1e-3 m/s
# locks the phases together (relaxation rate ~1e4 1/s), so until the waves reach
# the walls (t < 2.69 s) the exact answer is the variable-density shallow-water
# Riemann solution (MODEL.md V5): a left shock (-3.71224 m/s) to h = 1.26670 m,
# a contact at u* = -0.66438 m/s where h jumps to 1.14206 m and the porosity
# jumps from the left to the right value, and a rarefaction (2.68280 to
# 3.67937 m/s) back to h = 1.38 m. The snapshot times are those of the paper's
# Fig. 3; after 2.69 s the waves reflect from the walls.

title: "Paper 4.1: two-phase Riemann problem (Pelanti-Bouchut-Mangeney)"
description: >-
  1D, flat frictionless bed, walls at -10 and 10 m, gate at 0. Left h_s = 0.32,
  h_w = 0.72 m; right h_s = 0.84, h_w = 0.54 m; rho_s 2000, rho_w 1000 kg/m^3;
  Anderson drag V_T = 1e-3 m/s, m = 1. 1,000 particles per phase. Exact answer
  until t = 2.69 s: MODEL.md check V5.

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
  end: 6.0                     # (s)
  snapshot_times: [0.5, 1.0, 1.5, 2.0, 3.5, 6.0]   # the paper's Fig. 3 (s); t = 0 is always written

output:
  directory: runs/riemann_4_1  # relative to this file
