"""ROS 2 launch file for ROS installs: `ros2 launch glider_sim glider_graph.launch.py out:=BAG`.

pip installs have no `launch` package; there `glider-sim launch` does the same.
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    share = get_package_share_directory("glider_sim")
    params = os.path.join(share, "config", "ros", "graph.params.yaml")
    scenario = os.path.join(share, "config", "scenarios", "virtual_mooring_24h.yaml")
    common = [params, {"scenario": LaunchConfiguration("scenario")}]
    nodes = [Node(package="glider_sim", executable=exe, parameters=common, output="screen")
             for exe in ("dynamics_node", "pump_node", "battery_node", "roll_mass_node", "schedule_node")]
    nodes.append(Node(package="glider_sim", executable="recorder_node", output="screen",
                      parameters=common + [{"output": LaunchConfiguration("out")}]))
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value=scenario),
        DeclareLaunchArgument("out", default_value="glider_bag"),
        *nodes,
    ])
