"""The lockstep protocol of the node graph, without ROS: dynamics_node feeds it events and performs
the actions it returns. One tick per engine step:

  1. publish the sensors and the status at t_k (`Tick`); every lockstep controller sends its
     commands and then acknowledges t_k;
  2. publish /clock = t_k+1 (`Clock`); every actuator node steps its emulator to t_k+1 and reports
     its position stamped t_k+1;
  3. integrate [t_k, t_k+1] with those positions (`Integrate`), and repeat.

Flow control: a recorder in the graph reports the last /clock it has written; no /clock goes out
more than `window_ticks` ticks ahead of it, so the recorder never falls behind by more than the
graph's message history holds (a slow recorder slows the graph instead of losing data). Without
a recorder nothing waits. An actuator whose node never appears runs on the engine's own
emulator (`UseInternal`), so dynamics_node alone still simulates.

`lockstep_gaps` checks a recorded bag tick by tick, `volatile_writers` the durability its writers offered.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from glider_msgs_py import names
from glider_msgs_py.bag import qos_list, read_bag, read_metadata, stamp_ns

# History depth of the graph's per-tick publishers and of the recorder's subscriptions. Reliable
# keep-last only repairs losses within the history; flow control keeps /clock at most
# RECORDER_WINDOW_TICKS ahead of what the recorder has written, inside it: a publisher sends at most
# MESSAGES_PER_TICK messages a tick (dynamics_node's report of the five actuators it may run), so the
# recorder never falls out of the history however slow it is.
RECORD_DEPTH = 2_000
MESSAGES_PER_TICK = 8
RECORDER_WINDOW_TICKS = 200
MAX_WINDOW_TICKS = RECORD_DEPTH // MESSAGES_PER_TICK
ACK_TIMEOUT_S = 30.0          # at exit, how long a node waits for its readers to take what it sent
EPS_S = 1e-6
REPORT_EVERY_S = 5.0          # wall time between "still waiting for ..." messages
START_CLOCK_PERIOD_S = 0.02   # wall time between the repeated /clock = 0 of the start


def node_of(actuator: str) -> str:
    """The node that runs an actuator: 'pump' -> 'pump_node', 'glider1/pump' -> 'glider1/pump_node'."""
    return f"{actuator}_node"


def run_hint(actuator: str) -> str:
    """How to start an actuator's node: `ros2 run glider_sim pump_node [--ros-args -r __ns:=/glider1]`
    (no remap in the nodes' default namespace, /glider)."""
    namespace, _, name = actuator.rpartition("/")
    namespace = "/" + namespace.strip("/")
    remap = f" --ros-args -r __ns:={namespace}" if namespace not in ("/", names.NAMESPACE) else ""
    return f"`ros2 run glider_sim {name}_node{remap}`"


@dataclass(frozen=True)
class Clock:
    """Publish /clock = t (then step the internal actuators to t and report them)."""
    t: float


@dataclass(frozen=True)
class Tick:
    """Publish the sensors and the status of sim time t."""
    t: float


@dataclass(frozen=True)
class Integrate:
    """Integrate the engine up to sim time t with the reported actuator positions."""
    t: float


@dataclass(frozen=True)
class UseInternal:
    """Run these actuators on the engine's own emulators from now on."""
    actuators: frozenset


@dataclass(frozen=True)
class Log:
    level: str                # "info" or "warning"
    text: str


@dataclass(frozen=True)
class Done:
    """The run reached its duration."""


class Lockstep:
    """Events in (`reported`, `acked`, `recorder_progress`, `graph`), actions out (`advance`).

    `actuators` are the actuators' names ('pump'; in a fleet 'glider1/pump', run by node
    'glider1/pump_node', the fully qualified name without its leading slash); `controllers` the
    nodes that must acknowledge every tick. A controller that leaves the graph (its mission is
    over) is no longer waited for. `actuator_wait_s` > 0: actuators whose node is not in the graph
    after that long (wall time) run internally; 0 waits for their nodes for ever. `max_wait_s`: a
    node that is in the protocol but silent that long is logged and the graph goes on with its last
    values. The first tick waits until every controller listens (`graph(listening=...)`: its
    subscriptions matched, so it cannot miss the state at t = 0), except one still absent from the
    graph after `actuator_wait_s`, which is waited for only once it joins. Times passed as `now`
    are wall seconds (time.monotonic())."""

    def __init__(self, dt: float, actuators, controllers=(), *, max_wait_s: float = 5.0,
                 real_time_factor: float = 0.0, duration_s: float = math.inf,
                 window_ticks: int = 200, internal_actuators: bool = False,
                 actuator_wait_s: float = 10.0, wait_for_recorder: bool = False, now: float = 0.0):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        if window_ticks < 1:
            raise ValueError(f"recorder window must be at least 1 tick, got {window_ticks!r}")
        self.dt = dt
        self.actuators = frozenset(actuators)
        self.controllers = frozenset(controllers)
        self.max_wait_s = max_wait_s
        self.rtf = real_time_factor
        self.duration_s = duration_s
        self.window_ticks = int(window_ticks)
        self.actuator_wait_s = actuator_wait_s
        self.wait_for_recorder = wait_for_recorder
        self.internal: frozenset = frozenset()
        self._pending_internal = frozenset(self.actuators) if internal_actuators else frozenset()
        self.phase = "start"                 # start -> acks -> joints -> acks ...
        self.t = 0.0                         # sim time the engine is at
        self.clock_t = 0.0                   # the last /clock published
        self.reported: dict[str, float] = {}
        self.acked: dict[str, float] = {}
        self.nodes_in_graph: set[str] = set()
        self.controllers_seen: set[str] = set()
        self.listening: frozenset = frozenset()     # controllers whose subscriptions have matched
        self.absent: frozenset = frozenset()        # controllers not in the graph at the start
        self.recorder_present = False
        self.recorder_ready = False
        self.progress = -math.inf            # last /clock the recorder has written
        self.start_wall = now
        self.wait_since = now
        self.next_wall = now
        self.next_report = now
        self.next_start_clock = now
        self.ticks = 0
        self.done = False
        self.left: frozenset = frozenset()

    # ---- events ------------------------------------------------------------------------
    def reported_at(self, actuator: str, t: float) -> None:
        """An actuator node published its position stamped t."""
        if actuator in self.actuators and actuator not in self.internal:
            self.reported[actuator] = t

    def acked_at(self, node: str, t: float) -> None:
        self.acked[node] = t

    def recorder_progress(self, t: float) -> None:
        self.progress = max(self.progress, t)

    def graph(self, nodes: set[str], recorder_present: bool, recorder_ready: bool,
              listening=None) -> None:
        """What the graph holds now: node names, whether a recorder subscribes (to everything it
        must record), and the controllers that listen (default: every one in the graph)."""
        self.nodes_in_graph = set(nodes)
        self.listening = frozenset(self.controllers & self.nodes_in_graph if listening is None
                                   else listening)
        self.recorder_present = recorder_present
        self.recorder_ready = recorder_ready
        self.controllers_seen |= self.controllers & self.nodes_in_graph
        self.left = frozenset(c for c in self.controllers_seen if c not in self.nodes_in_graph)

    @property
    def waited_controllers(self) -> frozenset:
        """The controllers acknowledging ticks: all but those that have left the graph, or were
        absent at the start and have not joined since."""
        return self.controllers - self.left - (self.absent - self.nodes_in_graph)

    # ---- what the tick waits for ------------------------------------------------------------
    @property
    def external(self) -> frozenset:
        return self.actuators - self.internal

    def _missing(self, seen: dict, who, t: float) -> list[str]:
        return sorted(n for n in who if abs(seen.get(n, -1.0) - t) > EPS_S)

    def _recorder_behind(self) -> bool:
        """Flow control: the next /clock would be more than the window ahead of the recorder."""
        ahead = self.t + self.dt - self.progress
        return self.recorder_present and ahead > self.window_ticks * self.dt + EPS_S

    def waiting_for(self) -> str:
        """What the protocol waits for now, in words ('' when nothing)."""
        if self.phase == "start":
            parts = []
            missing = self._missing(self.reported, self.external, 0.0)
            if missing:
                parts.append("actuator nodes " + ", ".join(node_of(a) for a in missing))
            deaf = sorted(self.waited_controllers - self.listening)
            if deaf:
                parts.append("controllers " + ", ".join(deaf))
            if self.wait_for_recorder and not self.recorder_ready:
                parts.append("the recorder (wait_for_recorder is true)")
            return " and ".join(parts)
        if self.phase == "acks":
            late = self._missing(self.acked, self.waited_controllers, self.t)
            if late:
                return "tick acknowledgements from " + ", ".join(late)
            if self._recorder_behind():
                return (f"the recorder: it has written up to t = {self.progress:.0f} s, "
                        f"{self.window_ticks} ticks behind")
            return ""
        missing = self._missing(self.reported, self.external, self.clock_t)
        return ("positions from " + ", ".join(node_of(a) for a in missing)) if missing else ""

    # ---- actions ------------------------------------------------------------------------
    def advance(self, now: float, max_ticks: int = 1) -> list:
        """Everything that can happen now, in order, for at most `max_ticks` integrated ticks (the
        caller performs them, then calls again while nothing needs waiting for)."""
        out: list = []
        if self.done:
            return out
        if self.phase == "start":
            self._start(now, out)
        ticks = 0
        while not self.done and self.phase != "start" and ticks < max_ticks:
            before = (self.phase, self.t, self.clock_t)
            if self.phase == "acks":
                self._after_acks(now, out)
            if self.phase == "joints" and not self._missing(self.reported, self.external, self.clock_t):
                self.t = self.clock_t
                self.ticks += 1
                ticks += 1
                self.phase = "acks"
                self.wait_since = now
                out += [Integrate(self.t), Tick(self.t)]
            if (self.phase, self.t, self.clock_t) == before:
                break                                    # blocked: wait for an event or a poll
        self._timeouts(now, out)
        return out

    def _start(self, now: float, out: list) -> None:
        if self._pending_internal:
            self._use_internal(self._pending_internal, out, "internal_actuators is true")
            self._pending_internal = frozenset()
        if self.actuator_wait_s > 0 and now - self.start_wall >= self.actuator_wait_s:
            absent = frozenset(a for a in self._missing(self.reported, self.external, 0.0)
                               if node_of(a) not in self.nodes_in_graph)
            if absent:
                self._use_internal(absent, out, f"no node answered within {self.actuator_wait_s:.0f} s")
            gone = self.waited_controllers - self.nodes_in_graph
            if gone:
                self.absent |= gone
                out.append(Log("warning", f"going on without {', '.join(sorted(gone))}: not in the graph "
                                          f"after {self.actuator_wait_s:.0f} s (waited for once it joins)"))
        waiting = self.waiting_for()
        if not waiting:
            self.phase = "acks"
            self.wait_since = now
            out.append(Tick(0.0))
            return
        if now >= self.next_start_clock:              # repeated until every actuator node answered
            self.next_start_clock = now + START_CLOCK_PERIOD_S
            out.append(Clock(0.0))
        if now >= self.next_report:
            self.next_report = now + REPORT_EVERY_S
            hint = ""
            if "actuator nodes" in waiting:
                missing = self._missing(self.reported, self.external, 0.0)
                hint = ("; start them with " + ", ".join(run_hint(a) for a in missing)
                        + " (same --params-file), or run them inside this node with "
                        "`-p internal_actuators:=true`")
                if self.actuator_wait_s > 0:
                    hint += f" (automatic after {self.actuator_wait_s:.0f} s if they are not in the graph)"
            elif "controllers" in waiting:
                hint = "; start them with the same --params-file, or leave them out of lockstep_controllers"
            elif "recorder" in waiting:
                hint = ("; start recorder_node, or set `-p wait_for_recorder:=false`")
            out.append(Log("info", f"waiting for {waiting}{hint}"))

    def _use_internal(self, actuators: frozenset, out: list, why: str) -> None:
        self.internal = self.internal | actuators
        for a in actuators:
            self.reported.pop(a, None)
        out.append(UseInternal(frozenset(actuators)))
        out.append(Log("warning", f"running {', '.join(sorted(actuators))} on the engine's own "
                                  f"emulators ({why})"))

    def _after_acks(self, now: float, out: list) -> None:
        if self._missing(self.acked, self.waited_controllers, self.t):
            return
        if self.t >= self.duration_s - 1e-9:
            self.done = True
            out.append(Done())
            return
        if self._recorder_behind():
            return
        if self.rtf > 0 and now < self.next_wall:
            return                                    # a poll resumes when it is time
        self.next_wall = max(now, self.next_wall) + self.dt / self.rtf if self.rtf > 0 else now
        self.clock_t = self.t + self.dt
        self.phase = "joints"
        self.wait_since = now
        out.append(Clock(self.clock_t))

    def _timeouts(self, now: float, out: list) -> None:
        """A controller or actuator node silent for max_wait_s: log it and go on without it. A
        lagging recorder is waited for (it makes progress); one that left the graph is not."""
        if self.phase not in ("acks", "joints") or self.done:
            return
        waited = now - self.wait_since
        if self.phase == "acks" and self._recorder_behind() \
                and not self._missing(self.acked, self.waited_controllers, self.t):
            if now >= self.next_report and waited > self.max_wait_s:
                self.next_report = now + REPORT_EVERY_S
                out.append(Log("info", f"waiting {waited:.0f} s for {self.waiting_for()}"))
            return
        if waited <= self.max_wait_s:
            return
        if self.phase == "acks":
            seen, who, t = self.acked, self.waited_controllers, self.t
        else:
            seen, who, t = self.reported, self.external, self.clock_t
        late = self._missing(seen, who, t)
        if late:
            out.append(Log("warning", f"no answer from {late} for {waited:.1f} s at t = {t:.0f} s: "
                                      "going on with their last values"))
            for name in late:
                seen[name] = t
            self.wait_since = now
            out += self.advance(now)


# ------------------------------------------------------------------------------------------ bags

PER_TICK_STAMPED = (names.CLOCK, names.ODOM, names.IMU, names.PRESSURE, names.ALTIMETER,
                    names.STATUS, names.TICK_ACK, names.ACTUATORS)
PER_TICK_UNSTAMPED = (names.DEPTH,)            # std_msgs/Float64: checked by its log time


def lockstep_gaps(bag: str | Path, actuators: int, dt_s: float = 1.0,
                  namespace: str = names.NAMESPACE) -> dict[str, dict]:
    """Is a recorded graph bag complete for the vehicle in `namespace`? Per topic with a fault: how
    many ticks from 0 to its last acknowledged tick it lacks or holds too often (more than
    `actuators` joint states on its actuators topic), and the first such tick [s]. {} for a complete
    bag. Reads the raw CDR stamps: no rclpy, quick on long bags."""
    stamped = [names.full_name(t, namespace) for t in PER_TICK_STAMPED]
    unstamped = [names.full_name(t, namespace) for t in PER_TICK_UNSTAMPED]
    ack = names.full_name(names.TICK_ACK, namespace)
    joints = names.full_name(names.ACTUATORS, namespace)
    seen = {topic: Counter() for topic in stamped + unstamped}
    for topic, _type, log_ns, data in read_bag(bag):
        if topic in seen:
            seen[topic][log_ns if topic in unstamped else stamp_ns(data)] += 1
    if not seen[ack]:
        return {ack: {"missing": "all", "duplicated": 0, "first_s": 0.0}}
    dt_ns = int(round(dt_s * 1e9))
    ticks = range(0, max(seen[ack]) + 1, dt_ns)
    repeats = {names.CLOCK, joints}                   # t = 0 repeats until every actuator answered
    gaps = {}
    for topic, counts in seen.items():
        per_tick = actuators if topic == joints else 1
        missing = [t for t in ticks if counts.get(t, 0) < per_tick]
        duplicated = [t for t in ticks if counts.get(t, 0) > per_tick and not (t == 0 and topic in repeats)]
        if missing or duplicated:
            gaps[topic] = {"missing": len(missing), "duplicated": len(duplicated),
                           "first_s": min(missing + duplicated) / 1e9}
    return gaps


def volatile_writers(bag: str | Path) -> dict[str, list[str]]:
    """Topics of a recorded bag with a writer that offered volatile durability (or with no offered
    QoS recorded, listed with []): what such a writer sent before the recorder's reader matched it
    is lost, so only names.VOLATILE_TOPICS, which the graph starts on once the recorder has matched
    them (names.RECORDER_MATCHED), should be listed."""
    out = {}
    for entry in read_metadata(bag)["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        durabilities = [str(q.get("durability")) for q in qos_list(meta.get("offered_qos_profiles"))]
        if not durabilities or any(d != "transient_local" for d in durabilities):
            out[meta["name"]] = durabilities
    return out
