# Teledyne Slocum G2 shallow (200 m) glider with its rudder, parameterised on comet (Helmholtz-Zentrum
# Hereon), North Sea, August 2019 (shared/data/slocum/comet2019). Every number says where it comes from:
#   [gf]     gliderflight's Slocum parameterisation, Merckelbach, Berger, Krahmann, Dengler, Carpenter 2019,
#            "A dynamic flight model for Slocum gliders and implications for turbulence microstructure
#            measurements", JTECH 36 (S = 0.1 m^2, AR 7, sweep 43 deg, a_h 3.8 /rad, e 0.8, Cd1_hull 9.7,
#            eps 5e-10 /Pa; the formulas a_w(AR, sweep) and Cd1 of gliderflight's ModelParameters).
#   [peer]   the peer's glidertrim calibration of comet, comet2019/spiral/trim_results.txt (mg 73.3 kg,
#            Vg 0.071556 m^3, Cd0 0.1699, tan(pitch) = T1*dV + T2*battpos + T3, T1 2013 /m^3,
#            T2 -24.26 /m with glidertrim's 2.56 cm per inch, T3 0.2529).
#   [data]   measured on the three full-resolution comet 2019 segments, docs/slocum_g2/results/*.md.
#   [zhou]   Zhou 2012 (shared/reference/seed003_zhou.md), Slocum shallow masses and coefficients.
#   [gs]     glidersim (L. Merckelbach, the peer's Slocum simulator): SlocumShallow100Hardware, FinModel.
#   [derived] computed from the above in docs/slocum_g2/scripts/derive_vehicle.py (see derivation.md).
#   [estimate] an engineering estimate; its uncertainty is in `priors:` below.
# The derivation of every value: docs/slocum_g2/derivation.md; the priors for calibration are in `priors:`.
# Body frame FRD with the origin at the centre of buoyancy; positions in metres.
# Actuator zero points (`logging:` at the end). pump_cc = m_ballast_pumped (+ buoyant), 1:1. battery_mm is, as
# everywhere in glider_sim, the offset from the battery's neutral position (CG under the CB):
# battery_mm = 25.4 * (m_battpos - 0.4073), m_battpos in inches (+ forward). 0.4073 in is where the peer's
# relation levels the glider at zero pumped volume (T3 / |T2|, glidertrim units); comet flew every yo at
# 0.405 in (yo10.ma). The battery's neutral position is calibratable (priors.battery_neutral_position_m).
# rudder_deg = m_fin in degrees, + turns to starboard (spiral.mi set_heading doc: "C_FIN(rad), >0 turns to stbd").
name: slocum_g2_shallow
description: Teledyne Slocum G2 shallow (200 m), comet 2019 ballasting, rudder-steered
reference_density_kgm3: 1024.0     # [data] median in-situ density of the three comet 2019 segments, 1024.06 (TEOS-10 from the CTD; 1023.8-1025.0)
neutral_volume_m3: 0.071556        # [peer] Vg at m_ballast_pumped = 0 and zero pressure (our fit on these files: 0.071544-0.071577)
max_depth_m: 200.0                 # G2 shallow depth rating, 200 m (issue 10)
hull:
  length_m: 2.0                    # [derived] equivalent cylinder: Vg / (pi r^2) = 2.01 m; comet is longer than a 1.5 m
                                   # standard G2 (extended bay; mg 73.3 kg), see derivation.md §2
  diameter_m: 0.213                # [estimate] Slocum hull diameter as in slocum_zhou.yaml; bco-dmo's G2 page gives 22 cm
masses:                            # total 73.3 kg = [peer] mg
  hull: {mass_kg: 55.9, position_m: [0, 0, 0],           # [derived] 73.3 - 9.4 - 8.0, stationary mass at the CB
         inertia_kgm2: [0.3, 15.0, 15.0]}                 # [estimate] ~80 % of a uniform 55.9 kg cylinder, 2.0 m x 0.213 m
  fixed:
    # [derived] aft battery / ballast lead that sets the CG: z = fm_z/8 kg with fm_z = m_b/|T2| = 0.3844 kg m
    # (BG = 5.24 mm); x puts the CG under the CB with the battery at neutral (m_battpos 0.4073 in, from T3)
    - {name: aft_battery_and_ballast, mass_kg: 8.0, position_m: [-0.48216, 0.0, 0.048056]}
  battery: {mass_kg: 9.4, neutral_position_m: [0.41034, 0, 0]}   # [zhou] 9.4 kg pitch battery (Table 2.2); 0.40 m at
                                                                 # m_battpos = 0 is an [estimate] (only fm_x matters), + 10.34 mm
