"""A node answers no tick before its publishers reach the nodes that must hear them (the recorder
included), so no command or state is lost at the start of a run."""
from __future__ import annotations

from glider_msgs_py import names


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
            infos = node.get_subscriptions_info_by_topic(topic)
            if not any(i.node_name == names.RECORDER_READER for i in infos):
                return False
    return True
