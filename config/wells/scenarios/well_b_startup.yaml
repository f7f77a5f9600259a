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
drive:
  law: anchor_speed_loop
  target: 4.1887902047863905   # rad/s: 40 rpm
  kp: 38000.0                  # N m s/rad
  ki: 100000.0                 # N m/rad
  lag: 1.0                     # s: set-point lag
wob_schedule: []               # off bottom
