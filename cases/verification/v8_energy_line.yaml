# MODEL.md check V8: the energy line. A block released on a 30 deg plane that
# turns (circular arc of 10 m radius) into a horizontal runout, Coulomb
# friction mu = tan(20 deg), centripetal term off: its centre of mass travels
# H / mu horizontally in total (H its drop), whatever the shape of the path.
#
#   debrisflow run cases/verification/v8_energy_line.yaml
#
# Terrain: debrisflow.terrain_library.plane_to_flat (generated, 0.5 m cells),
# 100 m of slope (Z = 50 m at the top) and 100 m of flat. The block, 10 m x
# 10 m x 1 m (bed-normal), starts 10-20 m below the top. Measured: 1.010 H / mu
# (at rest at 16.5 s; required within 5 %; with a smooth ramp in
# tests/test_dtm_runs.py 1.009); with `curvature: true` the concave transition
# loads the bed and the travel is about 9 % shorter.

title: "V8: energy line on a plane running onto a flat bed"
description: >-
  2D, dry grains (rho_s 2000 kg/m^3), Coulomb 20 deg (total stress), a 10 m x
  10 m x 1 m block on a 30 deg plane with a 10 m radius transition to a flat;
  curvature term off; runs until at rest.

dimension: 2
gravity: 9.81                  # (m/s^2)

bed:
  type: dtm
  generated:
    name: plane_to_flat
    cell_size: 0.5             # (m)
    parameters: {angle_deg: 30.0, slope_length: 100.0, flat_length: 100.0, width: 80.0, transition_radius: 10.0}
  curvature: false             # V8: no centripetal load

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 20.0 # mu = tan(20 deg) = 0.364
    basal_normal_stress: total

initial:
  - region: {shape: rectangle, x_min: -77.94, x_max: -69.28, y_min: -5.0, y_max: 5.0}   # 10-20 m below the top (m)
    h_s: 1.0                   # bed-normal (m)
    h_w: 0.0

numerics:
  particle_spacing: 0.5        # (m)

time:
  end: 60.0                    # (s), a safety net: the run stops at rest
  snapshot_interval: 5.0       # (s)
  stop: {}

output:
  directory: runs/v8_energy_line
