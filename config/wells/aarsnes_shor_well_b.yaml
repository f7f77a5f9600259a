# Well B of Aarsnes & Shor (2018), "Torsional vibrations with bit off bottom", J. Petrol. Sci.
# Eng. 163, 712-721; facts from the public reference code
# Open-Source-Drilling-Community/Aarsnes-and-Shor-Torsional-Model: parameters_WellB.m (string,
# BHA, inclination), MAIN.m (bit depth MD = 2500 m, mu = 0.3, fRat = 0.65, oThres = 1.5).
# A ROS 2 parameter file for the plant node with string_model: distributed (SI units).
#
# Where this preset and the anchor's own simulation differ (see drillstring_sim.wells.anchor,
# which rebuilds the anchor's equivalent string for the validation tests):
# * the BHA here is its four listed components (259.08 m in all, order assumed top-down:
#   smallest OD first); the anchor averages them into one 230 m section (its Lc = 230) and its
#   averaged polar moment carries an extra factor pi (Jc = pi * sum(L pi (OD^4 - ID^4)/32)/sum L);
# * the anchor's scheme uses the pipe's wave speed sqrt(Gp/rho) in the collars as well.
/**/drillstring_plant:
  ros__parameters:
    string_model: distributed
    cell_time: 0.001              # s: one element per 1 ms of wave travel (890 elements, about 2.8 m)
    section_names: [drill_pipe, bha_1, bha_2, bha_3, bha_4]   # surface first
    sections:                     # by name: m, m, m, kg/m^3, Pa
      drill_pipe:
        length: 2240.92           # m: MD 2500 m minus the 259.08 m of BHA below
        od: 0.146529              # m: parameters_WellB.m Pro = .146529/2 (its comment swaps inner/outer)
        id: 0.123024              # m: Pri = .123024/2
        density: 7850.0           # kg/m^3: rho
        shear_modulus: 61.0e+9     # Pa: Gp
      bha_1: {length: 48.700, od: 0.150473, id: 0.096207, density: 7850.0, shear_modulus: 67.0e+9}   # m, m, m, kg/m^3, Pa (Gc)
      bha_2: {length: 114.800, od: 0.187322, id: 0.098912, density: 7850.0, shear_modulus: 67.0e+9}
      bha_3: {length: 56.700, od: 0.209550, id: 0.071438, density: 7850.0, shear_modulus: 67.0e+9}
      bha_4: {length: 38.880, od: 0.247280, id: 0.123391, density: 7850.0, shear_modulus: 67.0e+9}
    top_drive:
      inertia: 2900.0             # kg m^2: I_TD, "actual top drive measured mass moment of inertia"
      damping: 0.0                # N m s/rad: none in the anchor
    wall:                         # soft-string wall friction, mu * g * rho * A * r_o * sin(inc) per metre
      law: threshold              # anchor: static level while |omega| < oThres, dynamic above
      mu_static: 0.3              # MAIN.m mu
      mu_dynamic: 0.195           # mu * fRat, fRat = 0.65
      threshold_speed: 1.5        # rad/s: MAIN.m oThres
      gravity: 9.81               # m/s^2
      mud_density: 0.0            # kg/m^3: the anchor takes no buoyancy
    inclination:                  # parameters_WellB.m MD_prof / inc_prof
      md: [0.0, 500.0, 1600.0, 4000.0]                            # m
      angle: [0.0, 0.0, 1.0471975511965976, 1.0471975511965976]   # rad: 0, 0, 60 deg, 60 deg
    damping_rate: 0.08333333333333334   # 1/s: the anchor's kt = 50 enters its update as
                                        # 2 kt dt per unit time, dt its 1/1200 s sub-step
    bit:                          # on-bottom scenarios only (the anchor's bit is off bottom)
      radius: 0.108               # m: 8.5 in bit (our choice)
      inertia: 0.0                # kg m^2
      law: karnopp_stribeck
      mu_static: 0.8              # Lin & Liu's rock-bit coefficients
      mu_dynamic: 0.45
      stribeck_decay: 0.9         # s/rad
      stick_band: 1.0e-6          # rad/s
    probes:                       # named depths published on joint_states, m
      torque_sub: 0.0             # m: the torque sub (its effort: the surface torque)
      pipe_1000m: 1000.0
      bha_top: 2240.92
    wob: 0.0                      # N: off bottom
    physics_step: 0.001           # s
    publish_period: 0.01          # s
    initial_torque: 0.0           # N m
    watchdog_timeout: 0.5         # s
    safe_torque: 0.0              # N m
    max_torque_command: 1.0e+6     # N m
