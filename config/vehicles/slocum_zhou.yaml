# Slocum glider as modelled by Zhou (2012), M.Eng. thesis, Memorial University: "The approach of
# improving the roll control of a Slocum autonomous underwater glider". Tables 2.2 (masses) and 2.3
# (hydrodynamic coefficients) as read in shared/reference/seed003_zhou.md §1.3-1.5.
# Body frame FRD with the origin at the centre of buoyancy; positions in metres.
name: slocum_zhou
description: Slocum shallow glider, Zhou 2012 model with a 1.6 kg ARTM roll mass
reference_density_kgm3: 1000.0     # the thesis effectively used 1 g/cc (233 cc <-> 0.233 kg), ref. §1.5
max_depth_m: 200.0                 # [estimate] the +-250 cc electric nose piston is the 200 m shallow pump
hull:
  length_m: 1.5                    # [estimate] Slocum hull length without antenna fin and rudder
  diameter_m: 0.213                # [estimate] Slocum hull diameter
masses:
  hull: {mass_kg: 34.0, position_m: [0, 0, 0],          # Table 2.2, stationary hull mass at the CB
         inertia_kgm2: [0.2, 2.0, 2.0]}                   # J_s not in the surviving text; ref. §7 guess
  fixed:
    - {name: aft_battery, mass_kg: 7.6, position_m: [-0.344, 0.0, 0.065]}   # Table 2.2 (only bottom-heaviness term)
  battery: {mass_kg: 9.4, neutral_position_m: [0.2781, 0, 0]}  # Table 2.2; balance point 9.4 x_p = 7.6*0.344 (ref. §1.3)
  roll_mass: {mass_kg: 1.6, neutral_position_m: [0, 0, 0]}     # ARTM trim mass; 1.6 kg reproduces the 3-D radii (ref. §7)
added_mass:                        # Table 2.3
  surge_kg: 5.0
  sway_kg: 60.0
  heave_kg: 70.0
  roll_kgm2: 4.0
  pitch_kgm2: 12.0
  yaw_kgm2: 11.0
hydrodynamics:                     # Table 2.3 (Zhou's recalibrated Bhatta set), forces ~ K * V^2
  K_D0: 3.4        # kg/m
  K_D: 45.0        # kg/m/rad^2
  K_beta: 20.0     # kg/m/rad, side force along +w2 (sign checked against the 3-D radii, ref. §7)
  K_L0: 0.0        # kg/m
  K_L: 260.0       # kg/m/rad
  K_MR: -60.0      # kg/rad
  K_q1: -20.0      # kg s/rad (printed kg m s/rad)
  K_M0: 0.0        # kg
  K_M: -50.0       # kg/rad
  K_q2: -60.0      # kg s/rad
  K_MY: 100.0      # kg/rad
  K_q3: -20.0      # kg s/rad
  K_pp: 0.5        # [estimate] quadratic roll damping N m s^2, only matters near zero speed
  K_qq: 2.0        # [estimate] quadratic pitch damping (Nakamura 2013 §VI: viscous damping governs at U=0)
  K_rr: 2.0        # [estimate] quadratic yaw damping
pump_position_m: [0.71, 0.0, 0.0]  # Table 2.2 ballast tank at b1 = 71 cm (nose piston)
wingtips:                          # Zhou 2012 DWM: NACA0012 deflectable tips (Ch. 3 geometry lost in OCR)
  area_m2: 0.015                   # [estimate] 0.1 m chord (flume wing chord ~8 cm, ref. §2) x 0.15 m tip span
  arm_m: 0.42                      # [estimate] tip centre at ~0.42 m from the centreline of a 1 m span
  lift_slope_2d_per_rad: 5.7       # NACA0012 ~0.1/deg (JavaFoil Re = 60 K polars, thesis Fig. 3.9)
  aspect_ratio: 6.0                # [estimate] effective aspect ratio of the outer wing
  stall_deg: 12.0                  # [estimate] low-Re NACA0012 stall
antenna_position_m: [-0.85, 0.0, -0.45]   # [estimate] GPS/Iridium antenna tip in the tail fin
seabed_contact:
  rest_clearance_m: 0.1065         # hull radius: the CB sits one radius above the bottom
  static_friction: 0.5             # [estimate] hull on sand
  kinetic_friction: 0.4            # [estimate]
