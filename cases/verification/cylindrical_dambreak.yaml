# The cylindrical dam break of Rodriguez-Paz & Bonet (2005), for comparison with
# the PySPH shallow-water figure in MODEL.md section 6 (5,100 particles, 1 s
# simulated, about 51 s in its loop on 2 threads):
#
#   debrisflow run cases/verification/cylindrical_dambreak.yaml
#
# A column of water 1 m deep and 0.5 m in radius, at rest on a flat
# frictionless bed, collapses and spreads radially (no exact solution: a 2D
# shallow-water wave, the radial analogue of Ritter's dam break; its front
# moves at about 2 sqrt(g h0) = 6.3 m/s at first, slowing as it thins).
# Particles on a centre particle and 40 concentric rings (r_k = k dr,
# dr = 0.5 / 40.5 m, about 2 pi k on ring k): 5,153 particles, as in the
# paper's set-up.

title: "Cylindrical dam break (Rodriguez-Paz & Bonet 2005)"
description: >-
  2D, water only (rho_w 1000 kg/m^3), a cylinder 1 m deep and 0.5 m in radius
  released at rest on a flat frictionless bed; 1 s; 5,153 particles on
  concentric rings. The PySPH comparison of MODEL.md section 6.

dimension: 2
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

initial:
  - region: {shape: disk, center: [0.0, 0.0], radius: 0.5}   # (m)
    h_s: 0.0                   # (m)
    h_w: 1.0                   # (m)

numerics:
  particle_spacing: 0.0123     # (m): 40 rings, 5,153 particles

time:
  end: 1.0                     # (s)
  snapshot_interval: 0.25      # (s)

output:
  directory: runs/cylindrical_dambreak
  front_threshold: 0.01        # (m)
