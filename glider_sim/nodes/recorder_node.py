"""recorder_node: records graph topics to a rosbag2-compatible MCAP bag (glider_msgs_py.bag).

Parameters
  output              bag directory to create (required)
  topics              topics to record (string array); empty/unset = every topic in the graph
                      except /rosout, /parameter_events and hidden topics
  chunk_period_s      1.0: a chunk is flushed + fsynced once it spans this much sim (log) time,
                      so a SIGKILL loses at most about that much
  discovery_period_s  0.5: how often (wall time) the graph is searched for new topics

Messages are taken serialized (raw CDR, never deserialized) and logged at sim time: stamped
messages (/clock, Header-first types) at their own stamp, others at the latest /clock. The
subscriptions keep common.RECORD_DEPTH messages, and so do the graph's publishers, which also wait
at exit until the recorder has them: the recorder (lower CPU priority) may fall behind the lockstep
chain without losing data.
SIGINT/SIGTERM (common.run_nodes) -> `finish()` takes what is already queued and closes the bag.

    python -m glider_sim.nodes.recorder_node --ros-args -p output:=/tmp/run1
"""
from __future__ import annotations

import sys
from typing import Callable, Dict, List, Optional

from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from glider_msgs_py.bag import BagWriter, message_class, stamp_ns, starts_with_stamp
from glider_msgs_py.names import CLOCK, reliable_qos
from glider_sim.nodes.common import RECORD_DEPTH, SIM_TIME, NodeConfigError, run_nodes

SKIPPED_BY_DEFAULT = ("/rosout", "/parameter_events")


def number_parameter(node: Node, name: str, default: float, positive: bool = False) -> float:
    """A float parameter that also accepts an integer (`-p rate:=10`); a bad value is a clear
    NodeConfigError (exit 2 from run_nodes)."""
    from rcl_interfaces.msg import ParameterDescriptor
    value = node.declare_parameter(name, float(default),
                                   ParameterDescriptor(dynamic_typing=True)).value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise NodeConfigError(f"{node.get_name()}: parameter '{name}' must be a number, got {value!r}")
    if value < 0 or (positive and value == 0):
        raise NodeConfigError(f"{node.get_name()}: parameter '{name}' must be "
                              f"{'> 0' if positive else '>= 0'}, got {value!r}")
    return float(value)


def _hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/") if part)


class RecorderNode(Node):
    def __init__(self):
        super().__init__("recorder_node", parameter_overrides=SIM_TIME)
        self.declare_parameter("output", "")
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY)
        output = self.get_parameter("output").value
        if not output:
            raise NodeConfigError("recorder_node: parameter 'output' (bag directory) is required")
        try:
            wanted = self.get_parameter("topics").value
        except ParameterUninitializedException:          # not given: record everything
            wanted = []
        self.wanted: Optional[List[str]] = [t for t in (wanted or []) if t] or None
        chunk_period = number_parameter(self, "chunk_period_s", 1.0, positive=True)
        discovery_period = number_parameter(self, "discovery_period_s", 0.5, positive=True)

        self.writer = BagWriter(output, chunk_period_s=chunk_period)
        self.received = 0
        self._latest_clock_ns = 0
        self._stamped: Dict[str, bool] = {}
        self._subs: Dict[str, object] = {}
        self._callbacks: Dict[str, Callable[[bytes], None]] = {}
        self._failed: Dict[str, str] = {}
        self._finished = False
        # the graph is searched on wall time: sim time may be paused or not started yet
        self.get_logger().info(
            f"recording {'all topics' if self.wanted is None else self.wanted} to {output}")
        self._discovery_timer = self.create_timer(
            discovery_period, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.discover()

    # ------------------------------------------------------------------ discovery
    def _selected(self, topic: str) -> bool:
        if self.wanted is not None:
            return topic in self.wanted
        return topic not in SKIPPED_BY_DEFAULT and not _hidden(topic)

    def _qos_for(self, topic: str):
        """reliable_qos(RECORD_DEPTH), relaxed to match what the topic's publishers offer (as rosbag2
        does): best effort if any publisher is best effort, transient local if all are."""
        qos = reliable_qos(RECORD_DEPTH)
        try:
            infos = self.get_publishers_info_by_topic(topic)
        except Exception:                                     # graph query failed: keep default
            return qos, []
        offered = [i.qos_profile for i in infos]
        if offered and any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered):
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        if offered and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered):
            qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
        return qos, offered

    def discover(self) -> None:
        if self._finished:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._failed or not self._selected(topic):
                continue
            type_name = types[0]
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}: recording {type_name}")
            try:
                cls = message_class(type_name)
                qos, offered = self._qos_for(topic)
                self.writer.add_topic(topic, type_name, offered_qos_profiles=offered)
                self._stamped[topic] = starts_with_stamp(type_name)
            except Exception as exc:                          # unknown type: skip, say so once
                self._failed[topic] = str(exc)
                self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}")
                continue
            self._subs[topic] = self.create_subscription(cls, topic, self._callback(topic), qos, raw=True)
            self.get_logger().info(f"recording {topic} [{type_name}]")

    # ------------------------------------------------------------------ data
    def _callback(self, topic: str):
        """The subscription callback of `topic` (the recorder's hot path: ~12 messages per tick).
        A stamped message (/clock, or a Header first) is logged at its own stamp, read from the
        raw CDR, so delivery delays do not shift it; an unstamped one at the current sim time:
        the node's ROS clock, or the latest /clock this node took if that is newer.
        (No MessageInfo argument: rclpy's EventsExecutor, used by run_nodes, fails on those.)"""
        write = self.writer.write
        stamped = self._stamped[topic]
        is_clock = topic == CLOCK
        clock = self.get_clock()

        def on_message(data: bytes) -> None:
            if self._finished:
                return
            if stamped and len(data) >= 12:
                t = stamp_ns(data)
                if is_clock and t > self._latest_clock_ns:
                    self._latest_clock_ns = t
            else:
                t = max(clock.now().nanoseconds, self._latest_clock_ns)
            write(topic, data, t)
            self.received += 1

        self._callbacks[topic] = on_message
        return on_message

    def _drain(self) -> None:
        """Take what the subscriptions already hold (arrived before the signal but not yet
        executed), /clock and the rest merged in publication order."""
        pending = []
        for topic, sub in self._subs.items():
            for _ in range(100_000):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception:
                    break
                if taken is None:
                    break
                data, info = taken
                sent = info.get("source_timestamp", 0) if isinstance(info, dict) else 0
                pending.append((sent, topic != CLOCK, len(pending), topic, data, info))
        for *_key, topic, data, _info in sorted(pending, key=lambda p: p[:3]):
            self._callbacks[topic](data)

    def finish(self) -> None:
        """Record what is already queued, then close the bag (summary, footer, metadata.yaml)."""
        if self._finished:
            return
        try:
            self._drain()
        except Exception as exc:
            self.get_logger().warning(f"could not drain pending messages: {exc}")
        self._finished = True
        self.writer.close()
        counts = self.writer.topic_counts()
        self.get_logger().info(
            f"bag {self.writer.bag_dir} closed: {self.writer.message_count} messages on "
            f"{len(counts)} topics {counts}")


def main(argv=None) -> int:
    return run_nodes([lambda: RecorderNode()], argv)


if __name__ == "__main__":
    sys.exit(main())
