# Shallow virtual mooring with the Slocum of Zhou 2012: the same state machine as Tsukuyomi's
# (config/missions/virtual_mooring.yaml) on a 150 m seabed, with roll through the deflectable
# wingtips (Zhou 2012 Ch. 3). Gains were tuned on steady glides (test/test_mission_control.py).
description: Slocum (Zhou 2012) virtual mooring, 150 m seabed, 10 min sleep, wingtip roll control
vehicle: slocum_zhou.yaml
environment:
  seabed: {kind: constant, depth_m: 150.0}
  density: {kind: constant, value_kgm3: 1000.0}       # the vehicle's reference density (its YAML)
  current: {kind: uniform, north_mps: 0.0, east_mps: 0.1}
  origin_lat_deg: 41.5
  origin_lon_deg: -70.7
initial: {depth_m: 0.0, actuators: {pump: 233.0, battery: -6.0}}
dt_s: 1.0
output_period_s: 10.0
duration_s: 86400.0
seed: 0
mission:
  cycles: 2
  watch_circle: {lat_deg: 41.5, lon_deg: -70.7, radius_m: 500.0}
  seabed_depth_m: 150.0
  states:
    surface: {depth_m: 1.0, transmit_s: 300.0, gps_timeout_s: 900.0, pump_cc: 233.0, battery_mm: -6.0}
    dive:                          # Zhou 2012 Table 2.5 dive: -233 cc; battery 6.2 mm trims -23 deg (glider-sim steady)
      pump_cc: -233.0
      battery_mm: 6.2
      pitch_deg: -23.0
    brake:
      pump_cc: 0.0
      battery_mm: 0.0
      pump_rate_cc_per_min: 900.0  # the nose piston's ~15 cc/s at 150 m (vehicle YAML)
      trim_rate_ratio: 0.63        # steady descent at battery 0 / at 8.5 mm: 0.154 / 0.245 m/s (glider-sim steady)
      altitude_m: 0.0
      touchdown_altitude_m: 0.2    # hull radius 0.107 m plus margin
    sleep: {duration_s: 600.0, pump_cc: -250.0}
    ascend: {pump_cc: 233.0, battery_mm: -6.2, pitch_deg: 23.0}
  guidance: {gps_correction: true, current_gain: 1.0, capture_radius_m: 100.0}
  control:
    start_depth_m: 5.0
    roll_actuator: wingtip
    # battery mm per deg of pitch; plant about -0.95 deg/mm (glider-sim steady, 0 to 8.5 mm)
    pitch: {kp: 0.3, ki: 0.01, out_min: -11.0, out_max: 8.9, rate_limit: 2.0, deadband: 0.2}
    # wingtip deg per deg of roll; plant 4.5 deg/deg diving, 1.2 deg/deg climbing (glider-sim steady)
    roll: {kp: 0.05, ki: 0.005, out_min: -15.0, out_max: 15.0, rate_limit: 4.5, deadband: 0.12}
    # climbing, the model's lateral mode is unstable open loop (a +-10 deg roll limit cycle with any
    # wingtip or roll-mass offset): the climb loop damps it through the filtered roll rate (kd)
    roll_climb: {kp: 0.3, ki: 0.01, kd: 1.0, derivative_filter_s: 3.0, out_min: -15.0, out_max: 15.0, rate_limit: 4.5,
                 deadband: 0.23}
    # roll demand within what the wingtips hold climbing: 10.1 deg at 10 deg, 11.7 deg at their 15 deg limit
    # (glider-sim steady); a larger demand pins them, and the lightly damped climb mode then limit-cycles
    heading: {kp: 0.5, ki: 0.0, out_min: -10.0, out_max: 10.0, rate_limit: 2.0, deadband: 0.2}
    turn_sign_dive: 1              # + wingtip rolls to starboard: diving it turns to starboard,
    turn_sign_climb: -1            # climbing to port (Zhou 2012 Table 2.6 spirals; glider-sim steady)
  limits:
    max_depth_m: 200.0             # vehicle rating
    stall_s: 600.0
    stall_m: 2.0
    sensor_timeout_s: 30.0
    mission_timeout_s: 86400.0
    actuator_timeout_s: {pump: 120.0, battery: 60.0, wingtip: 300.0}   # wingtip: open loop, judged by the roll response
    actuator_tolerance: {pump: 2.0, battery: 0.3, wingtip: 0.3}
  energy:
    hotel_w: 1.0                   # [estimate] science bay and flight computer
    sleep_hotel_w: 0.1             # [estimate] flight computer asleep
  drop_weight:
    mass_kg: 0.5                   # [estimate] Slocum-style emergency weight
    after_s: 120.0
