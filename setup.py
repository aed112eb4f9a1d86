"""ament_python-style setup for the glider_sim package.

Runtime dependencies are pinned in requirements.txt (installed by `make venv`),
so install_requires is deliberately empty.
"""
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = "glider_sim"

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
    install_requires=[],
    zip_safe=True,
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE_NAME]),
        ("share/" + PACKAGE_NAME, ["package.xml"]),
        ("share/" + PACKAGE_NAME + "/config/vehicles", sorted(glob("config/vehicles/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/scenarios", sorted(glob("config/scenarios/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/missions", sorted(glob("config/missions/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/ros", sorted(glob("config/ros/*.yaml"))),
        ("share/" + PACKAGE_NAME + "/config/ocean",
         sorted(glob("config/ocean/*.yaml") + glob("config/ocean/*.nc") + glob("config/ocean/*.csv"))),
        ("share/" + PACKAGE_NAME + "/launch", sorted(glob("launch/*.launch.py"))),
        # the executables `ros2 run glider_sim <node>` resolves
        ("lib/" + PACKAGE_NAME, sorted(glob("ros2_executables/*"))),
    ],
    entry_points={
        "console_scripts": [
            "glider-sim = glider_sim.cli:main",
        ],
    },
)
