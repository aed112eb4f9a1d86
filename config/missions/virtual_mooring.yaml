# Virtual mooring with Tsukuyomi (Nakamura et al. 2013 §I, Fig. 1): glide between the surface and a
# 3000 m seabed over one point, land softly (Figs. 36-37), sleep 2 h, ascend, fix by GPS and correct
# the next dive back into the watch circle. Run it with `glider-sim mission` (engine) or through the
# ROS graph with `make demo` / `glider-sim launch --config config/ros/mission.params.yaml`.
description: Tsukuyomi virtual mooring, 3000 m seabed, 2 cycles, 2 h sleep, 0.15 m/s current
vehicle: tsukuyomi.yaml
environment:
  seabed: {kind: constant, depth_m: 3000.0}
  density: {kind: constant, value_kgm3: 1025.0}        # the vehicle's reference density (its YAML)
  temperature: {kind: table, depth_m: [0, 200, 1000, 3000], temperature_c: [20.0, 12.0, 4.0, 1.6]}  # [estimate] NW Pacific
  current: {kind: uniform, north_mps: 0.0, east_mps: 0.15}   # the issue's 0.15 m/s, uniform with depth
  origin_lat_deg: 34.0
  origin_lon_deg: 139.5
initial: {depth_m: 0.0, actuators: {pump: 1000.0, battery: -12.0}}
dt_s: 1.0
output_period_s: 10.0
duration_s: 172800.0               # simulation hard stop; the mission ends itself long before
seed: 0
mission:
  cycles: 2
  watch_circle: {lat_deg: 34.0, lon_deg: 139.5, radius_m: 1500.0}   # centred on the deployment point
  seabed_depth_m: 3000.0           # charted depth at the mooring point
  states:
    surface:
      depth_m: 2.0                 # shallower than this counts as surfaced
      transmit_s: 600.0            # Iridium window after the first fix (Sec. I: data sent at the surface)
      gps_timeout_s: 1800.0        # dive on dead reckoning if no fix comes
      pump_cc: 1000.0              # full buoyancy lifts the tail mast out of the water
      battery_mm: -12.0
    dive:                          # x_G = +2 mm, -1 L (the brake of Fig. 36 needs the -1 L dive; vehicle YAML)
      pump_cc: -1000.0
      battery_mm: 12.0             # feed-forward: the steady glide at +12 mm pitches -35.0 deg (glider-sim steady)
      pitch_deg: -35.0
    brake:                         # Fig. 36: CG back to neutral, +1 L at 1e-5 m^3/min
      pump_cc: 0.0
      battery_mm: 0.0
      pump_rate_cc_per_min: 10.0
      trim_rate_ratio: 0.27        # steady descent at the brake trim / at the dive trim: 0.121 / 0.450 m/s (glider-sim steady)
      altitude_m: 0.0              # 0: no altimeter trigger (its 100 m range is shorter than the ~350 m brake)
      touchdown_altitude_m: 0.3      # the hull radius (0.159 m) plus margin: resting on the seabed
    sleep:
      duration_s: 7200.0           # 2 h on the seabed
      pump_cc: -1000.0             # heavier in water so it stays put (Sec. I); -300 cc slid in 0.2 m/s
    ascend:                        # x_G = -2 mm, +1 L: the mirror of the dive
      pump_cc: 1000.0
      battery_mm: -12.0
      pitch_deg: 35.0
  guidance:
    gps_correction: true
    current_gain: 1.0              # the whole dead-reckoning error goes into the current estimate
    capture_radius_m: 300.0        # inside this, hold the course (no hunting over the mooring point)
  control:
    start_depth_m: 10.0            # loops start below the surface wave zone
    roll_actuator: roll_mass       # lateral battery shift (Fig. 42)
    # battery mm per deg of pitch error; plant: -1.75 deg/mm about +-12 mm (glider-sim steady)
    pitch: {kp: 0.15, ki: 0.004, kd: 0.0, out_min: -25.0, out_max: 25.0, rate_limit: 5.0, deadband: 0.3}
    # roll-mass mm per deg of roll error; plant 0.81 deg/mm diving, 10 deg/mm climbing (glider-sim steady)
    roll: {kp: 0.2, ki: 0.01, out_min: -30.0, out_max: 30.0, rate_limit: 5.0, deadband: 0.3}
    roll_climb: {kp: 0.1, ki: 0.001, out_min: -15.0, out_max: 15.0, rate_limit: 5.0, deadband: 0.2}   # deadband = the actuator's
    # deg of roll set point per deg of heading error
    heading: {kp: 0.5, ki: 0.0, out_min: -25.0, out_max: 25.0, rate_limit: 2.0, deadband: 0.2}
    turn_sign_dive: -1             # + roll (starboard down) turns Tsukuyomi to port, diving and climbing
    turn_sign_climb: -1            # (Fig. 42, Conclusion 5; glider-sim steady)
  limits:
    max_depth_m: 3000.0            # vehicle rating
    stall_s: 1800.0                # no 5 m of depth change in 30 min with the pump idle
    stall_m: 5.0
    sensor_timeout_s: 60.0
    mission_timeout_s: 172800.0
    actuator_timeout_s: {pump: 900.0, battery: 60.0, roll_mass: 60.0}
    actuator_tolerance: {pump: 2.0, battery: 0.5, roll_mass: 0.5}
  energy:
    hotel_w: 2.0                   # [estimate] CTD, attitude sensors and controller while flying
    sleep_hotel_w: 0.2             # [estimate] controller only (Sec. I: all else shut off on the seabed)
  drop_weight:
    mass_kg: 2.0                   # [estimate] emergency weight (deep-glider practice; not in Nakamura)
    after_s: 600.0                 # released if an emergency ascent is not rising after this long
