"""ROS 2 launch file for ROS installs.

  ros2 launch glider_sim glider_graph.launch.py out:=BAG                      # actuator schedule
  ros2 launch glider_sim glider_graph.launch.py mission:=true out:=BAG        # virtual-mooring mission

pip installs have no `launch` package; there `glider-sim launch --config <params.yaml>` does the same.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def nodes(context):
    share = get_package_share_directory("glider_sim")
    mission = LaunchConfiguration("mission").perform(context).lower() == "true"
    params = os.path.join(share, "config", "ros", "mission.params.yaml" if mission else "graph.params.yaml")
    default = os.path.join(share, "config", *(("missions", "virtual_mooring.yaml") if mission
                                              else ("scenarios", "virtual_mooring_24h.yaml")))
    scenario = LaunchConfiguration("scenario").perform(context) or default
    common = [params, {"scenario": scenario}]
    controller = "mission_node" if mission else "schedule_node"
    out = [Node(package="glider_sim", executable=exe, parameters=common, output="screen")
           for exe in ("dynamics_node", "pump_node", "battery_node", "roll_mass_node", controller)]
    out.append(Node(package="glider_sim", executable="recorder_node", output="screen",
                    parameters=common + [{"output": LaunchConfiguration("out")}]))
    return out


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("mission", default_value="false", description="run mission_node"),
        DeclareLaunchArgument("scenario", default_value="", description="scenario or mission YAML"),
        DeclareLaunchArgument("out", default_value="glider_bag"),
        OpaqueFunction(function=nodes),
    ])
