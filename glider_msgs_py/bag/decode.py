"""Bag messages deserialized into their generated rclpy classes (the one module here that needs rclpy)."""
from __future__ import annotations

from typing import Dict, List, Tuple

from glider_msgs_py.bag.definitions import message_class
from glider_msgs_py.bag.layout import PathLike
from glider_msgs_py.bag.reader import read_bag


def decode_bag(path: PathLike, strict: bool = False) -> List[Tuple[str, str, int, object]]:
    """Like read_bag, with each message deserialized into its generated rclpy class."""
    from rclpy.serialization import deserialize_message

    classes: Dict[str, object] = {}
    out = []
    for topic, type_name, log_time, data in read_bag(path, strict):
        cls = classes.get(type_name)
        if cls is None:
            cls = classes[type_name] = message_class(type_name)
        out.append((topic, type_name, log_time, deserialize_message(data, cls)))
    return out


