"""ament_python-style setup for the glider_sim package.

`install_requires` declares what the package needs to run (with the ROS 2 Jazzy pip wheels), so a
plain `pip install .` works; requirements.txt is the exact lock that `make` installs (and adds the
test tools).

Every node is a `console_scripts` entry point, as ament_python packages declare them. colcon
installs those into lib/<package>/ (setup.cfg's install_scripts), where `ros2 run` looks; a wheel
ignores setup.cfg, so `ros2_executables` writes one small script per entry point at build time and
data_files installs them to lib/glider_sim/ (docs/ros_idioms.md).
"""
import os
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE_NAME = "glider_sim"
NODES = [                                   # `ros2 run glider_sim <name>`
    "dynamics_node = glider_sim.ros.nodes.dynamics_node:main",
    "pump_node = glider_sim.ros.nodes.actuator_node:pump_main",
    "battery_node = glider_sim.ros.nodes.actuator_node:battery_main",
    "wingtip_node = glider_sim.ros.nodes.actuator_node:wingtip_main",
    "roll_mass_node = glider_sim.ros.nodes.actuator_node:roll_mass_main",
    "rudder_node = glider_sim.ros.nodes.actuator_node:rudder_main",
    "schedule_node = glider_sim.ros.nodes.schedule_node:main",
    "mission_node = glider_sim.ros.nodes.mission_node:main",
    "recorder_node = glider_sim.ros.nodes.recorder_node:main",
    "bag_player = glider_sim.ros.nodes.bag_player:main",
]
SCRIPT = """#!/usr/bin/env python3
\"\"\"ros2 run {package} {name}: made at install from the entry point '{spec}' (setup.py).\"\"\"
import sys

from {module} import {function}

sys.exit({function}())
"""


def ros2_executables(entry_points, out_dir="build/ros2_executables"):
    """One executable script per `name = module:function` entry point, in out_dir: the files
    `ros2 run` finds in lib/<package>/. They run on the `python3` first on PATH (the venv's, once
    activated); the ROS wheels' bootstrapper re-executes it with the same arguments at start-up."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for spec in entry_points:
        name, target = (part.strip() for part in spec.split("="))
        module, function = target.split(":")
        path = out / name
        path.write_text(SCRIPT.format(package=PACKAGE_NAME, name=name, spec=spec, module=module,
                                      function=function))
        os.chmod(path, 0o755)
        paths.append(str(path))
    return paths


setup(
    name=PACKAGE_NAME,
    version="0.1.0",
    description="Underwater glider simulator on ROS 2 Jazzy",
    license="Apache-2.0",
    packages=find_packages(
        include=["glider_sim", "glider_sim.*",
                 "glider_control", "glider_control.*",
                 "glider_msgs_py", "glider_msgs_py.*"],
        exclude=["test", "test.*"],
    ),
    install_requires=[
        "ros-jazzy-rclpy>=7.1",
        "ros-jazzy-common-interfaces>=5.3",
        "ros-jazzy-rmw-fastrtps-cpp>=8.4",          # rclpy fails to import without an RMW
        "numpy>=2.0",
        "scipy>=1.15",                              # scipy.optimize.elementwise
        "numba>=0.61",
        "mcap>=1.2",
        "mcap-ros2-support>=0.5",
        "PyYAML>=6.0",
        "gsw>=3.6",
        "matplotlib>=3.8",
        "dbdreader>=0.6",
        "tqdm>=4.60",
        "xarray>=2024.1",                           # ocean fields (glider_sim.ocean)
        "netCDF4>=1.6",
        "dask>=2024.1",                             # forecast ensembles (glider_sim.forecast)
        "distributed>=2024.1",
    ],
    zip_safe=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE_NAME]),
        ("share/" + PACKAGE_NAME, ["package.xml"]),
        ("share/" + PACKAGE_NAME + "/config/vehicles", sorted(glob("config/vehicles/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/scenarios", sorted(glob("config/scenarios/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/missions", sorted(glob("config/missions/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/ros", sorted(glob("config/ros/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/fleets", sorted(glob("config/fleets/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/ocean",
         sorted(glob("config/ocean/*.yaml") + glob("config/ocean/*.nc") + glob("config/ocean/*.csv"))),
        ("share/" + PACKAGE_NAME + "/launch", sorted(glob("launch/*.launch.py"))),
        # the executables `ros2 run glider_sim <node>` resolves, made from the entry points
        ("lib/" + PACKAGE_NAME, ros2_executables(NODES)),
    ],
    entry_points={
        "console_scripts": [
            "glider-sim = glider_sim.cli.main:main",
            *NODES,
        ],
    },
)
