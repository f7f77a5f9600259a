# As well_b_stick_slip, then SoftSpeed (table-speed PI tuned to the string) from 30 s.
# Tuning (Kyllingstad & Nessjoen 2009) for this string: zeta = J sqrt(G rho) of the drill pipe
# = 498.26 N m s/rad; stick-slip period under the stiff loop 5.81 s (omega_s = 1.0814 rad/s,
# autocorrelation of the bit speed); I = J_td omega_s^2 = 2900 * 1.0814^2. P = 2 zeta: with
# P = zeta the bit still swings 2.5 to 18.9 rad/s here, with 2 zeta it runs 9.2 to 11.4.
name: well_b_softspeed
description: "Well B stick-slip (stiff PI, 100 rpm, 60 kN), SoftSpeed from 30 s"
params_file: ../aarsnes_shor_well_b.yaml
duration: 120.0
physics_step: 0.001
control_period: 0.01
controller:
  controller: softspeed
  start_law: speed_loop        # MAIN.m's speed PI until t_on, then the law (bumpless)
  u0: 0.0                      # N m: the speed loop's integral starts empty
  speed_loop.kp: 38000.0       # N m s/rad
  speed_loop.ki: 100000.0      # N m/rad
  speed_loop.lag: 1.0          # s: set-point lag
  vd: 10.471975511965976       # rad/s
  t_on: 30.0                   # s: hand-over from the stiff loop (bumpless)
  softspeed.kp: 996.5112655328882   # N m s/rad: 2 zeta
  softspeed.ki: 3391.546           # N m/rad: J_td omega_s^2
wob_schedule: [[0.0, 60000.0]]
