"""dynamics_node: owns simulation time, integrates the engine, publishes the vehicles' sensors.

It translates between the graph and the ROS-free lockstep protocol (glider_sim.ros.lockstep): the
protocol decides when to publish /clock and the tick's sensors and when to integrate; this node
publishes, subscribes and queries the graph. Alone (`ros2 run glider_sim dynamics_node`) it says
which nodes it waits for, and after `actuator_wait_s` runs the actuators whose nodes are absent
on the engine's own emulators (at once with `internal_actuators:=true`).

One vehicle (the `scenario` parameter) has its topics in the node's namespace: /glider unless
`-r __ns:=/glider2` moves it. A fleet (`fleet: [glider1, glider2]` with `fleet_scenarios`) shares this
node's one /clock: each vehicle has its topics, its actuator nodes and its controller in a namespace
of its own, relative to this node's (started with `-r __ns:=/`: /glider1/...).
`real_time_factor` > 0 paces ticks against the wall clock; 0 runs as fast as the graph answers.
"""
from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as Clock_
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState, NavSatFix, Range
from std_msgs.msg import Float64, Header

from glider_msgs_py import names
from glider_sim.engine.scenario import antenna_out, load_scenario
from glider_sim.engine.simulator import Simulator
from glider_sim.ros import convert, lockstep
from glider_sim.ros.nodes.common import (
    RECORD_DEPTH,
    RECORDER_WINDOW_TICKS,
    ROS_ARGV,
    SIM_TIME,
    ActuatorReporter,
    declare,
    describe_sim_time,
    params_file_list,
    run_nodes,
    scenario_parameter,
)
from glider_sim.ros.resources import find_scenario

SENSOR_TOPICS = ((names.ODOM, Odometry), (names.PRESSURE, FluidPressure), (names.DEPTH, Float64),
                 (names.IMU, Imu), (names.ALTIMETER, Range), (names.GPS_FIX, NavSatFix),
                 (names.STATUS, DiagnosticArray))
RECORDED_TOPICS = tuple(t for t, _ in SENSOR_TOPICS) + (names.ACTUATORS, names.POWER)
RECORD_ONLY_CANDIDATES = (names.ODOM, names.IMU, names.ALTIMETER, names.GPS_FIX)
GRAPH_CHECK_S = 2.0           # wall time between graph queries once running
BATCH_S = 0.003               # wall time of ticks run in one callback when nothing is waited for


