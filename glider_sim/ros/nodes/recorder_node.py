"""recorder_node: records graph topics to a rosbag2-compatible MCAP bag (glider_msgs_py.bag).

Parameters
  output              bag directory to create (required)
  topics              topics to record (string array); empty/unset = every published topic in
                      the graph except /rosout, /parameter_events and hidden topics (a topic is
                      subscribed once it has a writer, with that writer's QoS, as rosbag2 does)
  chunk_period_s      1.0: a chunk is written out once it spans this much sim (log) time,
                      so a SIGKILL loses at most about that much
  discovery_period_s  0.5: how often (wall time) the graph is searched for new topics
  take_period_s       0.02: how often (wall time) the subscriptions are emptied into the bag
  idle_priority       true: as its own process (not composed), take and write under Linux
                      SCHED_IDLE, only on CPU time the lockstep chain leaves free (normal
                      priority while starved of CPU), with the DDS threads at nice 10

Messages are taken serialized (raw CDR, never deserialized) and logged at sim time: stamped messages
(/clock, Header-first types) at their own stamp, others at the last /clock published before them (by
source timestamp; taken before /clock is subscribed, they wait for its history). The subscriptions
sit on a second node, `recorder_node_reader`, that no executor spins, and a timer takes what they
hold in batches: nothing runs per message, so the recorder wakes ~50 times a second instead of
~6000. At idle priority it also never takes a core from the lockstep chain. The subscriptions keep
common.RECORD_DEPTH messages, and so do the graph's publishers, which also wait at exit until the
recorder has them: the recorder may fall behind without losing data.
On every discovery pass it publishes on /recorder/matched (diagnostic_msgs/DiagnosticArray,
latched) how many writers each of its readers has matched on the reader's side: dynamics_node
starts the graph only once they match every writer (a volatile reader drops what a writer sends
before that). After each batch it publishes on /recorder/progress (std_msgs/Header, transient
local) the last /clock it has written: dynamics_node runs at most `recorder_window_ticks` ahead of it (flow
control), so however slow the recorder is, the graph slows down and nothing is lost.
SIGINT/SIGTERM (common.run_nodes) -> `finish()` takes what is already queued and closes the bag.

    python -m glider_sim.ros.nodes.recorder_node --ros-args -p output:=/tmp/run1
"""
from __future__ import annotations

import bisect
import contextlib
import os
import resource
import sys
import threading
import time
from pathlib import Path
from typing import Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import Header

from glider_msgs_py.bag import BagWriter, message_class, stamp_ns, starts_with_stamp
from glider_msgs_py.names import (
    CLOCK,
    RECORDER_MATCHED,
    RECORDER_PROGRESS,
    RECORDER_READER,
    latched_qos,
    reliable_qos,
)
from glider_sim.ros.nodes.common import (
    RECORD_DEPTH,
    SIM_TIME,
    NodeConfigError,
    declare,
    describe_sim_time,
    descriptor,
    run_nodes,
)

SKIPPED_BY_DEFAULT = ("/rosout", "/parameter_events", RECORDER_PROGRESS, RECORDER_MATCHED)
WATCHDOG_THREAD = "priority_watch"
DDS_NICE = 10               # the recorder's DDS threads: behind the chain, never starved for good
CLOCK_HISTORY = 20_000      # recent /clock (source timestamp, sim time) pairs kept for log times


