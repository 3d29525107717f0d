# Pastor et al. (2017), section 4.2, as MODEL.md check V10 sets it up: the
# two-phase dam break on a flat bed WITHOUT drag, effective basal stress.
#
#   debrisflow run cases/paper/dambreak_4_2_no_drag.yaml
#
# The column of dambreak_4_2_drag.yaml (h_s = 4 m, h_w = 6 m behind a wall at
# x = -10 m, gate at 0) with the phases uncoupled: the grains (Coulomb 45 deg on
# the effective normal stress (rho_s - rho_w) g h_s) decelerate and stop while
# the inviscid water runs on over the frictionless bed and never stops.
#
# No stop criterion: the kinetic energy of the fluid never falls to a small
# fraction of its peak, so the run goes to a fixed end time, 10 s, by which the
# solid has come to rest (it keeps creeping a few cm under the moving water).
#
# Reference (MODEL.md V10): the solid first stops 37.7 m beyond the gate (18.6 m
# with the total stress, dambreak_4_2_no_drag_total_stress.yaml; the paper shows
# 30 m); the fluid runs far beyond the solid.

title: "Paper 4.2: two-phase dam break without drag (effective stress)"
description: >-
  1D flat bed, wall at -10 m, reservoir [-10, 0] m with h_s = 4, h_w = 6 m;
  rho_s 2000, rho_w 1000 kg/m^3; Coulomb 45 deg on the effective normal stress;
  no drag. Fixed end time 10 s and no stop criterion, because the frictionless
  water never stops; the solid is at rest by then. Reference: solid runout
  37.7 m, the fluid far beyond (MODEL.md V10).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 45.0 # phi_b (deg)
    basal_normal_stress: effective   # sigma_n = (rho_s - rho_w) g h_s
  fluid:
    density: 1000.0            # rho_w (kg/m^3)
    basal:
      law: none                # inviscid water on a frictionless bed

drag:
  law: none                    # the phases are coupled only by pressure and buoyancy

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # (m)
    h_s: 4.0                   # (m)
    h_w: 6.0                   # (m)

walls:
  - {type: point, x: -10.0}    # (m)

numerics:
  particle_spacing: 0.05       # dx (m)

time:
  end: 10.0                    # (s); no stop criterion (the water never stops)
  snapshot_times: [0.0, 1.25, 2.5, 5.0]   # (s); the end is always written

output:
  directory: runs/dambreak_4_2_no_drag
  front_threshold: 0.01        # (m)
