# MODEL.md check V1: Ritter's dam break, fluid only, frictionless flat dry bed.
#
#   debrisflow run cases/verification/v1_ritter.yaml
#
# Water 1 m deep fills [-10, 0] m behind a wall at x = -10 m; the dam at x0 = 0 is
# removed at t = 0. With c0 = sqrt(g h0) = 3.132 m/s the exact solution is, for
# x0 - c0 t < x <= x0 + 2 c0 t,
#     h = (2 c0 - (x - x0)/t)^2 / (9 g),   u = 2/3 ((x - x0)/t + c0),
# h = h0 behind and 0 ahead. By t = 1 s the rarefaction has reached x = -3.13 m,
# far from the wall, and the tip is at x = 6.26 m.
# Accuracy target (tests): relative L1 error of h at most 1e-3 at t = 1 s with
# these 800 particles; the h = 0.1 m point within 2 cm of the exact one.

title: "V1: Ritter dam break (fluid, dry bed)"
description: >-
  Fluid only, flat frictionless bed, reservoir [-10, 0] m 1 m deep behind a wall
  at -10 m, dam at 0, dry bed downstream; 800 particles; end 1 s. Exact Ritter
  solution (MODEL.md V1).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  fluid:
    density: 1000.0            # rho_w (kg/m^3)
    basal:
      law: none                # frictionless

initial:
  - region: {shape: interval, x_min: -10.0, x_max: 0.0}   # the reservoir (m)
    h_s: 0.0                   # (m): no solid
    h_w: 1.0                   # h0 (m)

walls:
  - {type: point, x: -10.0}    # (m)

numerics:
  particle_spacing: 0.0125     # dx (m): 800 particles in the 10 m reservoir

time:
  end: 1.0                     # (s)
  snapshot_interval: 0.25      # (s)

output:
  directory: runs/v1_ritter
