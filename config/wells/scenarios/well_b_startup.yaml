# Aarsnes & Shor's off-bottom start-up (MAIN.m): Well B, bit 2500 m, from rest, top-drive speed
# PI at 100 Hz with its set-point lagged (1 s) up to 40 rpm; the motor torque winds the string
# up to the wall friction's break-away level, then oscillates between tauMax and tauMin
# (the anchor's characterisation). SI units.
name: well_b_startup
description: "Off-bottom start-up to 40 rpm under MAIN.m's speed PI (Aarsnes & Shor 2018)"
params_file: ../aarsnes_shor_well_b.yaml
duration: 60.0                 # s: MAIN.m's T1
physics_step: 0.001            # s
control_period: 0.01           # s: MAIN.m's p.dt
controller:
  controller: speed_loop       # MAIN.m's top-drive speed PI
  vd: 4.1887902047863905       # rad/s: 40 rpm
  u0: 0.0                      # N m
  t_on: 0.0                    # s
  speed_loop.kp: 38000.0       # N m s/rad
  speed_loop.ki: 100000.0      # N m/rad
  speed_loop.lag: 1.0          # s: set-point lag
  speed_loop.period: 0.01      # s: MAIN.m's p.dt (its first set-point step)
wob_schedule: []               # off bottom
