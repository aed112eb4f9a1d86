"""bag_player: replays a bag written by recorder_node / glider_msgs_py.bag.BagWriter.

Parameters
  bag            bag directory or .mcap file (required); a file cut short by a kill plays up to
                 its last complete chunk
  rate           1.0: playback speed; recorded log-time spacing / rate on the wall clock
                 (0 = as fast as possible; each publisher's reliable history holds the whole bag)
  publish_clock  true: publish /clock (rosgraph_msgs/Clock) with each recorded log time before
                 the messages stamped with it, unless the bag holds /clock itself, which is then
                 replayed as recorded
  wait_for_subscribers_s  2.0: before starting, wait (wall time) until every topic has a
                 subscriber or this long, whichever comes first

Every publisher uses names.reliable_qos() and publishes the recorded serialized bytes as they are.
The node sets `done` once everything is published and acknowledged (or 10 s passed).

    python -m glider_sim.ros.nodes.bag_player --ros-args -p bag:=/tmp/run1 -p rate:=10.0
"""
from __future__ import annotations

import sys
import time
from typing import Dict, List

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from glider_msgs_py.bag import message_class, read_bag
from glider_msgs_py.names import CLOCK, reliable_qos
from glider_sim.ros.nodes.common import NodeConfigError, describe_sim_time, descriptor, run_nodes
from glider_sim.ros.nodes.recorder_node import number_parameter

BATCH = 50                 # messages per tick before yielding / waiting for acknowledgements
TICK_S = 0.002


class BagPlayer(Node):
    def __init__(self):
        super().__init__("bag_player")
        describe_sim_time(self)
        self.declare_parameter("bag", "", descriptor("bag directory or .mcap file to play (required)", ""))
        self.declare_parameter("publish_clock", True, descriptor(
            "true: publish /clock with each recorded log time, unless the bag holds /clock", True))
        path = self.get_parameter("bag").value
        if not path:
            raise NodeConfigError("bag_player: parameter 'bag' (bag directory or .mcap) is required")
        self.rate = number_parameter(self, "rate", 1.0, "playback speed; 0: as fast as possible")
        self.wait_s = number_parameter(self, "wait_for_subscribers_s", 2.0, "wall time [s] to wait for "
                                       "a subscriber on every topic before playing")
        self.done = False
        self.published = 0

        try:
            messages = read_bag(path)
        except (OSError, ValueError) as exc:                  # no such bag, unreadable metadata
            raise NodeConfigError(f"bag_player: cannot read bag {path!r}: {exc}") from None
        self._pubs: Dict[str, object] = {}
        types: Dict[str, str] = {}
        counts: Dict[str, int] = {}
        for topic, type_name, _t, _d in messages:
            types.setdefault(topic, type_name)
            counts[topic] = counts.get(topic, 0) + 1
        for topic, type_name in types.items():
            try:                                          # history as deep as the bag: nothing overwritten
                self._pubs[topic] = self.create_publisher(message_class(type_name), topic,
                                                          reliable_qos(depth=max(100, counts[topic])))
            except Exception as exc:
                self.get_logger().error(f"not replaying {topic} ({type_name}): {exc}")
        self.messages = [m for m in messages if m[0] in self._pubs]
        self.synthetic_clock = bool(self.get_parameter("publish_clock").value) and CLOCK not in types
        self._clock_pub = (self.create_publisher(ClockMsg, CLOCK, reliable_qos())
                           if self.synthetic_clock else None)
        self._last_clock = None
        self._index = 0
        self._started_at = time.monotonic()
        self._t0_wall = None                              # set when playback starts
        self._t0_log = self.messages[0][2] if self.messages else 0
        self.get_logger().info(
            f"playing {len(self.messages)} messages on {sorted(self._pubs)} from {path} "
            f"at rate {self.rate or 'max'}{' with /clock' if self.synthetic_clock else ''}")
        self._timer = self.create_timer(TICK_S, self._tick,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _all_publishers(self) -> List[object]:
        pubs = list(self._pubs.values())
        if self._clock_pub is not None:
            pubs.append(self._clock_pub)
        return pubs

    def _publish_clock(self, stamp_ns: int) -> None:
        if self._clock_pub is None or stamp_ns == self._last_clock:
            return
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self._clock_pub.publish(msg)
        self._last_clock = stamp_ns

    def _wait_acked(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        ok = True
        for pub in self._all_publishers():
            left = max(0.0, deadline - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok

    def _tick(self) -> None:
        if self.done:
            return
        now = time.monotonic()
        if self._t0_wall is None:                         # waiting for subscribers
            ready = all(p.get_subscription_count() > 0 for p in self._all_publishers())
            if not ready and now - self._started_at < self.wait_s:
                return
            self._t0_wall = now
        sent = 0
        while self._index < len(self.messages) and sent < BATCH:
            topic, _type, log_ns, data = self.messages[self._index]
            if self.rate > 0:
                due = self._t0_wall + (log_ns - self._t0_log) / 1e9 / self.rate
                if due > time.monotonic():
                    break
            self._publish_clock(log_ns)
            self._pubs[topic].publish(data)
            self._index += 1
            sent += 1
            self.published += 1
        if self._index >= len(self.messages):
            acked = self._wait_acked(10.0)
            self.get_logger().info(f"played {self.published} messages"
                                   f"{'' if acked else ' (not all acknowledged)'}")
            self.done = True


def main(argv=None) -> int:
    return run_nodes([lambda: BagPlayer()], argv)


if __name__ == "__main__":
    sys.exit(main())
