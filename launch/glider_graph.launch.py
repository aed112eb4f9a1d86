"""ROS 2 launch file for ROS installs: the same nodes, namespaces and params as `glider-sim launch`
(glider_sim.ros.launcher.graph_nodes and resolved_params).

  ros2 launch glider_sim glider_graph.launch.py out:=BAG                      # actuator schedule
  ros2 launch glider_sim glider_graph.launch.py mission:=true out:=BAG        # virtual-mooring mission
  ros2 launch glider_sim glider_graph.launch.py mission:=true namespace:=glider2 out:=BAG
  ros2 launch glider_sim glider_graph.launch.py fleet:=fleets/two_moorings.yaml out:=BAG

One glider runs in `namespace` (default glider: /glider/...); a fleet's gliders each in a namespace
of their name, under the root. Included under a PushRosNamespace, everything moves below it.
Only the documented API of launch and launch_ros is used (DeclareLaunchArgument,
LaunchConfiguration, OpaqueFunction, GroupAction; Node, PushRosNamespace).

pip installs have no `launch` package; there `glider-sim launch --config <params.yaml>` (or
`--fleet <fleet.yaml>`) does the same.
"""
import tempfile
from pathlib import Path

from launch.actions import DeclareLaunchArgument, GroupAction, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node, PushRosNamespace

from launch import LaunchDescription

ARGUMENTS = (
    ("mission", "false", "true: run mission_node on the virtual-mooring mission"),
    ("scenario", "", "scenario or mission YAML (default: the virtual mooring)"),
    ("fleet", "", "fleet YAML: one namespace per glider, one /clock, one recorder"),
    ("namespace", "glider", "the namespace of the one glider (not used with fleet)"),
    ("out", "glider_bag", "bag directory the recorder creates"),
)


def nodes(context):
    """The graph's nodes, from the launch arguments, each in a GroupAction that pushes its namespace
    (relative: below any namespace the launch file is included under)."""
    from glider_sim.ros.launcher import graph_nodes, load_fleet, resolved_params, vehicle_plan
    from glider_sim.ros.resources import config_path, find_scenario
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
        # None: the one glider's nodes, in the `namespace` argument; '' the root; else a fleet's glider
        push = LaunchConfiguration("namespace") if namespace is None else namespace
        parameters = [str(resolved)] + ([{"output": out}] if exe == "recorder_node" else [])
        result.append(GroupAction([PushRosNamespace(push), Node(
            package="glider_sim", executable=exe, parameters=parameters, output="screen")]))
    return result


def generate_launch_description():
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, default, text in ARGUMENTS),
        OpaqueFunction(function=nodes),
    ])
