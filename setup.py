"""ament_python-style setup for the glider_sim package.

`install_requires` declares what the package needs to run (with the ROS 2 Jazzy pip wheels), so a
plain `pip install .` works; requirements.txt is the exact lock that `make` installs (and adds the
test tools).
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
        # the executables `ros2 run glider_sim <node>` resolves
        ("lib/" + PACKAGE_NAME, sorted(glob("ros2_executables/*"))),
    ],
    entry_points={
        "console_scripts": [
            "glider-sim = glider_sim.cli:main",
        ],
    },
)
