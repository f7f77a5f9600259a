# As well_b_stick_slip, then Lin & Liu's PD law (eq. 3, true bit speed and angle) from 30 s.
# Gains: not tuned for a field string. A 27-point grid (k1 0/300/600 N m/rad, k2 and k3 each
# zeta, 2 zeta, 5 zeta) left the bit stick-slipping in every case (stick fraction 0.26 to 1.0
# over 60-90 s); these are the least-sticking of the grid. Scenario data for the lead's wiring
# of PD on this well, not a cure.
name: well_b_pd
description: "Well B stick-slip (stiff PI, 100 rpm, 60 kN), PD (eq. 3) from 30 s"
params_file: ../aarsnes_shor_well_b.yaml
duration: 120.0
physics_step: 0.001
control_period: 0.01
controller:
  controller: pd
  start_law: speed_loop        # MAIN.m's speed PI until t_on, then the law (bumpless)
  u0: 0.0                      # N m: the speed loop's integral starts empty
  speed_loop.kp: 38000.0       # N m s/rad
  speed_loop.ki: 100000.0      # N m/rad
  speed_loop.lag: 1.0          # s: set-point lag
  vd: 10.471975511965976       # rad/s
  t_on: 30.0                   # s
  pd.k1: 300.0                 # N m/rad
  pd.k2: 498.25563273288       # N m s/rad: zeta
  pd.k3: 2491.2781636644       # N m s/rad: 5 zeta
wob_schedule: [[0.0, 60000.0]]