class SimulatedVehicle:
    """One vehicle of the graph: its engine, the topics of its namespace, its actuators' positions."""

    def __init__(self, node: Node, vehicle: str, scenario):
        self.node, self.vehicle = node, vehicle
        self.ns = names.full_name(vehicle, node.get_namespace()) if vehicle else node.get_namespace()
        self.prefix = self.ns.strip("/") + "/" if self.ns != "/" else ""
        self.sim = Simulator(scenario.vehicle, scenario.environment, seed=scenario.seed)
        init = dict(scenario.initial)
        self.sim.reset(actuators=init.pop("actuators", {}), **init)
        self.actual = {name: act.actual for name, act in self.sim.actuators.items()}
        self.sim.set_external_actuators(self.actual)
        self.pub = {self.topic(t): node.create_publisher(cls, self.topic(t), node.sensor_qos)
                    for t, cls in SENSOR_TOPICS}
        self.reporters: dict[str, ActuatorReporter] = {}     # actuators run in the node
        self.record_only: set[str] = set()
        self.later: list = []                         # record-only messages, sent after /clock
        qos = names.reliable_qos()
        node.create_subscription(JointState, self.topic(names.ACTUATORS), self._on_joints, qos)
        node.create_subscription(Float64, self.topic(names.DROP_WEIGHT), self._on_drop_weight, qos)
        node.create_subscription(Header, self.topic(names.TICK_ACK), node.on_ack, qos)

    def topic(self, name: str) -> str:
        """A vehicle topic relative to the node's namespace: as it is for the one vehicle, in the
        vehicle's own namespace in a fleet ('glider1/odom')."""
        return f"{self.vehicle}/{name}" if self.vehicle and not name.startswith("/") else name

    def resolved(self, name: str) -> str:
        """The topic's full name, for graph queries."""
        return self.node.resolve_topic_name(self.topic(name))

    def key(self, actuator: str) -> str:
        """The protocol's name of an actuator: its vehicle's namespace and its name ('glider/pump',
        'glider1/pump' in a fleet), as the actuator's node is named ('glider/pump_node')."""
        return self.prefix + actuator

    def _on_joints(self, msg: JointState) -> None:
        t = convert.from_stamp(msg.header.stamp)
        reported, actual = convert.actuator_positions(msg)
        for name, position in actual.items():       # the true position, where it differs (wingtip)
            if name not in self.reporters and math.isfinite(position):
                self.actual[name] = position
        for name, position in reported.items():
            if name in self.reporters or name not in self.sim.actuators or not math.isfinite(position):
                continue                            # our own report, another vehicle's, or a bad one
            if name not in actual:
                self.actual[name] = position
            self.node.protocol.reported_at(self.key(name), t)
        self.node.advance()

    def _on_drop_weight(self, msg: Float64) -> None:
        try:
            self.sim.drop_weight(float(msg.data))
            self.node.get_logger().warning(f"{self.ns}: t = {self.sim.t:.0f} s: drop weight of "
                                           f"{msg.data} kg released")
        except ValueError as exc:
            self.node.get_logger().warning(f"{self.ns}: ignoring drop weight command: {exc}")

    def _on_command(self, name: str, msg: Float64) -> None:
        """A command for an actuator the node runs itself (as actuator_node would take it)."""
        try:
            accepted = self.sim.command(name, msg.data)
        except (ValueError, TypeError) as exc:
            self.node.get_logger().warning(f"{self.ns}/{name}: rejected command {msg.data!r}: {exc}")
            return
        if self.sim.actuators[name].last_command_clamped:
            self.node.get_logger().warning(f"{self.ns}/{name}: command {msg.data} out of range: "
                                           f"clamped to {accepted}")

    def run_internally(self, actuators) -> None:
        """Take over actuators whose nodes are absent: their commands, reports and power."""
        node = self.node
        if not self.reporters:
            self.joint_pub = node.create_publisher(JointState, self.topic(names.ACTUATORS), node.pub_qos)
            self.power_pub = node.create_publisher(DiagnosticArray, self.topic(names.POWER), node.pub_qos)
        for name in sorted(actuators):
            act = self.sim.actuators[name]
            self.reporters[name] = ActuatorReporter(name, act, self.joint_pub, self.power_pub)
            node.create_subscription(Float64, self.topic(names.ACTUATOR_TOPICS[name][0]),
                                     lambda msg, n=name: self._on_command(n, msg), names.reliable_qos())
            self.actual[name] = act.actual

    def step_internal(self, t: float) -> None:
        """At /clock = t: the actuators run here step to t and report, as their nodes would."""
        sim = self.sim
        depth = max(sim.x[2], 0.0)
        pressure = sim.env.pressure_pa(depth) if t > sim.t else 0.0
        for name, reporter in self.reporters.items():
            act = sim.actuators[name]
            if t > sim.t:
                act.step(t - sim.t, depth, pressure)
                self.actual[name] = act.actual
            reporter.publish(t, pressure)

    def integrate(self, t: float) -> None:
        self.sim.set_external_actuators(self.actual)
        self.sim.step(t - self.sim.t)

    def publish_tick(self) -> None:
        """The tick's messages, /glider/status first so the controllers start at once. Topics no
        node but the recorder reads (`record_only`, e.g. odometry) wait until the next /clock is
        out, while the actuators work: recording then adds little to the lockstep's wait. Pressure
        and depth always reach the pump before that /clock."""
        sim = self.sim
        t = sim.t
        reading = sim.sample_sensors()
        state = sim.state()
        status = DiagnosticStatus(name="glider/dynamics", level=DiagnosticStatus.OK, message="running")
        values = {"depth_m": state.depth_m, "on_seabed": sim.on_seabed, "antenna_out": antenna_out(sim),
                  "touchdowns": int(sim.info[0]),
                  "touchdown_vertical_speed_mps": sim.touchdown_vertical_speed,
                  "speed_mps": state.speed_through_water_mps}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        header = Header(stamp=convert.to_stamp(t))
        messages = [(names.STATUS, DiagnosticArray(header=header, status=[status]))]
        if reading["gps"] is not None:                  # before the depth, IMU and altimeter that
            messages.append((names.GPS_FIX, convert.navsatfix(reading["gps"], t)))   # end a mission tick
        messages += [(names.DEPTH, convert.depth(reading)),
                     (names.IMU, convert.imu(reading, t)),
                     (names.ALTIMETER, convert.altimeter(reading["altitude_m"], t,
                                                         sim.sensors.altimeter.max_range_m)),
                     (names.PRESSURE, convert.fluid_pressure(reading, t)),
                     (names.ODOM, convert.odometry(state))]
        for topic, msg in messages:
            topic = self.topic(topic)
            if topic in self.record_only:
                self.later.append((topic, msg))
            else:
                self.pub[topic].publish(msg)

    def publish_later(self) -> None:
        for topic, msg in self.later:
            self.pub[topic].publish(msg)
        self.later.clear()

    def find_record_only(self) -> None:
        """The topics whose only subscriber is the recorder (nodes may join: refreshed every 2 s)."""
        self.record_only = set()
        for topic in map(self.topic, RECORD_ONLY_CANDIDATES):
            infos = self.node.get_subscriptions_info_by_topic(self.pub[topic].topic_name)
            if infos and all(i.node_name == names.RECORDER_READER for i in infos):
                self.record_only.add(topic)

    def listening(self, controllers) -> set[str]:
        """The controllers (protocol keys) that subscribe to this vehicle's status and that every
        publisher of this vehicle has matched: a volatile writer sends nothing to a reader it has
        not matched yet, and the controller would miss the state at t = 0."""
        keys = {self.key(c) for c in controllers}
        deaf = set()
        subscribed_to_status = set()
        for topic, pub in self.pub.items():
            infos = self.node.get_subscriptions_info_by_topic(pub.topic_name)
            subs = {f"{i.node_namespace.rstrip('/')}/{i.node_name}".lstrip("/") for i in infos}
            if topic == self.topic(names.STATUS):
                subscribed_to_status = subs & keys
            if pub.get_subscription_count() < len(infos):
                deaf |= subs & keys
        return subscribed_to_status - deaf

    def recorder_subscribed(self, with_controllers: bool) -> bool:
        """The recorder subscribes to this vehicle's topics (and the node's publishers have matched
        it: a volatile writer sends nothing to a reader it has not matched yet), to the actuator
        commands and to the controller's acks and mission state. A topic nobody publishes yet is not
        waited for: the recorder subscribes once a writer offers it (as rosbag2 does)."""
        topics = RECORDED_TOPICS + tuple(names.ACTUATOR_TOPICS[a][0] for a in self.sim.actuators)
        if with_controllers:
            topics += (names.TICK_ACK, names.MISSION_STATE)
        return all(recorder_reads(self.node, self.resolved(topic), self.pub.get(self.topic(topic)))
                   for topic in topics if self.node.count_publishers(self.resolved(topic)) > 0)


