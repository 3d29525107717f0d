# MODEL.md check V6: the radial paraboloid, a 2D check of the plan-view engine.
#
#   debrisflow run cases/verification/v6_paraboloid_2d.yaml
#
# A paraboloid of water h = h0 (1 - r^2 / R0^2), h0 = 1 m, R0 = 1 m, at rest on a
# flat frictionless bed, spreads self-similarly:
#   h = h0 (R0/R)^2 (1 - r^2/R^2),  u_r = r R'/R,  R(t)^2 = R0^2 + 2 g h0 t^2,
# so at t = 0.5 s the edge is at R = 2.43 m. The particles start on a centre
# particle and concentric rings (about 5,000 at dx = 0.025 m); the relative L1
# error of the depth is about 4e-3 there (tests/test_verification_2d.py).

title: "V6: radial paraboloid, 2D, flat frictionless bed"
description: >-
  2D, water only (rho_w 1000 kg/m^3), disk of radius 1 m with the paraboloid
  profile h = 1 (1 - r^2) m at rest; no walls, no friction; 0.5 s. Exact answer
  in debrisflow.verification.exact.paraboloid (MODEL.md V6).

dimension: 2
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

initial:
  - region: {shape: disk, center: [0.0, 0.0], radius: 1.0}   # (m)
    h_s: 0.0                   # (m)
    h_w: 1.0                   # (m): the paraboloid's centre depth h0
    profile: paraboloid        # h = h_w (1 - r^2 / R^2)

numerics:
  particle_spacing: 0.025      # dx (m): about 5,000 particles

time:
  end: 0.5                     # (s)
  snapshot_interval: 0.1       # (s)

output:
  directory: runs/v6_paraboloid_2d
  front_threshold: 0.01        # (m)
