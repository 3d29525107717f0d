# MODEL.md check V4: drag relaxation of a uniform two-phase layer.
#
#   debrisflow run cases/verification/v4_drag_relaxation.yaml
#
# A uniform saturated layer, h = 1 m, porosity n = 0.6 (h_s = 0.4 m, h_w = 0.6 m)
# on [-5, 5] m, flat frictionless bed. At t = 0 the grains are at rest and the
# water moves at 1 m/s. The two phases get different initial velocities from two
# regions over the same interval, one holding only solid (h_w = 0) and one only
# fluid (h_s = 0): each seeds only its own phase, on the same lattice.
#
# Exact answer: the mixture momentum rho_s h_s v_s + rho_w h_w v_w = 600 kg/(m s)
# per unit area is constant, and the slip v_w - v_s decays as exp(-lambda t),
#     lambda = C_d (1/(rho_s (1-n)) + 1/(rho_w n)),
#     C_d = n (1-n) (rho_s - rho_w) g / (V_T n^m)     (Anderson),
# here C_d = 3.924e6 kg/(m^3 s) and lambda = 1.1445e4 1/s: the slip is gone
# within the first step (dt ~ 1e-3 s, lambda dt ~ 10), and both phases then move
# at U = 600 / 1400 = 0.428571 m/s. The drag is integrated exactly, so this holds
# for dt >> 1/lambda.
#
# No walls: a wall would push on the layer and change the total momentum; with
# free ends the total mixture momentum stays constant exactly (the edges collapse
# as small dam breaks, reaching |x| < 5 - c t, c = 3.13 m/s, by time t).

title: "V4: drag relaxation of a uniform two-phase layer"
description: >-
  Flat frictionless bed, uniform layer h_s = 0.4, h_w = 0.6 m on [-5, 5] m, no
  walls; solid at rest, fluid at 1 m/s; Anderson drag V_T = 1e-3 m/s, m = 1
  (lambda = 1.14e4 1/s). Mixture momentum constant, slip decays as
  exp(-lambda t), common velocity 0.428571 m/s (MODEL.md V4). Two overlapping
  single-phase regions give the phases their own initial velocities.

dimension: 1
gravity: 9.81                  # (m/s^2)

bed:
  type: horizontal

phases:
  solid:
    density: 2000.0            # rho_s (kg/m^3)
    basal:
      law: none                # no friction
  fluid:
    density: 1000.0            # rho_w (kg/m^3)

drag:
  law: anderson
  terminal_velocity: 1.0e-3    # V_T (m/s)
  exponent: 1.0                # m (-)

initial:
  - region: {shape: interval, x_min: -5.0, x_max: 5.0}    # the grains (m)
    h_s: 0.4                   # (m)
    h_w: 0.0                   # (m): this region seeds solid particles only
    velocity: [0.0]            # v_s (m/s)
  - region: {shape: interval, x_min: -5.0, x_max: 5.0}    # the water, same interval (m)
    h_s: 0.0                   # (m): this region seeds fluid particles only
    h_w: 0.6                   # (m)
    velocity: [1.0]            # v_w (m/s)

numerics:
  particle_spacing: 0.02       # dx (m): 500 particles per phase

time:
  end: 0.5                     # (s)
  snapshot_times: [0.0, 0.01, 0.1, 0.5]   # (s)

output:
  directory: runs/v4_drag_relaxation
