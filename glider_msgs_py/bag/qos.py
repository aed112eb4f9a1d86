"""QoS profiles as rosbag2 writes them in metadata.yaml and in the MCAP channel metadata."""
from __future__ import annotations

from typing import Dict, List

import yaml

_INFINITE_NS = (1 << 63) - 1          # rosbag2's "infinite" duration: sec 9223372036 nsec 854775807


def _duration_dict(ns: int) -> Dict[str, int]:
    ns = int(ns)
    if ns <= 0 or ns >= _INFINITE_NS:
        ns = _INFINITE_NS                       # 0 = rmw default = infinite
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos) -> Dict[str, object]:
    """An rclpy QoSProfile as one entry of rosbag2's (v9) offered_qos_profiles list."""
    def policy(value) -> str:
        return getattr(value, "name", str(value)).lower()

    return {
        "history": policy(qos.history),
        "depth": int(qos.depth),
        "reliability": policy(qos.reliability),
        "durability": policy(qos.durability),
        "deadline": _duration_dict(qos.deadline.nanoseconds),
        "lifespan": _duration_dict(qos.lifespan.nanoseconds),
        "liveliness": policy(qos.liveliness),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def qos_list(offered_qos_profiles) -> List[Dict[str, object]]:
    """A topic's offered_qos_profiles (YAML text, rosbag2 dicts or rclpy QoSProfiles) as dicts."""
    if offered_qos_profiles is None or offered_qos_profiles == "":
        return []
    if isinstance(offered_qos_profiles, str):
        loaded = yaml.safe_load(offered_qos_profiles)
        return list(loaded or [])
    out = []
    for q in offered_qos_profiles:
        out.append(dict(q) if isinstance(q, dict) else qos_to_dict(q))
    return out


def qos_yaml(profiles: List[Dict[str, object]]) -> str:
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).strip() if profiles else ""