added_mass:
  surge_kg: 14.7                   # [gf] k1 = 0.20 of mg (gliderflight DynamicGliderModel default)
  sway_kg: 58.0                    # [estimate] 0.86 x heave, Zhou's sway/heave ratio 60/70 [zhou]
  heave_kg: 67.4                   # [gf] k2 = 0.92 of mg
  roll_kgm2: 0.6                   # [estimate] wing strip theory rho pi c^2/4 b^3/12, c = 0.12 m, b = 0.84 m (S 0.1, AR 7)
  pitch_kgm2: 14.0                 # [estimate] prolate spheroid k' m (a^2 + b^2)/5, a = 1.0 m, k' = 0.9
  yaw_kgm2: 15.0                   # [estimate] as pitch, plus the vertical fin at x = -1 m
hydrodynamics:                     # K = 1/2 rho S C with rho = 1024 kg/m^3, S = 0.1 m^2 [gf]
  K_D0: 8.700      # [peer] Cd0 0.1699 (our fit on these August files: 0.189-0.201, see priors)
  K_D: 537.2       # [gf] Cd1 = a_w^2/(pi e AR) + 9.7 = 0.793 + 9.7 = 10.49 /rad^2
  K_beta: -238.0   # [estimate] side force opposing sideslip: hull a_h 3.8 /rad (-194.6) + vertical fin 0.025 m^2 x 3.4 /rad (-43.5)
  K_L0: 0.0        # symmetric wing and hull [gf]
  K_L: 385.8       # [gf] a_w + a_h = 3.734 + 3.8 = 7.534 /rad; a_w = 2 pi AR/(2 + sqrt(AR^2 (1 + tan^2 43deg) + 4))
  K_MR: -20.0      # [estimate] roll moment from sideslip: fin above the axis (-7) plus the 43 deg wing sweep
  K_q1: -20.0      # [zhou] roll damping; wing strip theory gives -17 at 0.33 m/s
  K_M0: 0.0        # symmetric body (the data show no dive/climb pitch asymmetry beyond 0.5 deg in 154/156)
  K_M: -70.8       # [derived] reproduces T1 = 2013 /m^3 in the 6-DOF steady glide with the pump at 0.71 m
                   # (derive_vehicle.py); the pitch data identify only the pump arm and K_M together
  K_q2: -100.0     # [estimate] pitch damping; Zhou -60 for a 1.5 m hull, slender-body scaling gives ~-150 at 2 m
  K_MY: 83.0       # [estimate] yaw moment from sideslip: fin 0.025 m^2 at x = -1.0 m (+43.5) + hull side force at x = -0.2 m (+39)
  K_q3: -400.0     # [derived] with the proposed rudder (K_Ndelta 20.66), -K_Ndelta/K_q3 = 0.052 rad/s per rad = the measured
                   # turn-rate gain 0.473 U^2 at 0.33 m/s (derivation.md §5.3); an estimate beyond that (prior: factor 1.6)
  K_pp: 0.5        # [zhou]-like quadratic damping, only matters near zero speed
  K_qq: 4.0        # [estimate] twice Zhou's 2.0 for the longer hull
  K_rr: 4.0        # [estimate]
rudder:                            # the movable rudder (m_fin); model and equations: derivation.md §5
  area_m2: 0.012                   # [estimate] movable rudder ~0.12 m x 0.10 m (prior: 50 %)
  aspect_ratio: 3.0                # [estimate] geometric ~1.5, doubled by the hull acting as an end plate
                                   # lift slope 3.363 /rad [derived]: 2 pi A/(2 + sqrt(A^2 + 4)) (the default)
  position_m: [-1.0, 0.0, -0.17]   # [estimate] centre of pressure: tail of the 2.0 m hull, 6 cm above the hull top
  stall_deg: 20.0                  # [estimate] low-Re symmetric section; the data reach 13.4 deg (0.234 rad)
