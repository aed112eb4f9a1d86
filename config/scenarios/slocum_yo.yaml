# Two 60 m yos of Zhou's Slocum (+-233 cc, +-8.5 mm: Table 2.5 settings), a short scenario for
# checking the ROS graph against the in-process engine.
description: Slocum yos 0-60 m
vehicle: slocum_zhou.yaml
environment:
  seabed: {kind: constant, depth_m: 150.0}
initial: {depth_m: 0.5, pitch_deg: 0.0, actuators: {pump: 0.0, battery: 0.0}}
dt_s: 1.0
output_period_s: 5.0
duration_s: 3600.0
cycles: 2
steps:
  - {name: dive, when: {depth_lt_m: 5.0}, set: {pump: -233.0, battery: 8.5}}
  - {name: climb, when: {depth_gt_m: 60.0}, set: {pump: 233.0, battery: -8.5}}
end: {depth_lt_m: 5.0}
