# Pastor et al. (2017), section 4.2, as MODEL.md check V10 sets it up: the dry
# granular dam break (the 10 m column, grains only).
#
#   debrisflow run cases/paper/dambreak_4_2_dry.yaml
#
# A 10 m deep column of dry grains, 10 m long behind a wall at x = -10 m, is
# released at t = 0 (gate at 0) onto a flat bed with Coulomb friction 45 deg.
# With no fluid the basal normal stress is the grains' full weight rho_s g h_s
# (effective and total coincide), so this case is the same for both stress
# options. The run stops when the grains are at rest.
#
# Reference runout (MODEL.md V10): 18.0 m beyond the gate (paper: 12 m).

title: "Paper 4.2: dry granular dam break (10 m column)"
description: >-
  1D flat bed, wall at -10 m, reservoir [-10, 0] m of dry grains 10 m deep;
  rho_s 2000 kg/m^3; Coulomb 45 deg on the total normal stress (the only one
  without a fluid). Stops at rest (kinetic energy below 1e-4 of its peak, not
  before 1 s), at the latest at 10 s. Reference runout 18.0 m (MODEL.md V10).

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
    basal_normal_stress: total # sigma_n = rho_s g h_s (no fluid: the only option)
  # no fluid phase: a dry granular flow

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # (m)
    h_s: 10.0                  # (m)
    h_w: 0.0                   # (m): dry

walls:
  - {type: point, x: -10.0}    # (m)

numerics:
  particle_spacing: 0.05       # dx (m): 200 particles

time:
  end: 10.0                    # (s): the grains stop after about 2 s
  snapshot_times: [0.0, 0.5, 1.0, 1.5, 2.0]   # (s); the end (or the time of rest) is always written
  stop:
    kinetic_energy_fraction: 1.0e-4   # (-)
    min_time: 1.0                     # (s)

output:
  directory: runs/dambreak_4_2_dry
  front_threshold: 0.01        # (m)