surface:
  heave_damping_ns_per_m: 1200.0   # [estimate] ~critical: 2*sqrt(rho g L D * (m + m_f3))
  roll_pitch_damping_nms: 150.0    # [estimate] ~critical for the waterplane pitch stiffness rho g D L^3/12 = 590 N m/rad
actuators:
  pump:                            # electric nose piston, +-250 cm^3 (thesis §1.3.1); Nam 2017 Eqs. 8-10 form
    min_cc: -250.0
    max_cc: 250.0
    piston_area_m2: 0.005          # [estimate] 80 mm piston, 100 mm stroke = 500 cc
    pump_displacement_m3_per_rev: 2.0e-6     # [estimate] D*omega/2pi = 20 cc/s at the surface
    motor_speed_rad_s: 62.83
    leak_coeff_m3_per_s_per_pa: 2.5e-12      # [estimate] 15 cc/s at 200 m
    retract_quartic: [0.0, 0.0, 0.0, 5.0e-6, 0.004]   # [estimate] 20 cc/s at the surface, 25 cc/s at 200 m
    motor_efficiency: 0.5
    valve_power_w: 1.0
    deadband_cc: 0.5
  battery:                         # lead screw on a DC motor under closed-loop position control (§2.6)
    min_mm: -11.1                  # travel 26.7 ... 28.7 cm about the 27.81 cm balance point (Table 2.2)
    max_mm: 8.9
    motor_speed_rad_s: 62.83
    screw_lead_m: 0.001
    gear_ratio: 5.0                # -> 2 mm/s
    motor_power_w: 2.0
    deadband_mm: 0.2
  roll_mass:                       # ARTM trim mass, +-6 cm (Table 2.2)
    min_mm: -60.0
    max_mm: 60.0
    speed_mm_s: 4.0                # [estimate]
    motor_power_w: 1.5             # [estimate]
    deadband_mm: 0.2
  wingtip:                         # DWM miniature geared stepper in the wing (thesis abstract, Ch. 3)
    step_deg: 0.1125               # [estimate] 1.8 deg motor step through 16:1 gearing
    max_step_rate_hz: 40.0         # [estimate] 4.5 deg/s
    min_deg: -20.0                 # [estimate]
    max_deg: 20.0
    step_energy_j: 0.02            # [estimate]
priors:    # MAP calibration (glider-sim gap --calibrate): value (default: this file's), 1-sigma sd, dist
  K_D0: {sd: 0.3, dist: lognormal, source: "Zhou 2012 Table 2.3 (recalibrated Bhatta set); 30 %: a real Slocum's parasitic
         drag differs with fouling and payload (Merckelbach et al. 2019 fit Cd0 0.15-0.25)"}
  K_D: {sd: 0.5, dist: lognormal, source: "Zhou 2012 Table 2.3; 50 %, poorly constrained by steady glides"}
  K_L: {sd: 0.3, dist: lognormal, source: "Zhou 2012 Table 2.3; 30 % (gliderflight's a_w + a_h on S = 0.1 m^2 gives 386)"}
  K_M: {sd: 25.0, source: "Zhou 2012 Table 2.3; 50 %"}
  K_M0: {sd: 2.0, source: "symmetric hull; 2 kg = ~4 deg of pitch at 0.5 m/s"}
  neutral_volume_m3: {sd: 1.5e-3, source: "m/1000 kg m^-3: the thesis ballasts for 1 g/cc; 1.5 L (3 %) covers re-ballasting
                      for sea water (1020-1027 kg m^-3)"}
  battery_neutral_position_m: {sd: 0.005, source: "balance point 27.81 cm from Table 2.2; 5 mm for a real glider's trim"}
  cg_y_mm: {sd: 2.0, source: "nominally symmetric; Zhou 2012 reports 2-5 deg of roll bias on real Slocums (~0.5-1 mm)"}
  cg_z_mm: {sd: 3.0, source: "bottom-heaviness from the aft battery alone (Table 2.2, only its z term survives the OCR)"}
  compressibility_per_pa: {sd: 5.0e-10, source: "no compressibility in the thesis model; gliderflight's Slocum value is
                           5e-10 /Pa (Merckelbach et al. 2019)"}
  K_q3: {sd: 0.5, dist: lognormal, source: "Zhou 2012 Table 2.3; 50 %"}
  K_MY: {sd: 50.0, source: "Zhou 2012 Table 2.3; 50 %"}
