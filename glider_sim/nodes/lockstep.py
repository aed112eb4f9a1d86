"""Lockstep helpers. `publishers_matched`: a node answers no tick before its publishers reach the
nodes that must hear them (the recorder included), so no command or state is lost.
`lockstep_gaps`: is a recorded graph bag complete? Every tick has one message on each per-tick
topic (one per actuator node on /glider/actuators); a recorder that subscribed late or fell behind
shows as missing ticks. It reads the raw CDR stamps: no rclpy, quick on long bags."""
from __future__ import annotations

from collections import Counter
from pathlib import Path

from glider_msgs_py import names
from glider_msgs_py.bag import read_bag, stamp_ns


def publishers_matched(node, publishers: dict, required: dict[str, str]) -> bool:
    """Every publisher has matched every subscription the graph lists for its topic (the recorder's
    included), and the topics in `required` (topic -> node name) have that node subscribed."""
    for topic, pub in publishers.items():
        infos = node.get_subscriptions_info_by_topic(topic)
        if topic in required and not any(i.node_name == required[topic] for i in infos):
            return False
        if pub.get_subscription_count() < len(infos):
            return False
    if names.RECORDER_READER in node.get_node_names():
        for topic in publishers:
            if not any(i.node_name == names.RECORDER_READER for i in node.get_subscriptions_info_by_topic(topic)):
                return False
    return True


PER_TICK_STAMPED = (names.CLOCK, names.ODOM, names.IMU, names.PRESSURE, names.ALTIMETER,
                    names.STATUS, names.TICK_ACK, names.ACTUATORS)
PER_TICK_UNSTAMPED = (names.DEPTH,)            # std_msgs/Float64: checked by its log time
STARTUP_REPEATS = (names.CLOCK, names.ACTUATORS)   # t = 0 repeats until every actuator answered


def lockstep_gaps(bag: str | Path, actuators: int, dt_s: float = 1.0) -> dict[str, dict]:
    """Per topic with a fault: how many ticks from 0 to the last acknowledged tick it lacks or holds
    too often (more than `actuators` joint states on /glider/actuators), and the first such tick [s].
    {} for a complete bag."""
    seen = {topic: Counter() for topic in PER_TICK_STAMPED + PER_TICK_UNSTAMPED}
    for topic, _type, log_ns, data in read_bag(bag):
        if topic in seen:
            seen[topic][log_ns if topic in PER_TICK_UNSTAMPED else stamp_ns(data)] += 1
    if not seen[names.TICK_ACK]:
        return {names.TICK_ACK: {"missing": "all", "duplicated": 0, "first_s": 0.0}}
    dt_ns = int(round(dt_s * 1e9))
    ticks = range(0, max(seen[names.TICK_ACK]) + 1, dt_ns)
    gaps = {}
    for topic, counts in seen.items():
        per_tick = actuators if topic == names.ACTUATORS else 1
        missing = [t for t in ticks if counts.get(t, 0) < per_tick]
        duplicated = [t for t in ticks if counts.get(t, 0) > per_tick
                      and not (t == 0 and topic in STARTUP_REPEATS)]
        if missing or duplicated:
            gaps[topic] = {"missing": len(missing), "duplicated": len(duplicated),
                           "first_s": min(missing + duplicated) / 1e9}
    return gaps
