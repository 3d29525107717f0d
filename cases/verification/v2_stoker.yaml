# MODEL.md check V2: Stoker's dam break, fluid only, frictionless flat WET bed.
#
#   debrisflow run cases/verification/v2_stoker.yaml
#
# Water 1 m deep fills [-10, 0] m behind a wall at x = -10 m; downstream a layer
# h_r = 0.1 m covers [0, 20] m up to a wall at x = 20 m. The dam at 0 is removed
# at t = 0. Exact solution (MODEL.md V2, g = 9.81): a rarefaction from the
# reservoir (head at -c0 t, c0 = 3.1321 m/s) to the plateau h_m = 0.39617 m,
# u_m = 2.32135 m/s, and a shock running at 3.10513 m/s into the layer. By
# t = 1 s the rarefaction head is at -3.13 m and the shock at 3.11 m: no wave
# reaches either wall.
# Accuracy target (tests): relative L1 error of h at most 1e-3 at t = 1 s with
# these 1,000 reservoir particles.

title: "V2: Stoker dam break (fluid, wet bed)"
description: >-
  Fluid only, flat frictionless bed, reservoir [-10, 0] m 1 m deep behind a wall
  at -10 m, a 0.1 m layer on [0, 20] m up to a wall at 20 m; 1,000 particles in
  the reservoir (2,000 in the layer); end 1 s. Exact Stoker solution (MODEL.md V2).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # the reservoir (m)
    h_s: 0.0                   # (m)
    h_w: 1.0                   # h0 (m)
  - region: {shape: interval, x_min: 0.0, x_max: 20.0}    # the wet bed (m)
    h_s: 0.0                   # (m)
    h_w: 0.1                   # h_r (m)

walls:
  - {type: point, x: -10.0}    # (m)
  - {type: point, x: 20.0}     # (m)

numerics:
  particle_spacing: 0.01       # dx (m): 1,000 particles in the reservoir

time:
  end: 1.0                     # (s)
  snapshot_interval: 0.25      # (s)

output:
  directory: runs/v2_stoker
