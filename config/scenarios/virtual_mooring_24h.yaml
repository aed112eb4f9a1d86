# 24 h virtual-mooring profile for Tsukuyomi on the engine (Nakamura 2013 §I, Figs. 1, 34, 36):
# dive, brake for a soft landing, sleep on the seabed, ascend, surface for GPS/Iridium, repeat.
# An actuator schedule, not the closed-loop mission controller (that is glider_control).
description: Tsukuyomi, 3000 m seabed, 2 h seabed sleep, 30 min at the surface
vehicle: tsukuyomi.yaml
environment:
  seabed: {kind: constant, depth_m: 3000.0}
  density: {kind: constant, value_kgm3: 1025.0}
  temperature: {kind: table, depth_m: [0, 200, 1000, 3000], temperature_c: [20.0, 12.0, 4.0, 1.6]}
  origin_lat_deg: 34.0
  origin_lon_deg: 139.5
initial: {depth_m: 0.0, actuators: {pump: 500.0, battery: -12.0}}
dt_s: 1.0
output_period_s: 10.0
duration_s: 86400.0
cycles: 3
steps:
  - {name: dive, when: {at_surface_for_s: 600}, set: {pump: -1000.0, battery: 12.0}}   # CG +2 mm, -1 L
  - {name: brake, when: {depth_gt_m: 2677.0}, set: {battery: 0.0, pump: 0.0}}       # Fig. 36: CG neutral, +1 L at ~10 cc/min
  - {name: sleep, when: {on_seabed_for_s: 60.0}, set: {pump: -300.0}}                # heavier in water to stay put
  - {name: ascend, when: {on_seabed_for_s: 7200.0}, set: {pump: 1000.0, battery: -12.0}}   # CG -2 mm, +1 L
  - {name: surface, when: {depth_lt_m: 2.0}, set: {pump: 500.0}}
