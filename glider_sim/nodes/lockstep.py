"""Shared by the lockstep controllers (schedule_node, mission_node): a controller answers no tick
before its publishers reach the nodes that must hear them, so no command or state is lost."""
from __future__ import annotations


def publishers_matched(node, publishers: dict, required: dict[str, str]) -> bool:
    """Every publisher has matched every subscription the graph lists for its topic (the recorder's
    included), and the topics in `required` (topic -> node name) have that node subscribed."""
    for topic, pub in publishers.items():
        infos = node.get_subscriptions_info_by_topic(topic)
        if topic in required and not any(i.node_name == required[topic] for i in infos):
            return False
        if pub.get_subscription_count() < len(infos):
            return False
    if "recorder_node" in node.get_node_names():
        for topic in publishers:
            if not any(i.node_name == "recorder_node" for i in node.get_subscriptions_info_by_topic(topic)):
                return False
    return True