def recorder_reads(node: Node, topic: str, pub=None) -> bool:
    """The recorder subscribes to `topic` (a full name), its reader has matched every writer of it
    on the reader's side (`node.recorder_matched`, from names.RECORDER_MATCHED), and `pub` (this
    node's writer of it, if any) has matched every reader: a volatile writer sends nothing to a
    reader it has not matched, and a volatile reader drops what comes before it has matched."""
    infos = node.get_subscriptions_info_by_topic(topic)
    if not any(info.node_name == names.RECORDER_READER for info in infos):
        return False
    if node.recorder_matched.get(topic, 0) < node.count_publishers(topic):
        return False
    return pub is None or pub.get_subscription_count() >= len(infos)


class DynamicsNode(Node):
    def __init__(self, namespace: str = names.NAMESPACE):
        super().__init__("dynamics_node", namespace=namespace, parameter_overrides=SIM_TIME)
        describe_sim_time(self)
        self.pub_qos = names.recorded_qos(RECORD_DEPTH)         # the actuators it runs itself
        self.sensor_qos = names.reliable_qos(RECORD_DEPTH)      # /clock and the sensors: volatile
        self.recorder_matched: dict[str, int] = {}
        self.vehicles = [SimulatedVehicle(self, vehicle, scenario) for vehicle, scenario in self._fleet()]
        first = self.vehicles[0].sim
        dt = self._number("dt", self.dt_default,
                          "engine step and lockstep tick [s] (default: the scenario's)", positive=True)
        duration = self._number("duration_s", 0.0, "sim time to run [s]; 0: until stopped")
        controllers = set(declare(self, "lockstep_controllers", [""],
                                  "nodes (names in each vehicle's namespace) that acknowledge every "
                                  "tick on tick_ack before the next /clock")) - {""}
        self.controller_names = controllers
        self.protocol = lockstep.Lockstep(
            dt, [v.key(a) for v in self.vehicles for a in v.sim.actuators],
            [v.key(c) for v in self.vehicles for c in controllers],
            max_wait_s=self._number("max_wait_s", 5.0, "wall time [s] to wait for a silent node before "
                                    "going on with its last values", positive=True),
            real_time_factor=self._number("real_time_factor", 0.0, "sim seconds per wall second; "
                                          "0: as fast as the graph answers"),
            duration_s=duration if duration > 0 else math.inf,
            window_ticks=self._window(),
            internal_actuators=declare(self, "internal_actuators", False,
                                       "true: run every actuator on the engine's own emulators at once"),
            actuator_wait_s=self._number("actuator_wait_s", 10.0, "wall time [s] after which actuators "
                                         "whose nodes are absent run on the engine's emulators; "
                                         "0: wait for their nodes for ever"),
            wait_for_recorder=declare(self, "wait_for_recorder", False,
                                      "true: start only once recorder_node records every topic"),
            now=time.monotonic())
        self.clock_pub = self.create_publisher(Clock, names.CLOCK, self.sensor_qos)
        self.create_subscription(Header, names.RECORDER_PROGRESS, self._on_progress, names.latched_qos())
        self.create_subscription(DiagnosticArray, names.RECORDER_MATCHED, self._on_matched,
                                 names.latched_qos())
        self.sim = first                            # the single vehicle's engine (tests, tools)
        self.done = False
        self.next_graph_check = 0.0
        steady = Clock_(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self._poll, clock=steady)                      # wall time

    def _fleet(self) -> list:
        """(vehicle, scenario) per vehicle: the `scenario` parameter's one vehicle in the node's
        namespace (vehicle ''), or the `fleet` (namespaces relative to the node's) with its
        `fleet_scenarios`."""
        fleet = [f for f in declare(self, "fleet", [""], "a fleet's vehicles: one namespace each, "
                                    "relative to this node's; empty: the one vehicle of 'scenario'") if f]
        if not fleet:
            scenario = scenario_parameter(self)
            self.dt_default = scenario.dt_s
            return [("", scenario)]
        files = [f for f in declare(self, "fleet_scenarios", [""],
                                    "one scenario YAML per vehicle of 'fleet', in its order") if f]
        if len(files) != len(fleet):
            raise ValueError(f"parameter 'fleet_scenarios' must name one scenario per vehicle of 'fleet' "
                             f"{fleet}, got {files}")
        params = params_file_list(ROS_ARGV or sys.argv)
        scenarios = [load_scenario(find_scenario(f, params, field="fleet_scenarios")) for f in files]
        self.dt_default = scenarios[0].dt_s
        return list(zip(fleet, scenarios))

    def _number(self, name: str, default: float, description: str, positive: bool = False) -> float:
        value = declare(self, name, float(default), description, low=0.0)
        if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
            raise ValueError(f"parameter '{name}' must be a {'positive' if positive else 'non-negative'} "
                             f"number, got {value!r}")
        return value

    def _window(self) -> int:
        value = declare(self, "recorder_window_ticks", RECORDER_WINDOW_TICKS,
                        "flow control: /clock runs at most this many ticks ahead of what the "
                        "recorder has written", low=1, high=lockstep.MAX_WINDOW_TICKS)
        if not 1 <= value <= lockstep.MAX_WINDOW_TICKS:
            raise ValueError(f"parameter 'recorder_window_ticks' must be in [1, {lockstep.MAX_WINDOW_TICKS}] "
                             f"(inside the {RECORD_DEPTH}-message history), got {value}")
        return value

    # ---- events -> protocol ------------------------------------------------------------------
    def on_ack(self, msg: Header) -> None:
        self.protocol.acked_at(msg.frame_id, convert.from_stamp(msg.stamp))
        self.advance()

    def _on_matched(self, msg: DiagnosticArray) -> None:
        """What the recorder's readers have matched: topic -> number of writers."""
        try:
            self.recorder_matched = {kv.key: int(kv.value) for status in msg.status for kv in status.values}
        except ValueError as exc:
            self.get_logger().warning(f"ignoring malformed {names.RECORDER_MATCHED}: {exc}")

    def _on_progress(self, msg: Header) -> None:
        self.protocol.recorder_progress(convert.from_stamp(msg.stamp))
        self.advance()

    def _poll(self) -> None:
        now = time.monotonic()
        if self.protocol.phase == "start" or now >= self.next_graph_check:
            self._check_graph()
            self.next_graph_check = now + GRAPH_CHECK_S
        self.advance()

    # ---- protocol -> actions -----------------------------------------------------------------
    def advance(self) -> None:
        """Perform what the protocol asks, tick by tick, for at most BATCH_S of wall time (then the
        executor serves the other callbacks, a signal included, and the poll timer resumes)."""
        deadline = time.monotonic() + BATCH_S
        while True:
            actions = self.protocol.advance(time.monotonic())
            self._perform(actions)
            if not any(isinstance(a, lockstep.Integrate) for a in actions) or time.monotonic() > deadline:
                return

    def _perform(self, actions: list) -> None:
        for action in actions:
            if isinstance(action, lockstep.Clock):
                self.clock_pub.publish(convert.clock(action.t))
                for v in self.vehicles:
                    v.step_internal(action.t)
                    v.publish_later()
            elif isinstance(action, lockstep.Integrate):
                for v in self.vehicles:
                    v.integrate(action.t)
            elif isinstance(action, lockstep.Tick):
                for v in self.vehicles:
                    v.publish_tick()
            elif isinstance(action, lockstep.UseInternal):
                for v in self.vehicles:
                    mine = [a for a in v.sim.actuators if v.key(a) in action.actuators]
                    if mine:
                        v.run_internally(mine)
            elif isinstance(action, lockstep.Log):
                self._log(action)
            elif isinstance(action, lockstep.Done):
                self.finish()
                self.done = True

    def _log(self, entry: lockstep.Log) -> None:
        if entry.level == "warning":        # one call site per severity (rclpy's logger asks it)
            self.get_logger().warning(entry.text)
        else:
            self.get_logger().info(entry.text)

    # ---- graph queries ---------------------------------------------------------------------
    def _check_graph(self) -> None:
        nodes = {f"{ns.rstrip('/')}/{n}".lstrip("/") for n, ns in self.get_node_names_and_namespaces()}
        present = names.RECORDER_READER in nodes
        if self.protocol.phase == "start":
            controllers = bool(self.protocol.controllers)
            # /clock too: the recorder times an unstamped message (depth) by the /clock sent before it
            ready = (present and recorder_reads(self, names.CLOCK, self.clock_pub)
                     and all(v.recorder_subscribed(controllers) for v in self.vehicles))
        else:
            ready = present
        if present and not self.protocol.recorder_present and self.protocol.phase != "start":
            self.get_logger().info("a recorder joined: /clock now waits for what it has written")
        elif self.protocol.recorder_present and not present:
            self.get_logger().warning("the recorder left the graph: no longer waiting for it")
        left = self.protocol.left
        listening = set()
        if self.protocol.phase == "start":
            for v in self.vehicles:
                listening |= v.listening(self.controller_names)
        self.protocol.graph(nodes, present, ready, listening if self.protocol.phase == "start" else None)
        for name in sorted(self.protocol.left - left):
            self.get_logger().info(f"{name} left the graph: its ticks are no longer waited for")
        for v in self.vehicles:
            v.find_record_only()

    def finish(self) -> None:
        for v in self.vehicles:
            v.publish_later()


def main(argv=None) -> int:
    return run_nodes([DynamicsNode], argv)


if __name__ == "__main__":
    sys.exit(main())
