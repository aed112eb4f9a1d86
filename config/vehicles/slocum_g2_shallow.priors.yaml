# Sidecar of slocum_g2_shallow.yaml: the priors for a MAP calibration (issue 10, "Calibration that is well
# posed") and the rudder block, both PROPOSED SCHEMA that no code reads yet.
#
# Why a sidecar: glider_sim.vehicle.parse_vehicle refuses unknown top-level keys (TOP_KEYS in
# glider_sim/vehicle.py: "field 'priors': is not a known field ..."), and every section refuses unknown
# sub-keys, so neither `priors:` nor `rudder:` can go into the vehicle file before the engine learns them.
# Once it does, both blocks can move into slocum_g2_shallow.yaml unchanged.
#
# Every prior: value (the vehicle file's value unless said), sd (1 sigma), dist (normal | lognormal:
# sd is then the sd of ln(value), i.e. a fractional spread), path (where the value lives in the vehicle
# YAML, or the effect that carries it), source. Derivations: docs/slocum_g2/derivation.md §6.
# "comet 2019 fit" values are what these files say; they are NOT used as prior means (that would count the
# data twice when the calibration runs on the same files) but show where a MAP fit should land.
vehicle: slocum_g2_shallow.yaml
priors:
  K_D0:                      # parasitic drag, Cd0 = K_D0 / (1/2 rho S)
    value: 8.70
    sd: 0.20
    dist: lognormal
    path: hydrodynamics.K_D0
    unit: kg/m
    source: "peer Cd0 0.1699 (trim_results.txt, July dives); sd 20 %: our steady-model fits on the August files give Cd0 0.189-0.201 (+11 to +18 %, results/trim.md), consistent with fouling over 2-4 weeks"
  neutral_volume_m3:         # Vg at zero pressure and m_ballast_pumped = 0
    value: 0.071556
    sd: 1.0e-4
    dist: normal
    path: neutral_volume_m3
    unit: m^3
    source: "peer Vg; sd 100 cc (0.14 %) for re-ballasting between deployments (the peer's glidertrim advises a 45 g weight change); comet 2019 fit 0.071544-0.071577 (results/trim.md)"
  K_L:                       # lift slope
    value: 385.8
    sd: 0.15
    dist: lognormal
    path: hydrodynamics.K_L
    unit: kg/m/rad
    source: "gliderflight a_w(AR 7, sweep 43 deg) + a_h 3.8 /rad (Merckelbach et al. 2019 hold these fixed); 15 % for the lifting-line formula and the hull term"
  K_D:                       # induced drag
    value: 537.2
    sd: 0.30
    dist: lognormal
    path: hydrodynamics.K_D
    unit: kg/m/rad^2
    source: "gliderflight Cd1 = a_w^2/(pi e AR) + 9.7; the hull's 9.7 /rad^2 dominates and is an empirical value; 30 %"
  K_M:                       # pitch-moment slope
    value: -70.8
    sd: 30.0
    dist: normal
    path: hydrodynamics.K_M
    unit: kg/rad
    source: "derived from the peer's T1 = 2013 /m^3 with the pump at 0.71 m (derive_vehicle.py); sd: a +-0.05 m pump arm moves it by ~+-25 kg/rad, T1 +-5 % (our fits 2032-2120) by ~+-7. NB the pump arm (pump_position_m) and K_M are one identifiable combination"
  K_M0:                      # pitch moment at zero angle of attack
    value: 0.0
    sd: 1.0
    dist: normal
    path: hydrodynamics.K_M0
    unit: kg
    source: "symmetric hull; 1 kg = 0.11 N m at 0.33 m/s = ~1.9 deg of pitch; the comet dive/climb pitch offsets from the peer relation (-0.4 / +0.3 deg) imply |K_M0| < ~0.3"
  battery_neutral_in:        # m_battpos at the battery's neutral position (CG under the CB); battery_mm = 25.4 (m_battpos - this)
    value: 0.4073
    sd: 0.04
    dist: normal
    path: logging.battery_mm.offset_in   # proposed (below); today's loader uses 0 and cannot be told otherwise
    unit: in
    source: "T3/|T2| of the peer's relation (glidertrim units): the m_battpos that levels the glider at zero pumped volume; the operators flew every yo at 0.405 in (yo10.ma); our T3 on these files (0.248-0.268) gives 0.399-0.431 in; 0.04 in = 1 mm of battery = 0.13 mm of CG. The same parameter as a longitudinal CG offset or the effect battery_position_bias"
  cg_lateral_mm:             # lateral CG offset, + starboard
    value: 0.0
    sd: 2.0
    dist: normal
    path: effects.cg_lateral_offset.y_mm
    unit: mm
    source: "nominally symmetric; comet 2019 flies at -10.3 deg roll in every dive and climb, which the 6-DOF gives at y = -1.0 mm (derive_vehicle.py): 2 mm covers +-20 deg"
  bg_fm_z_kgm:               # vertical first mass moment m*z_G (bottom-heaviness), sets pitch and roll stiffness
    value: 0.3844
    sd: 0.30
    dist: lognormal
    path: masses.fixed[0].position_m[2]   # z = fm_z / 8.0 kg
    unit: kg m
    source: "from the peer's T2 (-24.26 /m in glidertrim units) and a 9.4 kg pitch battery; neither can be checked on these files (the battery never moves in flight); 30 %"
  compressibility:
    value: 5.0e-10
    sd: 1.5e-10
    dist: normal
    path: effects.hull_compressibility.epsilon_per_pa
    unit: 1/Pa
    source: "gliderflight / Merckelbach et al. 2019 default, also the peer's (glidertrim does not fit it on a shallow glider); 30 %; over 0-45 m it is worth 0-16 cc, so these files resolve it poorly"
  pump_bias_cc:
    value: 0.0
    sd: 5.0
    dist: normal
    path: effects.pump_volume_bias.cc
    unit: cc
    source: "m_ballast_pumped zero; degenerate with neutral_volume_m3 (rho*dV = dm*g) unless the density varies: calibrate one of the two"
  # lateral-directional set (needed with the rudder; poorly known, see derivation.md §5.4)
  K_q3:
    value: -400.0
    sd: 0.5
    dist: lognormal
    path: hydrodynamics.K_q3
    unit: kg s/rad
    source: "estimate that with the proposed rudder gives the measured turn-rate gain within 25 % (derive_vehicle.py); a fit to the comet turns wants -680"
  K_MY:
    value: 83.0
    sd: 60.0
    dist: normal
    path: hydrodynamics.K_MY
    unit: kg/rad
    source: "fin 0.025 m^2 at x = -1 m plus hull side force; the Munk term m_f2 - m_f1 = 43 kg/rad is the neutral point; the comet turns prefer ~7 (net unstable); 60"
  K_beta:
    value: -238.0
    sd: 0.5
    dist: lognormal          # on |K_beta|
    path: hydrodynamics.K_beta
    unit: kg/m/rad
    source: "hull a_h 3.8 /rad on S = 0.1 plus the vertical fin; 50 %"
  K_MR:
    value: -20.0
    sd: 40.0
    dist: normal
    path: hydrodynamics.K_MR
    unit: kg/rad
    source: "fin above the axis (-7) and the 43 deg sweep; Zhou/Bhatta use -60; 40"
  rudder_K_Ydelta:           # rudder side force per rad: -1/2 rho S_r a_r
    value: -20.66
    sd: 0.5
    dist: lognormal          # on |value|
    path: rudder.area_m2 * rudder.lift_slope_per_rad
    unit: kg/m/rad
    source: "S_r 0.012 m^2 (estimate), a_r 3.36 /rad (A_eff 3); 50 %. With K_q3 only the ratio is identified by steady turns: the measured gain below is the better-known quantity"
  rudder_x_m:
    value: -1.0
    sd: 0.1
    dist: normal
    path: rudder.position_m[0]
    unit: m
    source: "tail of the 2.0 m equivalent hull"
  rudder_z_m:
    value: -0.17
    sd: 0.08
    dist: normal
    path: rudder.position_m[2]
    unit: m
    source: "6 cm above the hull top; the roll the rudder induces is small in the data (|d roll/d fin| <= 2.5 deg/rad, sign changes between dive and climb: results/rudder.md), so this is weakly constrained"
  rudder_turn_rate_gain:     # observable, for checking a calibration: r = k U^2 delta in steady flight
    value: 0.473
    sd: 0.05
    dist: normal
    path: (derived observable, not a model parameter)
    unit: rad/s per (m^2/s^2 rad)
    source: "comet 034 (rudder-held spiral) 0.473 +- 0.011, 154 0.473 +- 0.055, 156 0.74 +- 0.11 (results/rudder.md); glidersim FinModel c0 = 0.5"
