# MODEL.md check V7 on a DTM: a lake at rest over a bump stays at rest.
#
#   debrisflow run cases/verification/v7_lake_over_bump.yaml
#
# Water with a free surface at 0.5 m in a walled 24 m x 9 m box over a smooth
# bump 0.2 m high (Z = 0.2 exp(-r^2 / 1.5^2), r from (10, 0); generated,
# debrisflow.terrain_library.smooth_bump, 0.1 m cells). With
# bed.pressure: vertical (Saint-Venant, the pressure term in a well-balanced
# form) and the region filled to `surface_elevation`, the velocities stay at
# round-off: 2.8e-8 m/s after 5 s (tests/test_dtm_lake.py). With the default
# bed_normal pressure (Savage-Hutter) the same lake moves (5.7e-3 m/s): its
# steady state over a sloping bed is not the horizontal surface (README).

title: "V7: lake at rest over a bump on a DTM"
description: >-
  2D, water only (rho_w 1000 kg/m^3), free surface 0.5 m over a 0.2 m smooth
  bump in a walled box; bed.pressure vertical; 5 s. Nothing should move.

dimension: 2
gravity: 9.81                  # (m/s^2)

bed:
  type: dtm
  generated:
    name: smooth_bump
    cell_size: 0.1             # (m)
  pressure: vertical

phases:
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

initial:
  - region: {shape: rectangle, x_min: 0.5, x_max: 24.5, y_min: -4.5, y_max: 4.5}   # (m)
    surface_elevation: 0.5     # free surface (m): depth 0.5 - Z
    porosity: 1.0              # water only

walls:
  - type: polyline             # the box (m)
    points: [[0.5, -4.5], [24.5, -4.5], [24.5, 4.5], [0.5, 4.5]]
    closed: true

numerics:
  particle_spacing: 0.25       # (m): 3,456 particles

time:
  end: 5.0                     # (s)
  snapshot_interval: 1.0       # (s)

output:
  directory: runs/v7_lake_over_bump
  rasters: false               # nothing to map
