"""ROS 2 launch file for ROS installs: the same nodes, namespaces and params as `glider-sim launch`
(glider_sim.launcher.graph_nodes and resolved_params).

  ros2 launch glider_sim glider_graph.launch.py out:=BAG                      # actuator schedule
  ros2 launch glider_sim glider_graph.launch.py mission:=true out:=BAG        # virtual-mooring mission
  ros2 launch glider_sim glider_graph.launch.py fleet:=fleets/two_moorings.yaml out:=BAG

pip installs have no `launch` package; there `glider-sim launch --config <params.yaml>` (or
`--fleet <fleet.yaml>`) does the same.
"""
import tempfile
from pathlib import Path

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def nodes(context):
    from glider_sim.launcher import graph_nodes, load_fleet, resolved_params, vehicle_plan
    from glider_sim.resources import config_path, find_scenario
    fleet = LaunchConfiguration("fleet").perform(context)
    if fleet:
        params, vehicles = load_fleet(find_scenario(fleet, field="fleet"))
    else:
        mission = LaunchConfiguration("mission").perform(context).lower() == "true"
        params = config_path("ros/mission.params.yaml" if mission else "ros/graph.params.yaml")
        default = "missions/virtual_mooring.yaml" if mission else "scenarios/virtual_mooring_24h.yaml"
        scenario = LaunchConfiguration("scenario").perform(context) or default
        vehicles = [vehicle_plan(find_scenario(scenario, [params]))]
    resolved = resolved_params(Path(params), vehicles, True, bool(fleet),
                               Path(tempfile.mkdtemp(prefix="glider_graph_")) / "params.yaml")
    out = LaunchConfiguration("out").perform(context)
    result = []
    for _name, exe, namespace in graph_nodes(vehicles):
        parameters = [str(resolved)] + ([{"output": out}] if exe == "recorder_node" else [])
        result.append(Node(package="glider_sim", executable=exe, namespace=namespace or None,
                           parameters=parameters, output="screen"))
    return result


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("mission", default_value="false", description="run mission_node"),
        DeclareLaunchArgument("scenario", default_value="", description="scenario or mission YAML"),
        DeclareLaunchArgument("fleet", default_value="", description="fleet YAML (one namespace per glider)"),
        DeclareLaunchArgument("out", default_value="glider_bag"),
        OpaqueFunction(function=nodes),
    ])
