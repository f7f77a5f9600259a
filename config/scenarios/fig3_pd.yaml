# Lin & Liu Fig. 3/4: u0 = 3450 N·m, then the PD law (eq. 3) switched on at t = 33 s.
name: fig3_pd
description: "Fig. 3/4: u0 = 3450 N·m, PD (eq. 3) switched on at 33 s, WOB 30 kN"
params_file: ../paper.yaml          # relative to this file
duration: 500.0                     # s
physics_step: 0.01                 # s, largest integration step (expo: base step)
integrator: expo                    # exact linear part + collocated friction, multi-step
control_mode: continuous            # law evaluated inside the integration (as the paper); or sampled
# control_period: 0.01              # s, with control_mode: sampled (refused in continuous mode)
controller:                         # overrides of drillstring_controller parameters
  controller: pd
  u0: 3450.0  # N·m
  t_on: 33.0  # s
