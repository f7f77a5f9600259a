# The synthetic case of Aarsnes & Shor (2018), facts from parameters_Synthetic_Case.m of
# Open-Source-Drilling-Community/Aarsnes-and-Shor-Torsional-Model (SI units): Well A's BHA and
# pipe, kt = 100, oThres = 1.0 rad/s, vertical to 1500 m, built to 60 deg at 2100 m.
#
# Chosen here and flagged: bit depth 3000 m (MD is an argument; the profile runs to 4000 m);
# the file's friction fCol multiplies rho A r sin(inc) without g, i.e. it is mu * g: taken as
# mu = 0.3 with g = 9.81 and fRat = 0.65 as MAIN.m's Well B. The file's BHA polar moment has
# no extra factor pi (unlike Wells A and B).
/**/drillstring_plant:
  ros__parameters:
    string_model: distributed
    cell_time: 0.001              # s: one element per 1 ms of wave travel
    section_names: [drill_pipe, bha_1, bha_2, bha_3, bha_4, bha_5, bha_6]   # surface first
    sections:                     # by name: m, m, m, kg/m^3, Pa
      drill_pipe: {length: 2769.54, od: 0.146529, id: 0.123024, density: 7850.0, shear_modulus: 61.0e+9}
      bha_1: {length: 19.080, od: 0.150167, id: 0.096799, density: 7850.0, shear_modulus: 67.0e+9}
      bha_2: {length: 10.240, od: 0.206375, id: 0.076200, density: 7850.0, shear_modulus: 67.0e+9}
      bha_3: {length: 57.240, od: 0.150167, id: 0.096799, density: 7850.0, shear_modulus: 67.0e+9}
      bha_4: {length: 9.750, od: 0.206248, id: 0.069850, density: 7850.0, shear_modulus: 67.0e+9}
      bha_5: {length: 95.400, od: 0.150167, id: 0.096799, density: 7850.0, shear_modulus: 67.0e+9}
      bha_6: {length: 38.750, od: 0.222392, id: 0.095964, density: 7850.0, shear_modulus: 67.0e+9}
    top_drive: {inertia: 2900.0, damping: 0.0}          # kg m^2, N m s/rad
    wall: {law: threshold, mu_static: 0.3, mu_dynamic: 0.195, threshold_speed: 1.0, gravity: 9.81, mud_density: 0.0}
    inclination:
      md: [0.0, 1500.0, 2100.0, 4000.0]                           # m
      angle: [0.0, 0.0, 1.0471975511965976, 1.0471975511965976]   # rad: 0, 0, 60 deg, 60 deg
    damping_rate: 0.2             # 1/s: kt = 100 as 2 kt dt, dt = 1 ms (Pt = 1000 cells at 3 km)
    bit: {radius: 0.108, inertia: 0.0, law: karnopp_stribeck, mu_static: 0.8, mu_dynamic: 0.45, stribeck_decay: 0.9, stick_band: 1.0e-6}
    probes: {torque_sub: 0.0, pipe_1500m: 1500.0, bha_top: 2769.54}   # m; torque_sub: the surface torque
    wob: 0.0
    physics_step: 0.001
    publish_period: 0.01
