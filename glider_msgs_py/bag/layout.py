"""The rosbag2 (Jazzy) bag layout: a directory with metadata.yaml (version 9) and one MCAP file."""
from __future__ import annotations

import os
from typing import Union

PathLike = Union[str, "os.PathLike[str]"]

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
LIBRARY = "glider_sim.bag"
DEFAULT_CHUNK_SIZE = 4 * 1024 * 1024
