# Well B on bottom at 60 kN, SoftSpeed from rest to 100 rpm: the distributed string under a
# registered controller, so drillstring-sim, drillstring-rig (lockstep) and the plant node
# run it as any scenario (sampled control, the preset's 1 ms grid). Tuning as
# well_b_softspeed: P = 2 zeta (zeta = 498.26 N m s/rad, the drill pipe's impedance),
# I = J_td omega_s^2. SI units.
name: well_b_softspeed_from_rest
description: "Well B on bottom (60 kN), SoftSpeed from rest to 100 rpm"
params_file: ../aarsnes_shor_well_b.yaml
duration: 60.0                 # s
control_period: 0.01           # s: the plant's publish period (lockstep equals offline)
controller:
  controller: softspeed
  vd: 10.471975511965976       # rad/s: 100 rpm
  u0: 0.0                      # N m: the integral starts empty
  t_on: 0.0                    # s
  softspeed.kp: 996.5112655328882   # N m s/rad: 2 zeta
  softspeed.ki: 3391.546           # N m/rad: J_td omega_s^2
wob_schedule: [[0.0, 60000.0]] # [t s, WOB N]: on bottom from the start
