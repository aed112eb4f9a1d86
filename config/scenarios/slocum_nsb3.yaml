# comet's Slocum G2 (rudder-steered) at the start of its nsb3 mission, for flying a Slocum mission file
# through the node graph (mission_node's `mission_file`, config/ros/slocum_nsb3.params.yaml). The mission
# itself is the .mi file; this file gives only the vehicle, the sea and the start.
description: Slocum G2 shallow on a level 45 m seabed at the first nsb3 waypoint, for Slocum mission files
vehicle: ../vehicles/slocum_g2_shallow.yaml
environment:
  seabed: {kind: constant, depth_m: 45.0}        # [data] comet's nsb3 segments fly in 32-42 m of water (docs/slocum_missions.md); level here, so the yo turns on its 4 m altitude target
  density: {kind: constant, value_kgm3: 1024.0}  # the vehicle's reference density (its YAML: comet's in-situ median)
  current: {kind: uniform, north_mps: 0.0, east_mps: 0.0}   # still water: the test reads the yo, not the drift
  origin_lat_deg: 54.2383                        # nsb3 goto_l10.ma first waypoint, 5414.300 N
  origin_lon_deg: 7.4905                         # 729.430 E
initial: {depth_m: 0.0, actuators: {pump: 233.0, battery: 20.39}}   # at the surface, full buoyancy, battery forward (as SlocumRun starts)
mission_file: null    # flown with a Slocum mission: mission_node's mission_file parameter names the .mi
dt_s: 1.0
output_period_s: 10.0
duration_s: 1800.0