def number_parameter(node: Node, name: str, default: float, description: str,
                     positive: bool = False) -> float:
    """A float parameter that also accepts an integer (`-p rate:=10`); a bad value is a clear
    NodeConfigError (exit 2 from run_nodes)."""
    value = node.declare_parameter(name, float(default), descriptor(
        f"{description} ({'> 0' if positive else '>= 0'})", float(default), dynamic_typing=True)).value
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
        describe_sim_time(self)
        self.declare_parameter("output", "", descriptor("bag directory to create (required)", ""))
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description="topics to record; unset or empty: every topic but /rosout, /parameter_events, "
                        "the recorder's own and hidden ones", type=Parameter.Type.STRING_ARRAY.value))
        output = self.get_parameter("output").value
        if not output:
            raise NodeConfigError("recorder_node: parameter 'output' (bag directory) is required")
        try:
            wanted = self.get_parameter("topics").value
        except ParameterUninitializedException:          # not given: record everything
            wanted = []
        self.wanted: Optional[List[str]] = [t for t in (wanted or []) if t] or None
        chunk_period = number_parameter(self, "chunk_period_s", 1.0, "sim time [s] a chunk spans before "
                                        "it is written out (what a SIGKILL may lose)", positive=True)
        discovery_period = number_parameter(self, "discovery_period_s", 0.5, "wall time [s] between "
                                            "searches of the graph for new topics", positive=True)
        take_period = number_parameter(self, "take_period_s", 0.02, "wall time [s] between batches "
                                       "taken from the subscriptions", positive=True)
        self.idle_priority = declare(self, "idle_priority", True, "true: take and write under "
                                     "SCHED_IDLE while the machine has CPU to spare (own process only)")

        self.writer = BagWriter(output, chunk_period_s=chunk_period)
        self._progress_pub = self.create_publisher(Header, RECORDER_PROGRESS, latched_qos())
        self._matched_pub = self.create_publisher(DiagnosticArray, RECORDER_MATCHED, latched_qos())
        self._matched: Dict[str, int] = {}           # topic -> writers its reader has matched
        self._progress = None                        # sim time [ns] of the last progress sent
        self.last_take: Optional[float] = None       # wall time of the last batch (priority watchdog)
        self._clock_sent: List[int] = []             # source timestamps (wall ns) of recent /clock
        self._clock_sim: List[int] = []              # ... and the sim times they carried
        self._last_clock_sent = -1                   # source timestamp of the newest /clock taken
        self._unstamped: List[tuple] = []            # (sent, topic, data) waiting for a later /clock
        self._stamped: Dict[str, bool] = {}
        self._subs: Dict[str, object] = {}           # topic -> subscription, /clock last
        self._failed: Dict[str, str] = {}
        self._finished = False
        self._reader = Node(RECORDER_READER, context=self.context, start_parameter_services=False)
        # wall-time timers: sim time may be paused or not started yet
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.get_logger().info(
            f"recording {'all topics' if self.wanted is None else self.wanted} to {output}")
        self._discovery_timer = self.create_timer(discovery_period, self.discover, clock=steady)
        self._take_timer = self.create_timer(take_period, self.take_all, clock=steady)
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
        if any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered):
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
            qos, offered = self._qos_for(topic)
            if not offered:
                # only subscribers so far (every node's own /clock): a reader made now would be volatile
                # and miss what a transient-local writer sends before the two match; wait for a writer
                continue
            type_name = types[0]
            if len(types) > 1:
                self.get_logger().warning(f"{topic} has several types {types}: recording {type_name}")
            try:
                cls = message_class(type_name)
                self.writer.add_topic(topic, type_name, offered_qos_profiles=offered)
                self._stamped[topic] = starts_with_stamp(type_name)
            except Exception as exc:                          # unknown type: skip, say so once
                self._failed[topic] = str(exc)
                self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}")
                continue
            # never called: the reader is not spun, take_all() takes its messages
            self._subs[topic] = self._reader.create_subscription(cls, topic, _never_called, qos, raw=True)
            if CLOCK in self._subs:                  # keep /clock last (see take_all)
                self._subs[CLOCK] = self._subs.pop(CLOCK)
            self.get_logger().info(f"recording {topic} [{type_name}]")
        self._publish_matched()

    def _publish_matched(self) -> None:
        """How many writers each reader has matched, on the reader's side (a writer that has matched
        the reader may not be matched by it yet): published on change."""
        matched = {topic: sub.get_publisher_count() for topic, sub in self._subs.items()}
        if matched != self._matched:
            self._matched = matched
            values = [KeyValue(key=topic, value=str(n)) for topic, n in matched.items()]
            self._matched_pub.publish(DiagnosticArray(status=[DiagnosticStatus(
                name=self.get_name(), message="writers matched per recorded topic", values=values)]))

    # ------------------------------------------------------------------ data
    def take_all(self, final: bool = False) -> int:
        """Take every message the subscriptions hold and log them at sim time, in order. Stamped
        messages carry their time. An unstamped one is logged at the last /clock published before
        it (by source timestamp); DDS delivers one writer's messages in order, so that /clock is
        known once a /clock published after the message has arrived: until then (or the end,
        `final`) the message waits. Returns the number of messages taken."""
        if self._finished:
            return 0
        batch = []
        for topic, sub in self._subs.items():
            is_clock = topic == CLOCK
            for data, info in take_raw(sub):
                batch.append((info["source_timestamp"], not is_clock, len(batch), topic, data))
        batch.sort()
        out = []
        clocked = self._clock_known()
        for sent, not_clock, _, topic, data in batch:
            if self._stamped[topic] and len(data) >= 12:
                t = stamp_ns(data)
                if not not_clock:
                    self._last_clock_sent = max(self._last_clock_sent, sent)
                    if not self._clock_sim or t > self._clock_sim[-1]:
                        self._clock_sent.append(sent)
                        self._clock_sim.append(t)
                out.append((t, topic, data))
            elif clocked:
                self._unstamped.append((sent, topic, data))
            else:                                     # no /clock recorded: the node's own sim time
                out.append((self.get_clock().now().nanoseconds, topic, data))
        waiting = []
        for sent, topic, data in self._unstamped:
            if final or sent < self._last_clock_sent:
                out.append((self._sim_time_at(sent), topic, data))
            else:
                waiting.append((sent, topic, data))
        self._unstamped = waiting
        out.sort(key=lambda m: m[0])                  # stable: publication order within a time
        write = self.writer.write
        for t, topic, data in out:
            write(topic, data, t)
        if len(self._clock_sent) > CLOCK_HISTORY:
            del self._clock_sent[:CLOCK_HISTORY // 2], self._clock_sim[:CLOCK_HISTORY // 2]
        self._publish_progress(clocked)
        self.last_take = time.monotonic()
        return len(batch)

    def _clock_known(self) -> bool:
        """Are unstamped messages timed by the recorded /clock? Also while a /clock writer is offered
        that discovery has not subscribed to yet (writers appear between discovery passes): they wait
        for its history rather than take the node's clock."""
        if CLOCK in self._subs:
            return True
        return self._selected(CLOCK) and CLOCK not in self._failed and self.count_publishers(CLOCK) > 0

    def _publish_progress(self, clocked: bool) -> None:
        """The last /clock written (or, when /clock is not recorded, the node's sim time)."""
        if clocked:
            t = self._clock_sim[-1] if self._clock_sim else None
        else:
            t = self.get_clock().now().nanoseconds
        if t is not None and t != self._progress:
            self._progress = t
            sec, nanosec = divmod(t, 1_000_000_000)
            msg = Header(frame_id=self.get_name())
            msg.stamp.sec, msg.stamp.nanosec = sec, nanosec
            self._progress_pub.publish(msg)

    def _sim_time_at(self, sent_ns: int) -> int:
        """Sim time when a message was published: the last /clock sent before it, or the node's
        clock when no /clock is recorded."""
        k = bisect.bisect_right(self._clock_sent, sent_ns) - 1
        if k >= 0:
            return self._clock_sim[k]
        return self._clock_sim[0] if self._clock_sim else self.get_clock().now().nanoseconds

    def finish(self) -> None:
        """Record what is already queued, then close the bag (summary, footer, metadata.yaml)."""
        if self._finished:
            return
        try:
            self.take_all(final=True)
        except Exception as exc:
            self.get_logger().warning(f"could not take the pending messages: {exc}")
        self._finished = True
        self.writer.close()
        counts = self.writer.topic_counts()
        self.get_logger().info(
            f"bag {self.writer.bag_dir} closed: {self.writer.message_count} messages on "
            f"{len(counts)} topics {counts}")

    def destroy_node(self) -> None:
        self._reader.destroy_node()
        super().destroy_node()


def take_raw(sub):
    """Every message `sub` (made with raw=True) holds, as (serialized bytes, message info dict with
    'source_timestamp' [ns]), taken without running a callback.

    rclpy's public API delivers messages only through an executor's callbacks, one call per message;
    recording takes them in batches from a node no executor spins, so this calls the take that
    rclpy's own executor and rclpy.wait_for_message make: `Subscription.handle.take_message(msg_type,
    raw)`. It is not a documented API: test_ros_idioms checks that it still takes a raw message and
    its source timestamp, and fails if rclpy changes it."""
    with sub.handle:
        while True:
            taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                return
            yield taken


def _never_called(_data) -> None:
    """The reader node's subscriptions need a callback; no executor ever runs it."""


def may_leave_idle() -> bool:
    """Linux lets a thread return from SCHED_IDLE to normal priority only with CAP_SYS_NICE
    (root) or an RLIMIT_NICE that allows nice 0 (sched(7))."""
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_NICE)[0] >= 20


