# Ryggfonn (Grasdalen, western Norway): a real 5 m DTM and a real release
# footprint, read from ../shared/data/ryggfonn (not shipped with the project;
# the test of this case skips with a reason where the data is absent):
#
#   debrisflow run cases/terrain/ryggfonn.yaml
#
# dtm.tif: 459 x 633 cells of 5 m, EPSG:32632 (UTM 32N), elevations 566-1619 m.
# release_thickness.asc (+ .prj, same grid): 508 cells, 1 m (0.04-0.96 m on the
# edge cells), read as bed-normal thickness: 14,900 m^3 on the 25-45 deg
# slopes of the release area (11,160 m^3 if it were vertical thickness).
# The site is NGI's avalanche test site; here it serves as real, steep,
# channelled terrain for a saturated debris flow (porosity 0.4, grains 2650,
# water 1000 kg/m^3, Coulomb 25 deg on the grains' total weight, Anderson drag).
# The flow runs north-west down to the basin floor about 1.5 km away.

title: "Ryggfonn: debris flow on a real 5 m DTM"
description: >-
  14,900 m^3 of saturated debris (porosity 0.4) released from the real Ryggfonn
  release footprint on the real 5 m DTM; Coulomb 25 deg (total stress),
  Anderson drag V_T = 3e-2 m/s; runs until the flow is at rest.

dimension: 2
gravity: 9.81

bed:
  type: dtm
  file: ../../../shared/data/ryggfonn/dtm.tif
  curvature: true

phases:
  solid:
    density: 2650.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 25.0
    basal_normal_stress: total
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: anderson
  terminal_velocity: 3.0e-2    # V_T (m/s)
  exponent: 1.0

initial:
  - region:
      shape: raster
      thickness: ../../../shared/data/ryggfonn/release_thickness.asc   # (m), bed-normal
    porosity: 0.4

numerics:
  particle_spacing: 2.5        # (m): about 2,300 particles per phase

time:
  end: 200.0                   # (s), a safety net: the run stops at rest
  snapshot_interval: 10.0
  stop:
    min_height: 0.01           # (m): pore water draining from the deposit in a film of millimetres
                               # keeps moving long after the debris has stopped

output:
  directory: runs/ryggfonn
