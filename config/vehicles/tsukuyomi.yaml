# Tsukuyomi, the JAMSTEC/Kyushu Univ. 3000 m-class virtual-mooring glider (Nakamura et al. 2013,
# IEEE JOE 38(3):581-597). Tables 2 and 3 of the paper (coefficients, dimensions) are missing from
# the OCR (shared/reference/seed000_nakamura.md §0), so this is an estimated, self-consistent set in
# the Zhou/Leonard K-form. How each number was derived is given beside it. The calibration targets:
#   CG +2 mm forward, ΔV = -0.5 L  ->  u = 0.51 m/s, glide ratio 1.5, drag 2.79 N, lift 4.18 N (Fig. 34);
#   a +5 mm starboard CG shift while descending turns the vehicle to port (Fig. 42, Conclusion 5).
#   braking at 2677 m (CG to neutral, +1 L at 10 cc/min) from a -1 L dive lands softly on a 3000 m
#   seabed (Fig. 36: the +1 L ramp brings the vehicle to neutral as it arrives).
# Body frame FRD with the origin at the centre of buoyancy; positions in metres.
name: tsukuyomi
description: JAMSTEC 3000 m virtual-mooring glider (estimated coefficients, see comments)
reference_density_kgm3: 1025.0     # neutral at the engine's start condition (Sec. VII); rho not stated, seawater assumed
max_depth_m: 3000.0                # 3000 m class (title, Sec. I)
hull:
  length_m: 2.3                    # 2 x 1150 mm half-scale model (Sec. II-A)
  diameter_m: 0.318                # 2 x 159 mm (Sec. II-A)
masses:                            # total 150 kg in air (JAMSTEC press release, ref. §1.2, placeholder for Table 3)
  hull: {mass_kg: 105.0, position_m: [0, 0, 0],
         inertia_kgm2: [2.0, 40.0, 40.0]}   # [estimate] 105 kg spread over a 2.3 m x 0.318 m body: m L^2/12 ~ 46, m r^2 ~ 2
  fixed:
    # [derived] lead/electronics placing the CG under the CB with the battery at neutral (x_B = 0), and
    # BG = 3.75 mm so that x_G = +2 mm trims to the glide-ratio-1.5 pitch (-31.7 deg, Fig. 34)
    - {name: ballast_and_electronics, mass_kg: 20.0, position_m: [-0.125, 0.0, -0.0094096]}
  battery: {mass_kg: 25.0, neutral_position_m: [0.1, 0.0, 0.03]}   # [estimate] Li battery pack = moving weight (Sec. I)
added_mass:                        # [estimate] prolate spheroid a = 1.15, b = 0.159 (Lamb k1 = 0.034, k2 = 0.94, k' = 0.87)
  surge_kg: 6.0                    # k1 * 125 kg displaced by the spheroid, plus wing
  sway_kg: 150.0                   # k2 * 125 kg plus the vertical tails D
  heave_kg: 150.0                  # k2 * 125 kg plus main wing C (flat plate rho pi c^2/4 * span ~ 32 kg)
  roll_kgm2: 3.0                   # wing strip theory rho pi c^2/4 * b^3/12 for a 1 m span, 0.2 m chord
  pitch_kgm2: 30.0                 # k' * spheroid fluid inertia m (a^2 + b^2)/5 = 0.87 * 33.6
  yaw_kgm2: 30.0                   # same as pitch
hydrodynamics:
  K_D0: 10.521     # [derived] drag 2.79 N at 0.51 m/s minus K_D alpha^2 (C_D = 0.26 on the 0.079 m^2 frontal area)
  K_D: 165.0       # [estimate] induced drag of wing C: 0.5 rho S a^2/(pi AR e), S = 0.2 m^2, AR = 5, e = 0.8
  K_beta: -80.0    # [estimate] side force opposing sideslip: vertical tails D (~0.05 m^2, slope 2.7/rad) plus hull
  K_L0: 0.0        # symmetric body (no zero-alpha terms in Eqs. 5-10)
  K_L: 460.0       # [estimate] wing C lifting line 0.5 rho S 2 pi AR/(AR + 2), S = 0.2 m^2, AR = 5 (Sec. III-A); gives alpha = 2.0 deg
  K_MR: -100.0     # [estimate] roll moment from sideslip (end-plate tails above the wing)
  K_q1: -194.0     # K'p = -0.05 (CFD, text after Table 2): K_p = K'p 0.5 rho U L^3 D at U = 0.51, divided by U^2
  K_M0: 0.0        # symmetric body
  K_M: -187.0      # [estimate] wing C is pitch-stable (Fig. 12): total M_alpha = K_M + (m_f3 - m_f1) = -43 kg/rad (M'w = -0.05)
  K_q2: -400.0     # [estimate] pitch damping of wing + tails (M_q ~ -100 N m s at 0.51 m/s)
  K_MY: 200.0      # [estimate] yaw stiffness; > m_f2 - m_f1 = 144 so yaw-stable (C + D, Fig. 18) but weak; gives the Fig. 42 port turn
  K_q3: -300.0     # [estimate] yaw damping of the vertical tails
  K_pp: 5.0        # [estimate] quadratic (viscous) damping, governs at U ~ 0 (Sec. VI, Figs. 29-32)
  K_qq: 40.0
  K_rr: 40.0
