# As well_b_stick_slip, then Z-Torque (speed PI with the surface torque over the impedance
# subtracted from the speed error; Dwars et al. 2015) from 30 s. Tuning as the 4-disk preset,
# scaled to this string: zeta = 498.26 N m s/rad (drill pipe), P = 5 zeta, I = J_td omega_s^2,
# tau_f = 2 / omega_s with omega_s = 1.0814 rad/s (stick-slip period 5.81 s).
name: well_b_ztorque
description: "Well B stick-slip (stiff PI, 100 rpm, 60 kN), Z-Torque from 30 s"
params_file: ../aarsnes_shor_well_b.yaml
duration: 120.0
physics_step: 0.001
control_period: 0.01
controller:
  controller: ztorque
  start_law: speed_loop        # MAIN.m's speed PI until t_on, then the law (bumpless)
  u0: 0.0                      # N m: the speed loop's integral starts empty
  speed_loop.kp: 38000.0       # N m s/rad
  speed_loop.ki: 100000.0      # N m/rad
  speed_loop.lag: 1.0          # s: set-point lag
  vd: 10.471975511965976       # rad/s
  t_on: 30.0                   # s
  ztorque.kp: 2491.2781636644   # N m s/rad: 5 zeta
  ztorque.ki: 3391.546          # N m/rad
  ztorque.impedance: 498.25563273288   # N m s/rad: zeta
  ztorque.tau_f: 1.849455       # s: 2 / omega_s
wob_schedule: [[0.0, 60000.0]]