pump_position_m: [0.71, 0.0, 0.0]  # [zhou] Table 2.2: the nose piston at 71 cm from the CB (same nose module on the G2)
antenna_position_m: [-1.15, 0.0, -0.40]   # [estimate] GPS/Iridium antenna in the tail fin
seabed_contact:
  rest_clearance_m: 0.1065         # hull radius
  static_friction: 0.5             # [estimate]
  kinetic_friction: 0.4            # [estimate]
surface:
  heave_damping_ns_per_m: 1550.0   # [estimate] critical: 2 sqrt(rho g L D (m + m_f3)) = 1552
  roll_pitch_damping_nms: 500.0    # [estimate] ~critical for the waterplane pitch stiffness rho g D L^3/12 = 1430 N m/rad
actuators:
  pump:                            # G2 shallow piston pump in the nose, pump_cc = m_ballast_pumped
    min_cc: -233.0                 # [data] c_ballast_pumped clips the yo's -1000/+1000 to -233/+233 in all three files
    max_cc: 233.0                  #        (m_ballast_pumped reaches -231.4/+230.9); glidersim uses +-233 too [gs]
    piston_area_m2: 0.0035         # [estimate] 67 mm bore; only the rates below are measured
    pump_displacement_m3_per_rev: 4.38e-6    # [data] D*omega/2pi = 43.8 cc/s: out-rate extrapolated to 0 m = in-rate at 0-2 m
    motor_speed_rad_s: 62.83
    leak_coeff_m3_per_s_per_pa: 2.3e-11      # [data] out-rate 35.5 cc/s at 35-36 m, 34.3 cc/s at 40.7 m (m_ballast_pumped_vel)
    retract_quartic: [0.0, 0.0, 0.0, 0.0, 0.012514]   # [data] 43.8 cc/s in-rate near the surface / piston area (no depth data)
    motor_efficiency: 0.5          # [estimate]
    valve_power_w: 10.0            # [estimate] the shallow piston is motor-driven both ways
    deadband_cc: 2.0               # [data] m_ballast_pumped settles within ~2.5 cc of c_ballast_pumped (231 vs 233)
  battery:                         # lead-screw pitch battery, battery_mm = 25.4 * (m_battpos - 0.4073) (+ forward)
    min_mm: -41.08                 # [estimate] m_battpos -1.21 in, symmetric to the max (never commanded in these files)
    max_mm: 20.39                  # [data] m_battpos 1.21 in: c_battpos saturates there (surface pitch servo) in all three files
    motor_speed_rad_s: 62.83
    screw_lead_m: 0.001
    gear_ratio: 2.94               # [data] -> 3.40 mm/s = 0.134 in/s, the 90th percentile of |d m_battpos/dt| while moving
    motor_power_w: 2.0             # [estimate]
    deadband_mm: 0.5               # [data] m_battpos sits within 0.02 in (0.5 mm) of c_battpos
  rudder:                          # the rudder servo, rudder_deg = m_fin in degrees
    min_deg: -25.78                # [gs] glidersim's fin actuator limit +-0.45 rad (not reached in these files;
    max_deg: 25.78                 #      the heading autopilot limits c_fin to +-0.23 rad = 13.2 deg [data])
    speed_deg_s: 3.44              # [data] 0.06 rad/s: |d m_fin/dt| reaches 0.053 rad/s between 4.46 s samples and a
                                   # 0.2 rad step completes within two samples (glidersim's 0.02 rad/s is too slow)
    motor_power_w: 1.0             # [estimate]
    deadband_deg: 2.0              # [gs] 0.035 rad; |m_fin - c_fin| has p95 0.04-0.05 rad [data]
effects:
  hull_compressibility: {epsilon_per_pa: 5.0e-10}   # [gf] [peer] (5e-10 /Pa; Vg is defined with it). NB glider-sim steady
                                                     # and the gap workflow's baseline evaluate the vehicle with effects off
