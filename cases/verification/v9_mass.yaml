# MODEL.md check V9: each phase's mass is conserved to round-off (no erosion).
#
#   debrisflow run cases/verification/v9_mass.yaml
#
# A small two-phase dam break sloshing in a closed 1D basin: a saturated column
# (h_s = 0.4 m, h_w = 0.6 m) on [0, 2] m released between walls at x = 0 and
# 6 m, with Coulomb friction on the grains and Darcy drag between the phases. The
# mass of each phase, rho_a times the sum of its particles' constant volumes, must
# be the same at the end as at the start: report.json `phases.<phase>.mass.lost`
# = 0 to 1e-12 relative (each particle's volume never changes and no particle
# leaves the basin).

title: "V9: mass of each phase in a closed two-phase dam break"
description: >-
  1D flat bed, closed basin with walls at 0 and 6 m, saturated column h_s = 0.4,
  h_w = 0.6 m on [0, 2] m; rho_s 2650, rho_w 1000 kg/m^3; Coulomb 25 deg
  (effective stress), Darcy drag k = 1e-8 m^2, mu = 1e-3 Pa s; end 3 s. Each
  phase's mass is conserved to 1e-12 relative (MODEL.md V9).

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  solid:
    density: 2650.0            # rho_s (kg/m^3)
    basal:
      law: coulomb
      friction_angle_deg: 25.0 # phi_b (deg)
    basal_normal_stress: effective
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: darcy                   # C_d = n^2 mu_w / k
  permeability: 1.0e-8         # k (m^2)
  viscosity: 1.0e-3            # mu_w (Pa s)

initial:
  - region: {shape: interval, x_min: 0.0, x_max: 2.0}     # (m)
    height: 1.0                # h (m)
    porosity: 0.6              # n (-): h_s = 0.4 m, h_w = 0.6 m

walls:
  - {type: point, x: 0.0}      # (m)
  - {type: point, x: 6.0}      # (m)

numerics:
  particle_spacing: 0.02       # dx (m): 100 particles per phase

time:
  end: 3.0                     # (s)
  snapshot_interval: 0.5       # (s)

output:
  directory: runs/v9_mass
