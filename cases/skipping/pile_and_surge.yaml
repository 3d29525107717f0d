# Sleeping particles at work: most of the mass stops early, a little keeps
# moving. On a 30 deg plane that runs onto a flat (generated terrain), a pile
# 12 m x 16 m x 2 m of dry grains released on the flat collapses and comes to
# rest within about 2 s; a block 4 m x 4 m x 1 m released 30 m up the slope
# arrives at about 5 s, runs into the back of the pile and pushes it; all is at
# rest at about 13 s.
#
#   debrisflow run cases/skipping/pile_and_surge.yaml
#
# With numerics.sleeping (the default) the pile's particles held at rest sleep
# (skipped) until the block comes near: the run does the same steps and ends
# with the same deposit as with `--set numerics.sleeping.enabled=false` (to
# 1e-3 of the particle spacing: tests/test_sleeping.py), in about 60 % of the
# wall time (benchmarks/results/sleeping.md, which also shows the wall time per
# simulated second falling as the pile falls asleep). The HDF5 time series
# /timeseries/solid/asleep counts the sleepers.

title: "Pile and surge: a deposit at rest, a block arriving"
description: >-
  2D, dry grains (rho_s 2000 kg/m^3), Coulomb 25 deg (total stress), on a
  30 deg plane with a 5 m radius transition to a flat; a 2 m pile on the flat
  and a 1 m block 30 m up the slope; runs until at rest.

dimension: 2
gravity: 9.81                  # (m/s^2)

bed:
  type: dtm
  generated:
    name: plane_to_flat
    cell_size: 0.5             # (m)
    parameters: {angle_deg: 30.0, slope_length: 40.0, flat_length: 40.0, width: 30.0, transition_radius: 5.0}
  curvature: false

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 25.0
    basal_normal_stress: total

initial:
  - region: {shape: rectangle, x_min: 2.5, x_max: 14.5, y_min: -8.0, y_max: 8.0}      # the pile, on the flat (m)
    h_s: 2.0
    h_w: 0.0
  - region: {shape: rectangle, x_min: -33.0, x_max: -29.0, y_min: -2.0, y_max: 2.0}   # the block, on the slope
    h_s: 1.0
    h_w: 0.0

numerics:
  particle_spacing: 0.25       # (m): 3,328 particles
  sleeping: {enabled: true, after_steps: 10}

time:
  end: 30.0                    # (s), a safety net: the run stops at rest
  snapshot_interval: 5.0       # (s)
  stop: {}

output:
  directory: runs/pile_and_surge
