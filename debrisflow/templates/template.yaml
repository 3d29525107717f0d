# debrisflow case file: a small 1D two-phase dam break on a flat bed.
#
# Run it with      debrisflow run case.yaml
# Change a value   debrisflow run case.yaml --set time.end=2 --set numerics.particle_spacing=0.05
# All fields       docs/case_reference.md (units are SI: m, s, kg, Pa; angles in degrees)
#
# A 10 m long, 1 m deep column of saturated debris (porosity 0.4) rests against
# a wall at x = 0 and is released at t = 0. Grains and pore water are two sets
# of SPH particles coupled by drag; the grains feel Coulomb friction on the bed.

title: "Template: 1D two-phase dam break"
description: "Saturated column, 10 m x 1 m, released against a wall on a flat bed."

# 1 = profiles along x (regions are intervals, walls are points);
# 2 = plan view x, y (rectangles, polygons, disks; polyline walls).
dimension: 1

# Gravity g (m/s^2).
gravity: 9.81

# The bed: horizontal (z = 0), or inclined_plane with angle_deg (deg) and
# direction_deg (deg, downslope direction; 0 or 180 in 1D).
bed:
  type: horizontal

# The two phases. Omit `fluid` for a dry granular flow, `solid` for pure water.
phases:
  solid:
    density: 2650.0            # grain density rho_s (kg/m^3)
    basal:                     # basal shear of the grains: coulomb | voellmy | none
      law: coulomb
      friction_angle_deg: 30.0 # basal friction angle phi_b (deg)
    basal_normal_stress: effective   # effective (buoyant grains) | total
  fluid:
    density: 1000.0            # pore-fluid density rho_w (kg/m^3), below rho_s
    basal:                     # basal shear of the fluid: none | manning
      law: none

# Interphase drag: none | darcy (permeability m^2, viscosity Pa s) |
# anderson (terminal_velocity V_T m/s, exponent m -).
drag:
  law: anderson
  terminal_velocity: 1.0e-3    # V_T (m/s)
  exponent: 1.0                # m (-)

# Initial mass: one or more regions, each with either (height m, porosity -)
# or (h_s m, h_w m); optional velocity (m/s), one component per dimension.
initial:
  - region:
      shape: interval          # 1D: interval [x_min, x_max] (m)
      x_min: 0.0
      x_max: 10.0
    height: 1.0                # total flow depth h (m)
    porosity: 0.4              # n = h_w / h (-): h_s = 0.6 m, h_w = 0.4 m
    velocity: [0.0]            # (m/s)

# Reflecting walls: in 1D points at x (m); in 2D polylines [[x, y], ...] (m).
walls:
  - type: point
    x: 0.0
  - type: point
    x: 30.0

# Discretisation.
numerics:
  particle_spacing: 0.1        # initial particle spacing dx (m): 100 particles per phase here
  kernel: wendland_c2          # cubic_spline | wendland_c2
  smoothing_ratio: 1.2         # eta = l / dx (-)
  integrator: rk4              # euler | ssprk2 | ssprk3 | rk4
  cfl: 1.0                     # CFL number (-), at most 1.4 with rk4
  dt_max: 0.5                  # largest time step (s)
  viscosity:                   # shock capturing: monaghan | none
    type: monaghan
    alpha: 0.5                 # (-)
    beta: 0.0                  # (-)
  threads: 0                   # numba threads, 0 = all cores

# Time span (s) and snapshots.
time:
  end: 1.0                     # end time (s)
  snapshot_interval: 0.1       # a snapshot every 0.1 s (s)
  # stop:                      # stop early once the flow is at rest:
  #   kinetic_energy_fraction: 1.0e-4   # of the peak kinetic energy (-)
  #   min_time: 0.5                     # not before this time (s)

# Output, relative to this file.
output:
  directory: results           # folder for snapshots.h5, the report and plots
  snapshots: true
  plots: true
  front_threshold: 0.01        # a front is where a phase's height drops below this (m)
  deposit_speed: 0.01          # slower particles count as deposited (m/s)
