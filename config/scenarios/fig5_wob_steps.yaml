# Lin & Liu Fig. 5/6: as fig3_pd, WOB stepped 30 -> 20 -> 10 kN at 200 s and 350 s
# (step times are not given in the paper; see shared/design/paper.md).
name: fig5_wob_steps
description: "Fig. 5/6: as fig3, WOB 30 -> 20 -> 10 kN at 200 s and 350 s"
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
wob_schedule:                       # [t s, WOB N] steps after t = 0
  - [200.0, 20000.0]
  - [350.0, 10000.0]
