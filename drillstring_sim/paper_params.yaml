# Lin & Liu, "Proportional-Derivative Control of Stick-Slip Oscillations in Drill-Strings",
# Table 1, as a ROS 2 parameter file (SI units). Loadable by rclpy with
# `--ros-args --params-file config/paper.yaml`; the DDS nodes and drillstring-sim read it too.
# Node keys follow rcl: "/**/drillstring_plant" is the node of that name in any namespace
# (a bare "drillstring_plant" would match only /drillstring_plant, in the root namespace).
/**/drillstring_plant:
  ros__parameters:
    disk_names: [rotary_table, drill_pipe, drill_collar, bit]
    inertia: [910.0, 2800.0, 750.0, 450.0]  # kg·m²: Jt, J1 (pipe), Jr (collar), Jb (bit)
    stiffness: [700.0, 1080.0, 910.0]       # N·m/rad: kp, kr, kb
    damping: [150.0, 190.0, 180.0]          # N·m·s/rad: cp, cr, cb
    table_damping: 410.0                    # N·m·s/rad: crt, table to ground
    bit_damping: 80.0                       # N·m·s/rad: crb, bit to ground
    bit_radius: 0.15                        # m: Rb
    friction:
      law: karnopp_stribeck                 # or karnopp_coulomb (no Stribeck decay)
      mu_static: 0.8                        # μs
      mu_dynamic: 0.45                      # μd
      stribeck_decay: 0.9                   # s/rad: γ in μ(ω) = μd + (μs − μd) exp(−γ|ω|)
      stick_band: 1.0e-6                    # rad/s: Karnopp band ζ
    wob: 30000.0                            # N: weight on bit at start
    physics_step: 0.001                     # s: largest integration step (live plant)
    publish_period: 0.01                    # s: joint_states / velocity topics (100 Hz)
    integrator: rk4
    initial_torque: 0.0                     # N·m: held before the first command
    watchdog_timeout: 0.5                   # s of node time without a command
    safe_torque: 0.0                        # N·m: applied while the watchdog has tripped
    max_torque_command: 1000000.0           # N·m: larger |commands| are rejected
/**/drillstring_controller:
  ros__parameters:
    controller: pd
    vd: 6.0                                 # rad/s: desired speed Φ̇d
    u0: 3450.0                              # N·m: table torque before the law is on
    t_on: 33.0                              # s: PD switched on (paper Fig. 3)
    torque_limit: 0.0                       # N·m: output saturation, 0 = none (paper)
    pd:
      k1: 500.0                             # N·m/rad: twist gain
      k2: 300.0                             # N·m·s/rad: table-speed error gain
      k3: 200.0                             # N·m·s/rad: bit-speed error gain
    actuator:                               # drive realism, all 0 = off (the paper's ideal drive)
      slew_rate: 0.0                        # N·m/s: largest rate of change of the drive torque
      lag: 0.0                              # s: first-order drive time constant
      delay: 0.0                            # s: measurement delay seen by the law
    sensor:                                 # controller node: surface torque from joint_states
      surface_stiffness: 700.0              # N·m/rad: first section, kp (torque sub model)
      surface_damping: 150.0                # N·m·s/rad: first section, cp
    pid:                                    # eq. 3 plus integral action on the bit-speed error
      k1: 250.0                             # N·m/rad: twist gain (half the paper's: see pid.py)
      k2: 300.0                             # N·m·s/rad: table-speed error gain
      k3: 200.0                             # N·m·s/rad: bit-speed error gain
      ki: 50.0                              # N·m/rad: integral gain (anti-windup: torque_limit)
    softspeed:                              # table speed PI (Kyllingstad & Nessjøen 2009)
      kp: 1400.0                            # N·m·s/rad: P = ζ = sqrt(kp·J1), pipe impedance
      ki: 355.155637                        # N·m/rad: I = Jt·ωs², ωs = 0.6247 rad/s
    ztorque:                                # speed PI with torque feedback (Dwars et al. 2015)
      kp: 7000.0                            # N·m·s/rad: stiff speed loop, 5 ζ
      ki: 355.155637                        # N·m/rad: Jt·ωs²
      impedance: 1400.0                     # N·m·s/rad: ζ = sqrt(kp·J1)
      tau_f: 3.20141                        # s: torque high-pass corner, 2/ωs
