# Hidden-effect test mission for the model-gap workflow (glider_sim.gap.synthetic): Zhou's Slocum (ballasted for fresh water, 1000 kg/m3)
# doing 0-120 m yos through a thermocline, wingtips deflected on every dive (so that missed steps,
# roll and turn effects show), 5 min at the surface for GPS between yos.
description: Slocum yos 0-120 m through a thermocline, GPS at every surfacing
vehicle: slocum_zhou.yaml
environment:
  density: {kind: table, depth_m: [0, 30, 60, 200], density_kgm3: [999.3, 999.6, 1000.3, 1000.6]}   # fresh water: Zhou ballasts at 1000
  temperature: {kind: table, depth_m: [0, 20, 40, 60, 90, 200], temperature_c: [20.0, 19.5, 15.0, 11.0, 10.0, 9.5]}
  salinity: {kind: constant, value_psu: 0.2}
  origin_lat_deg: 40.0
  origin_lon_deg: -70.0
initial: {depth_m: 0.3, actuators: {pump: 233.0, battery: 8.5}}
dt_s: 1.0
output_period_s: 5.0
duration_s: 6000.0
cycles: 4
steps:
  - {name: dive, when: {at_surface_for_s: 240}, set: {pump: -233.0, battery: 8.5, wingtip: 2.0}}
  - {name: climb, when: {depth_gt_m: 120.0}, set: {pump: 233.0, battery: -8.5, wingtip: 0.0}}   # climbs with deflected tips develop a growing roll oscillation in the engine
  - {name: surface, when: {depth_lt_m: 3.0}, set: {wingtip: 0.0, battery: 8.5}}   # nose down: antenna out
end: {at_surface_for_s: 240}
