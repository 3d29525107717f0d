# Pastor et al. (2017), section 4.2, as MODEL.md check V10 sets it up: the
# two-phase dam break on a flat bed, with drag, TOTAL basal stress.
#
#   debrisflow run cases/paper/dambreak_4_2_drag.yaml
#
# A 10 m deep saturated column (h_s = 4 m, h_w = 6 m, porosity 0.6), 10 m long
# behind a wall at x = -10 m, is released at t = 0 (gate at x = 0) onto a flat
# bed. The grains feel Coulomb friction (45 deg) with the TOTAL normal stress
# rho_s g h_s (the grains' full weight, no buoyancy in the friction); the paper's
# Anderson drag (V_T = 1e-3 m/s) locks water and grains together, so both phases
# run out and stop together.
#
# Reference runout (MODEL.md V10, distance from the gate to where h falls below
# 1 cm once the solid has stopped, independent finite-volume solution): 30.3 m
# for both phases, close to the paper's 35 m: the paper's figures match this
# variant, although its text states the effective stress
# (dambreak_4_2_drag.yaml, 60.9 m).

title: "Paper 4.2: two-phase dam break with drag (total stress)"
description: >-
  1D flat bed, wall at -10 m, reservoir [-10, 0] m with h_s = 4, h_w = 6 m;
  rho_s 2000, rho_w 1000 kg/m^3; Coulomb 45 deg on the total normal stress;
  Anderson drag V_T = 1e-3 m/s, m = 1. Runs until the flow is at rest (kinetic
  energy below 1e-4 of its peak, not before 1 s) or 20 s. Reference runout
  30.3 m for both phases (MODEL.md V10; the paper shows 35 m).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 45.0 # phi_b (deg): tan(phi_b) = 1
    basal_normal_stress: total       # sigma_n = rho_s g h_s (the grains' full weight)
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: anderson
  terminal_velocity: 1.0e-3    # V_T (m/s)
  exponent: 1.0                # m (-)

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # the reservoir (m)
    h_s: 4.0                   # (m)
    h_w: 6.0                   # (m): h = 10 m, n = 0.6

walls:
  - {type: point, x: -10.0}    # the back wall (m); the bed is open downstream

numerics:
  particle_spacing: 0.05       # dx (m): 200 particles per phase in the reservoir

time:
  end: 20.0                    # (s): the front has stopped well before
  snapshot_times: [0.0, 1.25, 2.5, 5.0]   # (s); the end (or the time of rest) is always written
  stop:
    kinetic_energy_fraction: 1.0e-4   # at rest: kinetic energy below this fraction of its peak (-)
    min_time: 1.0                     # (s)

output:
  directory: runs/dambreak_4_2_drag_total_stress
  front_threshold: 0.01        # runout measured at h = 1 cm (m)
