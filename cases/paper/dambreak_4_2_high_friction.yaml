# Pastor et al. (2017), section 4.2, Fig. 8, as MODEL.md check V10 sets it up:
# the two-phase dam break with a very high basal friction, tan(phi_b) = 19, and
# no drag.
#
#   debrisflow run cases/paper/dambreak_4_2_high_friction.yaml
#
# The column of dambreak_4_2_drag.yaml (h_s = 4 m, h_w = 6 m behind a wall at
# x = -10 m, gate at 0). The grains barely move: the friction (on the effective
# normal stress) holds them near the gate, while the water drains out of the
# grain column and runs away over the frictionless bed. The snapshot times are
# those of the paper's Fig. 8.
#
# No stop criterion (the water never stops): a fixed end time of 3 s.
# Reference (MODEL.md V10): the solid ends 1.8 m beyond the gate (check: within
# 3 m of it), the fluid runs away.

title: "Paper 4.2: two-phase dam break, tan(phi) = 19, no drag (Fig. 8)"
description: >-
  1D flat bed, wall at -10 m, reservoir [-10, 0] m with h_s = 4, h_w = 6 m;
  rho_s 2000, rho_w 1000 kg/m^3; Coulomb friction angle atan(19) = 86.987 deg on
  the effective normal stress; no drag. Fixed end time 3 s, no stop criterion
  (the water runs on). Reference: the solid stays within 1.8 m of the gate while
  the water leaves (MODEL.md V10).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 86.98721249581666   # phi_b = atan(19) (deg)
    basal_normal_stress: effective            # sigma_n = (rho_s - rho_w) g h_s
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: none

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # (m)
    h_s: 4.0                   # (m)
    h_w: 6.0                   # (m)

walls:
  - {type: point, x: -10.0}    # (m)

numerics:
  particle_spacing: 0.05       # dx (m)

time:
  end: 3.0                     # (s)
  snapshot_times: [0.0, 0.25, 1.0, 2.0, 3.0]   # the paper's Fig. 8 (s)

output:
  directory: runs/dambreak_4_2_high_friction
  front_threshold: 0.01        # (m)
