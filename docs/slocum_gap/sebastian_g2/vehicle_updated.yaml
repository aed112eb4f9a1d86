# written by glider-sim gap: unexplained residual on depth, heading, pitch, roll, surface_depth after naming ocean_current: no effect in the library explains it (see residual_shape)
name: slocum_g2_shallow
description: Teledyne Slocum G2 shallow (200 m), comet 2019 ballasting, rudder-steered
reference_density_kgm3: 1024.0
neutral_volume_m3: 0.07162078241418716
max_depth_m: 200.0
hull:
  length_m: 2.0
  diameter_m: 0.213
masses:
  hull:
    mass_kg: 55.9
    position_m:
    - 0
    - -0.00011768465557353581
    - 0.0012368530419366482
    inertia_kgm2:
    - 0.3
    - 15.0
    - 15.0
  fixed:
  - name: aft_battery_and_ballast
    mass_kg: 8.0
    position_m:
    - -0.48216
    - 0.0
    - 0.048056
  battery:
    mass_kg: 9.4
    neutral_position_m:
    - 0.43515697136985076
    - 0
    - 0
added_mass:
  surge_kg: 14.7
  sway_kg: 58.0
  heave_kg: 67.4
  roll_kgm2: 0.6
  pitch_kgm2: 14.0
  yaw_kgm2: 15.0
hydrodynamics:
  K_D0: 8.7
  K_D: 535.874330849574
  K_beta: -238.0
  K_L0: 0.0
  K_L: 397.69423471827116
  K_MR: -20.0
  K_q1: -20.0
  K_M0: 0.0
  K_M: -70.8
  K_q2: -100.0
  K_MY: 63.996450660410964
  K_q3: -400.0
  K_pp: 0.5
  K_qq: 4.0
  K_rr: 4.0
rudder:
  area_m2: 0.012
  aspect_ratio: 3.0
  position_m:
  - -1.0
  - 0.0
  - -0.17
  stall_deg: 20.0
pump_position_m:
- 0.71
- 0.0
- 0.0
antenna_position_m:
- -1.15
- 0.0
- -0.4
seabed_contact:
  rest_clearance_m: 0.1065
  static_friction: 0.5
  kinetic_friction: 0.4
surface:
  heave_damping_ns_per_m: 1550.0
  roll_pitch_damping_nms: 500.0
actuators:
  pump:
    min_cc: -233.0
    max_cc: 233.0
    piston_area_m2: 0.0035
    pump_displacement_m3_per_rev: 4.38e-06
    motor_speed_rad_s: 62.83
    leak_coeff_m3_per_s_per_pa: 2.3e-11
    retract_quartic:
    - 0.0
    - 0.0
    - 0.0
    - 0.0
    - 0.012514
    motor_efficiency: 0.5
    valve_power_w: 10.0
    deadband_cc: 2.0
  battery:
    min_mm: -41.08
    max_mm: 20.39
    motor_speed_rad_s: 62.83
    screw_lead_m: 0.001
    gear_ratio: 2.94
    motor_power_w: 2.0
    deadband_mm: 0.5
  rudder:
    min_deg: -25.78
    max_deg: 25.78
    speed_deg_s: 3.44
    motor_power_w: 1.0
    deadband_deg: 2.0
effects:
  hull_compressibility:
    epsilon_per_pa: 5.0e-10
  ocean_current:
    shear_east_per_m: 0.0
    shear_north_per_m: 0.0
    east_mps: -0.3794955230384497
    north_mps: 0.05820546786280535
priors:
  K_D0:
    sd: 0.2
    dist: lognormal
    source: 'peer Cd0 0.1699 (trim_results.txt, July dives); 20 %: steady-model fits
      on the August files give Cd0 0.189-0.201 (+11 to +18 %, docs/slocum_g2/results/trim.md),
      fouling over 2-4 weeks'
  neutral_volume_m3:
    sd: 0.0001
    source: peer Vg; 100 cc (0.14 %) for re-ballasting between deployments (glidertrim
      advises a 45 g weight change); the August files give 0.071544-0.071577 (results/trim.md)
  K_L:
    sd: 0.15
    dist: lognormal
    source: gliderflight a_w(AR 7, sweep 43 deg) + a_h 3.8 /rad (Merckelbach et al.
      2019 hold these fixed); 15 % for the lifting-line formula and the hull term
  K_D:
    sd: 0.3
    dist: lognormal
    source: gliderflight Cd1 = a_w^2/(pi e AR) + 9.7; the hull's empirical 9.7 /rad^2
      dominates; 30 %
  K_M:
    sd: 30.0
    source: derived from the peer's T1 = 2013 /m^3 with the pump at 0.71 m (derive_vehicle.py);
      a +-0.05 m pump arm moves it by ~25 kg/rad; the pump arm and K_M are one identifiable
      combination
  K_M0:
    sd: 1.0
    source: symmetric hull; 1 kg = ~1.9 deg of pitch at 0.33 m/s; the comet dive/climb
      pitch offsets from the peer relation imply |K_M0| < ~0.3
  battery_neutral_position_m:
    sd: 0.001016
    source: 'T3/|T2| of the peer''s relation = m_battpos 0.4073 in at neutral; 0.04
      in (1.0 mm) sd: our T3 on the August files gives 0.399-0.431 in (results/trim.md)'
  cg_y_mm:
    sd: 2.0
    source: "nominally symmetric; comet flies at -10.3 deg roll, which the 6-DOF gives\
      \ at -1.0 mm (derivation.md \xA74): 2 mm covers +-20 deg of roll"
  cg_z_mm:
    sd: 1.6
    source: BG 5.24 mm from the peer's T2 and a 9.4 kg battery, 30 % (the battery
      never moves in flight on comet, so T2 cannot be checked there)
  compressibility_per_pa:
    sd: 1.5e-10
    source: gliderflight / Merckelbach et al. 2019 default, also the peer's; 30 %;
      over 0-45 m it is worth 0-16 cc
  K_q3:
    sd: 0.5
    dist: lognormal
    source: "with the rudder gives the measured turn-rate gain 0.473 U^2 within 25\
      \ % (derive_vehicle.py); a fit to the comet turns wants -680 (derivation.md\
      \ \xA75.4)"
  K_MY:
    sd: 60.0
    source: "fin 0.025 m^2 at x = -1 m plus hull side force; the Munk term m_f2 -\
      \ m_f1 = 43 kg/rad is the neutral point; the comet turns prefer ~7 (derivation.md\
      \ \xA75.4)"
  K_beta:
    sd: 0.5
    dist: lognormal
    source: hull a_h 3.8 /rad on S = 0.1 plus the vertical fin; 50 %
  K_MR:
    sd: 40.0
    source: fin above the axis (-7) and the 43 deg sweep; Zhou/Bhatta use -60
  rudder_area_m2:
    sd: 0.5
    dist: lognormal
    source: '0.12 m x 0.10 m estimate, 50 %; with K_q3 only the ratio is seen in steady
      turns: the measured gain 0.473 +- 0.011 U^2 per rad (comet 034) is the better-known
      quantity'
logging:
  battery_mm:
    channel: m_battpos
    scale: 25.4
    offset: 0.4073
  pump_cc:
    channel: m_ballast_pumped
  rudder_deg:
    channel: m_fin
    scale: 57.29577951308232
