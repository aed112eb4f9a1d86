# Comet-like yos of the G2 vehicle: battery fixed at m_battpos 0.405 in (-0.06 mm from neutral) as in yo10.ma, pump to its
# +-233 cc stops, turning at 40 m and 3 m in 1024 kg/m^3 water; no rudder (the engine has none yet).
# A time-domain sanity check of config/vehicles/slocum_g2_shallow.yaml (derivation.md §4).
description: G2 yos 3-40 m, m_battpos 0.405 in
vehicle: ../../../config/vehicles/slocum_g2_shallow.yaml
environment:
  density: {kind: constant, value_kgm3: 1024.0}
  seabed: {kind: constant, depth_m: 60.0}
initial: {depth_m: 1.0, pitch_deg: 0.0, actuators: {pump: 0.0, battery: -0.06}}
dt_s: 1.0
output_period_s: 5.0
duration_s: 3600.0
cycles: 3
steps:
  - {name: dive, when: {depth_lt_m: 3.0}, set: {pump: -233.0, battery: -0.06}}
  - {name: climb, when: {depth_gt_m: 40.0}, set: {pump: 233.0, battery: -0.06}}
end: {depth_lt_m: 2.0}
