# Two Tsukuyomis on virtual moorings 2.2 km apart, in one graph: one /clock (dynamics_node simulates
# both), one recorder, and a namespace per glider (/glider1/..., /glider2/...) holding its topics,
# its actuator nodes and its mission_node.
#   glider-sim launch --fleet config/fleets/two_moorings.yaml --out BAG
params: ../ros/mission.params.yaml        # every node's parameters, as for one glider
gliders:
  glider1:
    scenario: ../missions/virtual_mooring.yaml
  glider2:
    scenario: ../missions/virtual_mooring.yaml
    parameters:                           # this glider's nodes only (mission_node: its watch circle)
      watch_circle_lat_deg: 34.02         # 2.2 km north of glider1's circle
