# MODEL.md check V7 (granular part): a heap flatter than the friction angle stays
# at rest.
#
#   debrisflow run cases/verification/v7_heap_at_rest.yaml
#
# The schema has neither a bump bed (for the lake at rest) nor a cone profile,
# so this is the 1D version: a uniform layer of dry grains, 1 m deep (normal to
# the bed), on a plane inclined at 20 deg with Coulomb friction 30 deg. Gravity
# along the slope, g sin(20) = 3.36 m/s^2, is below what friction can hold,
# g cos(20) tan(30) = 5.32 m/s^2, so nothing may move: the velocities must stay
# exactly zero (below 1e-6 m/s after 10 s) and the particles where they are.
#
# Walls at both ends of the layer: a free edge of a uniform layer has a steep
# surface (h drops to 0 over a kernel length) whose pressure gradient no friction
# angle below 90 deg can hold, so a free-ended layer would slump at its edges.
# Between the walls the surface is flat everywhere (|tan(20) - dh/dx| = 0.36 <
# tan(30) = 0.58).

title: "V7: uniform grain layer at rest on a 20 deg incline (Coulomb 30 deg)"
description: >-
  1D inclined plane 20 deg, dry grains (rho_s 2000 kg/m^3) 1 m deep on [-5, 5] m
  along the slope between walls at -5 and 5 m, Coulomb 30 deg > 20 deg: must
  stay at rest (velocities below 1e-6 m/s after 10 s). Stands in for the heap at
  rest of MODEL.md V7 (no cone profile or bump bed in the schema yet).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: inclined_plane
  angle_deg: 20.0              # theta (deg)
  direction_deg: 0.0           # downhill towards +x

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 30.0 # phi_b (deg), above the slope angle
    basal_normal_stress: total # dry

initial:
  - region: {shape: interval, x_min: -5.0, x_max: 5.0}    # along the slope (m)
    h_s: 1.0                   # normal to the bed (m)
    h_w: 0.0                   # dry (m)

walls:
  - {type: point, x: -5.0}     # (m, along the slope)
  - {type: point, x: 5.0}      # (m)

numerics:
  particle_spacing: 0.05       # dx (m): 200 particles

time:
  end: 10.0                    # (s)
  snapshot_interval: 2.0       # (s)
  # no stop criterion: the kinetic energy is zero throughout, there is no peak

output:
  directory: runs/v7_heap_at_rest
