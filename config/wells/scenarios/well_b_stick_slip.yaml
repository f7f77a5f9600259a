# On-bottom stick-slip under a stiff speed loop (the anchor's PI, 100 rpm): Well B with the bit
# on bottom at 60 kN (Lin & Liu's Karnopp/Stribeck rock law, Rb = 0.108 m). The reference
# case the laws below are switched on from. SI units.
name: well_b_stick_slip
description: "Well B on bottom, 60 kN, stiff speed PI at 100 rpm: sustained stick-slip"
params_file: ../aarsnes_shor_well_b.yaml
duration: 120.0                # s
physics_step: 0.001            # s
control_period: 0.01           # s
controller:                    # MAIN.m's top-drive speed PI throughout
  controller: speed_loop
  vd: 10.471975511965976       # rad/s: 100 rpm
  u0: 0.0                      # N m
  t_on: 0.0                    # s
  speed_loop.kp: 38000.0       # N m s/rad
  speed_loop.ki: 100000.0      # N m/rad
  speed_loop.lag: 1.0          # s: set-point lag
wob_schedule: [[0.0, 60000.0]] # [t s, WOB N]: on bottom from the start