priors:    # MAP calibration (glider-sim gap --calibrate): value (default: this file's), 1-sigma sd, dist; derivation.md §6.
           # They describe the G2 shallow class, not one deployment: the trim (neutral volume, battery neutral
           # position, cg_y_mm) is set anew for each deployment's water (docs/deployment_calibration.md)
  K_D0: {sd: 0.25, dist: lognormal, source: "class prior: peer Cd0 0.1699 (trim_results.txt, July dives); 25 %: Slocum fits
         span Cd0 0.15-0.25 (Merckelbach et al. 2019), the August files give 0.189-0.201 (+11 to +18 %,
         docs/slocum_g2/results/trim.md): fouling and payload"}
  neutral_volume_m3: {sd: 7.2e-4, source: "class prior (trim, set per deployment): a G2 is ballasted for its water, V0 =
                      m/rho; Baltic to open ocean (1004-1028 kg/m^3) is -0.4 to +2.0 % of comet's Vg, and glidertrim's
                      ballast changes of ~50 g add 0.07 %; 1 % (720 cc) about the peer's Vg"}
  K_L: {sd: 0.15, dist: lognormal, source: "gliderflight a_w(AR 7, sweep 43 deg) + a_h 3.8 /rad (Merckelbach et al. 2019
        hold these fixed); 15 % for the lifting-line formula and the hull term"}
  K_D: {sd: 0.30, dist: lognormal, source: "gliderflight Cd1 = a_w^2/(pi e AR) + 9.7; the hull's empirical 9.7 /rad^2
        dominates; 30 %"}
  K_M: {sd: 30.0, source: "derived from the peer's T1 = 2013 /m^3 with the pump at 0.71 m (derive_vehicle.py); a +-0.05 m
        pump arm moves it by ~25 kg/rad; the pump arm and K_M are one identifiable combination"}
  K_M0: {sd: 1.0, source: "symmetric hull; 1 kg = ~1.9 deg of pitch at 0.33 m/s; the comet dive/climb pitch offsets from the
         peer relation imply |K_M0| < ~0.3"}
  battery_neutral_position_m: {sd: 0.0127, source: "class prior (trim, the pitch offset T3/|T2|, set per deployment):
                               centred on comet's T3/|T2| (m_battpos 0.4073 in); 0.5 in (12.7 mm) sd: the level-flight
                               battery position moves with the payload and ballast between deployments (comet's
                               August files alone give 0.399-0.431 in, results/trim.md; sebastian 2014 needs ~1 in
                               more, docs/deployment_calibration.md)"}
  cg_y_mm: {sd: 2.0, source: "nominally symmetric; comet flies at -10.3 deg roll, which the 6-DOF gives at -1.0 mm
            (derivation.md §4): 2 mm covers +-20 deg of roll"}
  cg_z_mm: {sd: 1.6, source: "BG 5.24 mm from the peer's T2 and a 9.4 kg battery, 30 % (the battery never moves in flight
            on comet, so T2 cannot be checked there)"}
  compressibility_per_pa: {sd: 1.5e-10, source: "gliderflight / Merckelbach et al. 2019 default, also the peer's; 30 %;
                           over 0-45 m it is worth 0-16 cc"}
  K_q3: {sd: 0.5, dist: lognormal, source: "with the rudder gives the measured turn-rate gain 0.473 U^2 within 25 %
         (derive_vehicle.py); a fit to the comet turns wants -680 (derivation.md §5.4)"}
  K_MY: {sd: 60.0, source: "fin 0.025 m^2 at x = -1 m plus hull side force; the Munk term m_f2 - m_f1 = 43 kg/rad is the
         neutral point; the comet turns prefer ~7 (derivation.md §5.4)"}
  K_beta: {sd: 0.5, dist: lognormal, source: "hull a_h 3.8 /rad on S = 0.1 plus the vertical fin; 50 %"}
  K_MR: {sd: 40.0, source: "fin above the axis (-7) and the 43 deg sweep; Zhou/Bhatta use -60"}
  rudder_area_m2: {sd: 0.5, dist: lognormal, source: "0.12 m x 0.10 m estimate, 50 %; with K_q3 only the ratio is seen in
                   steady turns: the measured gain 0.473 +- 0.011 U^2 per rad (comet 034) is the better-known quantity"}
logging:   # how the Slocum channels map onto the measured-data columns: column = scale * (channel - offset)
  battery_mm: {channel: m_battpos, scale: 25.4, offset: 0.4073}   # inches about the neutral position (see the top)
  pump_cc: {channel: m_ballast_pumped}                              # the shallow pump; m_de_oil_vol is empty on comet
  rudder_deg: {channel: m_fin, scale: 57.29577951308232}            # rad -> deg; the rudder, not a wingtip
