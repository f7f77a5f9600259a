# Lin & Liu Fig. 2: open loop. Constant table torque u0 = 3450 N·m, WOB 30 kN, from rest.
name: fig2_open_loop
description: "Fig. 2: open loop, u0 = 3450 N·m, WOB 30 kN, from rest"
params_file: ../paper.yaml          # relative to this file
duration: 200.0                     # s
physics_step: 0.01                 # s, largest integration step (expo: base step)
integrator: expo                    # exact linear part + collocated friction, multi-step
control_mode: continuous            # law evaluated inside the integration (as the paper); or sampled
# control_period: 0.01              # s, with control_mode: sampled (refused in continuous mode)
controller:                         # overrides of drillstring_controller parameters
  controller: constant
  u0: 3450.0  # N·m