class IdlePriority:
    """The thread that takes and writes the messages (the executor's, the main thread) runs under
    SCHED_IDLE while the machine has CPU to spare, so recording never takes a core from the lockstep
    chain; at normal priority while starved (no batch taken for `starved_s`: other work holds every
    core), and idle again after `calm_s` of regular batches. Under flow control a recorder starved
    for good would stall the graph: where it could not come back from SCHED_IDLE it stays at
    DDS_NICE. The DDS threads run at DDS_NICE, never idle: starved of CPU for long they could miss
    the protocol's own deadlines (heartbeats, the participant lease) and lose a writer."""

    def __init__(self, node: RecorderNode, starved_s: float = 0.5, calm_s: float = 10.0):
        self.node, self.starved_s, self.calm_s = node, starved_s, calm_s
        self.idle = False
        self.boosts = 0
        self.calm_since = time.monotonic()
        self.main = threading.main_thread().native_id
        self._thread = threading.Thread(target=self._watch, name="priority_watchdog", daemon=True)
        self._thread.start()

    def _nice(self) -> None:
        """Every thread but the watchdog (and the main one, when it may go idle) at DDS_NICE and
        normal policy: threads the main thread starts while idle inherit SCHED_IDLE (re-applied
        on every watchdog pass)."""
        leave_idle = may_leave_idle()
        for tid in map(int, os.listdir("/proc/self/task")):
            if tid != self._thread.native_id and (tid != self.main or not leave_idle):
                with contextlib.suppress(ProcessLookupError):
                    if leave_idle and os.sched_getscheduler(tid) == os.SCHED_IDLE:
                        os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                    if os.getpriority(os.PRIO_PROCESS, tid) != DDS_NICE:
                        os.setpriority(os.PRIO_PROCESS, tid, DDS_NICE)

    def _set(self, idle: bool) -> None:
        os.sched_setscheduler(self.main, os.SCHED_IDLE if idle else os.SCHED_OTHER, os.sched_param(0))
        self.idle = idle

    def _watch(self) -> None:
        try:                                              # named for `top -H` and the tests
            Path(f"/proc/self/task/{threading.get_native_id()}/comm").write_text(WATCHDOG_THREAD)
        except OSError:
            pass
        try:
            self._nice()
            if not may_leave_idle():
                self.node.get_logger().info(f"recording at nice {DDS_NICE}: this user may not return a "
                                            "thread from SCHED_IDLE (no CAP_SYS_NICE, RLIMIT_NICE < 20)")
                return
            self._set(idle=True)
        except (AttributeError, OSError) as exc:          # not Linux, or not allowed here
            self.node.get_logger().warning(f"recording at normal priority: {exc}")
            return
        while True:
            time.sleep(0.5)
            self._nice()
            now = time.monotonic()
            last = self.node.last_take
            if last is not None and now - last > self.starved_s:
                self.calm_since = now
                if self.idle:
                    self._set(idle=False)
                    self.boosts += 1
                    self.node.get_logger().info("starved of CPU: recording at normal priority")
            elif not self.idle and now - self.calm_since > self.calm_s:
                self._set(idle=True)
                self.node.get_logger().info("CPU to spare again: recording at idle priority")


def main(argv=None) -> int:
    def standalone_recorder() -> RecorderNode:
        node = RecorderNode()
        if node.idle_priority:
            node.priority = IdlePriority(node)
        return node
    return run_nodes([standalone_recorder], argv)


if __name__ == "__main__":
    sys.exit(main())
