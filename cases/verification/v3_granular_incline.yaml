# MODEL.md check V3: granular dam break on an incline (Mangeney et al. 2000).
#
#   debrisflow run cases/verification/v3_granular_incline.yaml
#
# Dry grains 1 m deep (normal to the bed) on a plane inclined at theta = 22 deg,
# basal Coulomb friction delta = 21 deg < theta. Case coordinates are along the
# slope (x downhill) and heights normal to it. The gate is at x0 = 0. With
#     m = g sin(theta) - g cos(theta) tan(delta) = 0.18339 m/s^2,
#     c0 = sqrt(g h0 cos(theta)) = 3.0159 m/s,
# the exact solution for an infinite reservoir is, for
# x0 + m t^2/2 - c0 t < x <= x0 + m t^2/2 + 2 c0 t,
#     h = (2 c0 - (x - x0)/t + m t/2)^2 / (9 g cos(theta)),
#     u = 2/3 ((x - x0)/t + c0 + m t),
# and h = h0, u = m t behind. At t = 5 s the fan spans -12.79 m to 32.45 m.
#
# Reservoir length: the back wall starts its own rarefaction (the reservoir
# slides away from it at u = m t), whose head reaches -L + m t^2/2 + c0 t; it
# must stay behind the dam rarefaction's tail x0 + m t^2/2 - c0 t, so
# L > 2 c0 t = 30.2 m at t = 5 s. L = 40 m leaves 10 m of undisturbed plateau.

title: "V3: granular dam break on a 22 deg incline (Mangeney)"
description: >-
  1D inclined plane 22 deg, dry grains (rho_s 2000 kg/m^3), Coulomb 21 deg,
  h0 = 1 m (bed-normal) on [-40, 0] m along the slope behind a wall at -40 m;
  end 5 s. Exact solution of Mangeney et al. 2000 (MODEL.md V3); the reservoir
  is long enough that the back wall's rarefaction does not reach the fan by 5 s.

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: inclined_plane
  angle_deg: 22.0              # theta (deg)
  direction_deg: 0.0           # downhill towards +x

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 21.0 # delta (deg)
    basal_normal_stress: total # dry: rho_s g cos(theta) h_s

initial:
  - region: {shape: interval, x_min: -40.0, x_max: 0.0}   # along the slope (m)
    h_s: 1.0                   # h0, normal to the bed (m)
    h_w: 0.0                   # dry (m)

walls:
  - {type: point, x: -40.0}    # the back wall (m, along the slope)

numerics:
  particle_spacing: 0.04       # dx (m): 1,000 particles

time:
  end: 5.0                     # (s)
  snapshot_interval: 1.0       # (s)

output:
  directory: runs/v3_granular_incline
