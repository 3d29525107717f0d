# A Sham-Tseng-San-Tsuen-like debris flow (Hong Kong, 23 August 1999; paper
# section 4.3) on terrain the project generates (no data file needed):
#
#   debrisflow run cases/terrain/sham_tseng_like.yaml
#
# Terrain: debrisflow.terrain_library.sham_tseng_like (2 m cells, 650 m x 240 m):
# a 38 deg source slope, a drainage channel (24 m wide, 3 m deep) cut into a
# planar hillslope of 27 deg, easing to a 4 deg fan about 370-400 m from the
# source, 171 m of drop from the release to the fan. Not the real terrain:
# the travel angle is comparable with the observed one only roughly.
#
# The paper's parameters: 600 m^3, phi_b = 31 deg, rho_s 2400, rho_w 1000,
# rho_m 2000 kg/m^3 (porosity n = 0.2857), Anderson drag V_T = 3e-2 m/s,
# m = 1, initial heights 0.1-5 m: here a paraboloid heap of 5 m at its centre
# (bed-normal) over a disk of 7.76 m radius at the head of the channel,
# 600 m^3. The report prints the travel angle beside the observed 24 deg.

title: "Sham Tseng San Tsuen-like debris flow (generated terrain)"
description: >-
  600 m^3 of saturated colluvium (n = 0.29) released at the head of a channel
  on a generated hillslope; phi_b 31 deg, Anderson drag V_T = 3e-2 m/s; runs
  until the flow is at rest.

dimension: 2
gravity: 9.81

bed:
  type: dtm
  generated:
    name: sham_tseng_like
    cell_size: 2.0             # (m)
  curvature: true

phases:
  solid:
    density: 2400.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 31.0
    basal_normal_stress: total # as the paper's runs behave (MODEL.md: its dam break 4.2 matches the
                               # total form); with the effective stress the travel angle is 17.7 deg
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: anderson
  terminal_velocity: 3.0e-2    # V_T (m/s)
  exponent: 1.0

initial:
  - region: {shape: disk, center: [30.0, 0.0], radius: 7.76}   # map coordinates (m)
    profile: paraboloid        # h = 5 (1 - r^2/R^2): 5 m at the centre
    height: 5.0                # bed-normal (m); pi R^2 h / (2 cos 38) = 600 m^3
    porosity: 0.2857           # rho_m = 2000 kg/m^3

numerics:
  particle_spacing: 0.5        # (m): about 760 particles per phase

time:
  end: 120.0                   # (s): the front stops at 348 m by 40 s, but pore water draining
                               # from the deposit drags thin grains along at a few cm/s, so the
                               # stop criterion is not met before the end
  snapshot_interval: 10.0
  stop:
    min_height: 0.01           # (m): films thinner than this do not count

output:
  directory: runs/sham_tseng_like
  observed_travel_angle_deg: 24.0
