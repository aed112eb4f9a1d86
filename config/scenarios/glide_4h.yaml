# 4 h of continuous saw-tooth gliding between 1000 and 2000 m (Nakamura 2013 §VII, Fig. 41 case c:
# x_G +-2 mm, ΔV +-0.5 L), used by `make bench` for the engine's real-time factor while gliding.
description: Tsukuyomi saw-tooth cruising 1000-2000 m
vehicle: tsukuyomi.yaml
environment:
  density: {kind: constant, value_kgm3: 1025.0}
initial: {depth_m: 1000.0, pitch_deg: -31.7, speed_mps: 0.51, actuators: {pump: -500.0, battery: 12.0}}
dt_s: 1.0
output_period_s: 10.0
duration_s: 14400.0
cycles: 20
steps:
  - {name: climb, when: {depth_gt_m: 2000.0}, set: {pump: 500.0, battery: -12.0}}
  - {name: dive, when: {depth_lt_m: 1000.0}, set: {pump: -500.0, battery: 12.0}}
