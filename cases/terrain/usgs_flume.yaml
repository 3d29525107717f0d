# The USGS debris-flow flume (Iverson et al. 2010), generated from its published
# geometry by debrisflow.terrain_library.usgs_flume (no data file needed):
#
#   debrisflow run cases/terrain/usgs_flume.yaml
#
# A 2 m wide rectangular channel at 31 deg for 78 m below the gate (x = 0), a
# circular transition of 10 m radius, then a 2.5 deg runout pad (40 m x 30 m)
# on which the flow spreads freely. The channel's side walls and the hopper's
# back wall are reflecting polyline walls (a DTM cannot hold vertical walls).
# The hopper (4.7 m long behind the gate) holds 10 m^3 as a uniform layer
# 1.064 m deep normal to the bed (the real hopper is a wedge against the gate),
# solid fraction 0.62 (porosity 0.38), grains 2700 and fluid 1100 kg/m^3.
# The gate opens at t = 0. The generated DTM is written to
# <output>/rasters/elevation.tif with the other rasters.
#
# Material: phi_b = 26 deg on the grains' total weight gives the drag-locked
# mixture an apparent friction of about 21 deg; Anderson drag (V_T = 3e-2 m/s)
# keeps the phases together while the pore water drains.

title: "USGS debris-flow flume (generated geometry)"
description: >-
  10 m^3 of saturated sand-gravel released from the hopper of the USGS flume:
  78 m at 31 deg, 10 m radius transition, 2.5 deg runout pad; walls along the
  channel; runs until the flow is at rest on the pad.

dimension: 2
gravity: 9.81

bed:
  type: dtm
  generated:
    name: usgs_flume
    cell_size: 0.25            # (m)
    parameters:
      pad_length: 60.0         # (m) the real pad is ~ 25 m; longer so that nothing leaves the DTM
  curvature: true              # centripetal load in the transition

phases:
  solid:
    density: 2700.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 26.0
    basal_normal_stress: total  # grains' full weight: with hydrostatic pore pressure only (effective)
                                # the mixture's apparent friction is ~13 deg and it runs off the pad
  fluid:
    density: 1100.0            # rho_w (kg/m^3), muddy water

drag:
  law: anderson
  terminal_velocity: 3.0e-2    # V_T (m/s)
  exponent: 1.0

initial:
  - region:
      shape: polygon           # the hopper, map coordinates (m)
      vertices: [[-4.0287, -1.0], [0.0, -1.0], [0.0, 1.0], [-4.0287, 1.0]]
    height: 1.06383            # bed-normal (m): 10 m^3
    porosity: 0.38             # solid fraction 0.62

walls:
  - type: polyline             # channel sides and the hopper's back wall, open onto the pad
    points: [[71.5732, -1.0], [-4.0287, -1.0], [-4.0287, 1.0], [71.5732, 1.0]]

numerics:
  particle_spacing: 0.1        # (m): about 800 particles per phase

time:
  end: 40.0                    # (s): the grains are at rest by ~16 s, but pore
  snapshot_interval: 2.0       # water keeps draining out of the deposit at
  stop: {}                     # 0.06-0.1 m/s, so the run ends here

output:
  directory: runs/usgs_flume
