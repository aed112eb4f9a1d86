# written by glider-sim gap: unexplained residual on heading, position, roll, surface_depth after naming pitch_sensor_bias: no effect in the library explains it (see residual_shape); ambiguous (not separable on this data, the best fit is in the updated vehicle): hull_compressibility ≈ net_mass_error, thermal_expansion
name: slocum_zhou
description: Slocum shallow glider, Zhou 2012 model with a 1.6 kg ARTM roll mass
reference_density_kgm3: 1000.0
max_depth_m: 200.0
hull:
  length_m: 1.5
  diameter_m: 0.213
masses:
  hull:
    mass_kg: 34.0
    position_m:
    - 0
    - 0
    - 0
    inertia_kgm2:
    - 0.2
    - 2.0
    - 2.0
  fixed:
  - name: aft_battery
    mass_kg: 7.6
    position_m:
    - -0.344
    - 0.0
    - 0.065
  battery:
    mass_kg: 9.4
    neutral_position_m:
    - 0.2781
    - 0
    - 0
  roll_mass:
    mass_kg: 1.6
    neutral_position_m:
    - 0
    - 0
    - 0
added_mass:
  surge_kg: 5.0
  sway_kg: 60.0
  heave_kg: 70.0
  roll_kgm2: 4.0
  pitch_kgm2: 12.0
  yaw_kgm2: 11.0
hydrodynamics:
  K_D0: 13.599797925596725
  K_D: 45.0
  K_beta: 20.0
  K_L0: 0.0
  K_L: 65.00191087093435
  K_MR: -60.0
  K_q1: -20.0
  K_M0: 0.0
  K_M: -50.0
  K_q2: -60.0
  K_MY: 100.0
  K_q3: -20.0
  K_pp: 0.5
  K_qq: 2.0
  K_rr: 2.0
pump_position_m:
- 0.71
- 0.0
- 0.0
wingtips:
  area_m2: 0.015
  arm_m: 0.42
  lift_slope_2d_per_rad: 5.7
  aspect_ratio: 6.0
  stall_deg: 12.0
antenna_position_m:
- -0.85
- 0.0
- -0.45
seabed_contact:
  rest_clearance_m: 0.1065
  static_friction: 0.5
  kinetic_friction: 0.4
surface:
  heave_damping_ns_per_m: 1200.0
  roll_pitch_damping_nms: 150.0
actuators:
  pump:
    min_cc: -250.0
    max_cc: 250.0
    piston_area_m2: 0.005
    pump_displacement_m3_per_rev: 2.0e-06
    motor_speed_rad_s: 62.83
    leak_coeff_m3_per_s_per_pa: 2.5e-12
    retract_quartic:
    - 0.0
    - 0.0
    - 0.0
    - 5.0e-06
    - 0.004
    motor_efficiency: 0.5
    valve_power_w: 1.0
    deadband_cc: 0.5
  battery:
    min_mm: -11.1
    max_mm: 8.9
    motor_speed_rad_s: 62.83
    screw_lead_m: 0.001
    gear_ratio: 5.0
    motor_power_w: 2.0
    deadband_mm: 0.2
  roll_mass:
    min_mm: -60.0
    max_mm: 60.0
    speed_mm_s: 4.0
    motor_power_w: 1.5
    deadband_mm: 0.2
  wingtip:
    step_deg: 0.1125
    max_step_rate_hz: 40.0
    min_deg: -20.0
    max_deg: 20.0
    step_energy_j: 0.02
neutral_volume_m3: 0.05148198066435143
effects:
  pitch_sensor_bias:
    deg: -19.243308957297312
  hull_compressibility:
    epsilon_per_pa: 1.8179710733830784e-09