pump_position_m: [0.0, 0.0, 0.0]   # buoyancy change acts at the CB; no bladder lever arm (ref. §2.4)
antenna_position_m: [-1.15, 0.0, -0.6]   # [estimate] Iridium/GPS mast tip above the tail
seabed_contact:
  rest_clearance_m: 0.159          # hull radius
  static_friction: 0.5             # [estimate] hull on sediment
  kinetic_friction: 0.4
surface:
  heave_damping_ns_per_m: 3000.0   # [estimate] critical: 2 sqrt(rho g L D (m + m_f3)) = 2970
  roll_pitch_damping_nms: 1000.0   # [estimate] critical for the waterplane pitch stiffness rho g D L^3/12 = 3.2 kN m/rad
actuators:
  pump:                            # Argo-float type oil bladder engine (Sec. I, ref. [19]); Nam 2017 Eqs. 8-10
    min_cc: -1000.0                # +-0.001 m^3 adjustments used in Sec. VII
    max_cc: 1000.0
    piston_area_m2: 0.002          # [estimate] 50 mm reservoir piston
    pump_displacement_m3_per_rev: 3.333e-8   # [derived] D*omega/2pi = 20 cc/min at the surface
    motor_speed_rad_s: 62.83       # 600 rpm
    leak_coeff_m3_per_s_per_pa: 5.815e-15    # [derived] flow falls to 10 cc/min at 2850 m (Sec. VII: 1e-5 m^3/min at depth)
    retract_quartic: [-3.62541e-15, 2.72009e-11, -7.71421e-08, 0.000135064, 0.0193917]  # [derived] quartic fit of an orifice law v = 0.1 sqrt((z+10)/1010) m/s -> 200 cc/s at 1000 m (Sec. VII)
    motor_efficiency: 0.4          # [estimate] motor + hydraulic pump
    valve_power_w: 2.0             # [estimate] solenoid valve
    deadband_cc: 1.0
  battery:                         # lead screw, Nam 2017 Eq. 11
    min_mm: -30.0                  # [estimate] +-30 mm of a 25 kg battery = x_G +-5 mm (Fig. 35 'max x_G')
    max_mm: 30.0
    motor_speed_rad_s: 31.42       # 300 rpm
    screw_lead_m: 0.002
    gear_ratio: 2.0                # -> 5 mm/s (Fig. 33 moving-weight lag tau = 2 s for 2 mm of CG)
    motor_power_w: 3.0
    deadband_mm: 0.2
  roll_mass:                       # the battery's lateral axis (Sec. I: lateral shift for heel and turning)
    min_mm: -40.0                  # y_G +-6.7 mm; Fig. 42 uses y_G = +5 mm (30 mm of battery)
    max_mm: 40.0
    speed_mm_s: 5.0
    motor_power_w: 3.0
    deadband_mm: 0.2
priors:    # MAP calibration (glider-sim gap --calibrate): value (default: this file's), 1-sigma sd, dist
  K_D0: {sd: 0.3, dist: lognormal, source: "derived from the Fig. 34 glide (drag 2.79 N at 0.51 m/s); 30 %"}
  K_D: {sd: 0.5, dist: lognormal, source: "lifting-line estimate of wing C; 50 %"}
  K_L: {sd: 0.3, dist: lognormal, source: "lifting-line estimate of wing C (Sec. III-A); 30 %"}
  K_M: {sd: 60.0, source: "pitch stability estimate (M'w = -0.05, Fig. 12); 30 %"}
  K_M0: {sd: 2.0, source: "symmetric body"}
  neutral_volume_m3: {sd: 5.0e-4, source: "neutral at 1025 kg m^-3 (Sec. VII start condition); 0.5 L for ballasting"}
  battery_neutral_position_m: {sd: 0.003, source: "CG under the CB at neutral by construction; 3 mm for a real trim"}
  cg_y_mm: {sd: 2.0, source: "nominally symmetric"}
  cg_z_mm: {sd: 1.0, source: "BG 3.75 mm derived from the Fig. 34 trim; 1 mm"}
  compressibility_per_pa: {sd: 5.0e-10, source: "no compressibility in the estimated set; Nakamura 2013 Sec. I calls it
                           large at 3000 m: 5e-10 /Pa is a pressure hull's order"}
  K_q3: {sd: 0.5, dist: lognormal, source: "yaw-damping estimate of the vertical tails; 50 %"}
  K_MY: {sd: 60.0, source: "yaw-stiffness estimate (Fig. 18, 42); 30 %"}