logging:                     # proposed: how the Slocum channels map onto the vehicle's actuator coordinates
  battery_mm: {channel: m_battpos, scale_mm_per_in: 25.4, offset_in: 0.4073}   # battery_mm = 25.4 (m_battpos - 0.4073)
  pump_cc: {channel: m_ballast_pumped, scale: 1.0, offset: 0.0}                # the shallow pump; m_de_oil_vol is empty on comet
  rudder_rad: {channel: m_fin, scale: 1.0}                                     # NOT the wingtip: today's loader maps m_fin to wingtip_deg
rudder:                      # proposed `rudder:` block of the vehicle file (derivation.md §5)
  input: m_fin               # rad, + turns to starboard (spiral.mi set_heading doc: "C_FIN(rad), >0 turns to stbd")
  area_m2: 0.012             # [estimate] movable rudder ~0.12 m x 0.10 m
  aspect_ratio_effective: 3.0   # [estimate] geometric ~1.5, doubled by the hull acting as an end plate
  lift_slope_per_rad: 3.363  # [derived] 2 pi A/(2 + sqrt(A^2 + 4)), A = 3 (gliderflight's a_w formula without sweep)
  position_m: [-1.0, 0.0, -0.17]   # [estimate] centre of pressure: tail of the 2.0 m hull, 6 cm above the hull top
  stall_deg: 20.0            # [estimate] low-Re symmetric section; the data reach 13.4 deg (0.234 rad)
  min_rad: -0.45             # [gs] glidersim's fin actuator limit (not in these files)
  max_rad: 0.45
  autopilot_limit_rad: 0.23  # [data] c_fin saturates at +-0.23 rad in 154/156 (x_hd_fin_ap_is_hardover)
  rate_rad_s: 0.06           # [data] lower bound: |d m_fin/dt| reaches 0.053 rad/s between 4.46 s samples; a 0.2 rad
                             # step completes within two samples (<= 9.2 s). glidersim's 0.02 rad/s is too slow for these data
  deadband_rad: 0.035        # [gs]; |m_fin - c_fin| has p95 0.04-0.05 rad [data]
  lag_s: 15.0                # [data] first-order heading-rate lag that minimises the 154 residual (flat 10-30 s)
