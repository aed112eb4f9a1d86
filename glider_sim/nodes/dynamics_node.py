"""dynamics_node: owns simulation time, integrates the engine, publishes the vehicle's sensors.

It translates between the graph and the ROS-free lockstep protocol (glider_sim.lockstep): the
protocol decides when to publish /clock and the tick's sensors and when to integrate; this node
publishes, subscribes and queries the graph. Alone (`ros2 run glider_sim dynamics_node`) it says
which nodes it waits for, and after `actuator_wait_s` runs the actuators whose nodes are absent
on the engine's own emulators (at once with `internal_actuators:=true`).
`real_time_factor` > 0 paces ticks against the wall clock; 0 runs as fast as the graph answers.
"""
from __future__ import annotations

import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as Clock_, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState, NavSatFix, Range
from std_msgs.msg import Float64, Header

from glider_msgs_py import convert, names
from glider_sim import lockstep
from glider_sim.nodes.common import (RECORD_DEPTH, RECORDER_WINDOW_TICKS, SIM_TIME, ActuatorReporter,
                                     declare, run_nodes, scenario_parameter)
from glider_sim.scenario import antenna_out

RECORDED_TOPICS = (names.ODOM, names.PRESSURE, names.DEPTH, names.IMU, names.ALTIMETER, names.GPS_FIX,
                   names.STATUS, names.CLOCK, names.ACTUATORS, names.POWER)
GRAPH_CHECK_S = 2.0           # wall time between graph queries once running
BATCH_S = 0.003               # wall time of ticks run in one callback when nothing is waited for


class DynamicsNode(Node):
    def __init__(self):
        super().__init__("dynamics_node", parameter_overrides=SIM_TIME)
        self.scenario = scenario_parameter(self)
        dt = self._number("dt", self.scenario.dt_s, positive=True)
        duration = self._number("duration_s", 0.0)
        from glider_sim.simulator import Simulator
        sc = self.scenario
        self.sim = Simulator(sc.vehicle, sc.environment, seed=sc.seed)
        init = dict(sc.initial)
        start_positions = init.pop("actuators", {})
        self.sim.reset(actuators=start_positions, **init)
        self.actual = {name: act.actual for name, act in self.sim.actuators.items()}
        self.sim.set_external_actuators(self.actual)
        self.wait_for_recorder = declare(self, "wait_for_recorder", False)
        self.protocol = lockstep.Lockstep(
            dt, self.sim.actuators, set(declare(self, "lockstep_controllers", [""])) - {""},
            max_wait_s=self._number("max_wait_s", 5.0, positive=True),
            real_time_factor=self._number("real_time_factor", 0.0),
            duration_s=duration if duration > 0 else math.inf,
            window_ticks=self._window(),
            internal_actuators=declare(self, "internal_actuators", False),
            actuator_wait_s=self._number("actuator_wait_s", 10.0),
            wait_for_recorder=self.wait_for_recorder, now=time.monotonic())
        self.pub_qos = names.reliable_qos(RECORD_DEPTH)      # the recorder may lag behind
        self.pub = {topic: self.create_publisher(cls, topic, self.pub_qos) for topic, cls in (
            (names.CLOCK, Clock), (names.ODOM, Odometry), (names.PRESSURE, FluidPressure),
            (names.DEPTH, Float64), (names.IMU, Imu), (names.ALTIMETER, Range),
            (names.GPS_FIX, NavSatFix), (names.STATUS, DiagnosticArray))}
        qos = names.reliable_qos()
        self.create_subscription(JointState, names.ACTUATORS, self._on_joints, qos)
        self.create_subscription(Float64, names.DROP_WEIGHT, self._on_drop_weight, qos)
        self.create_subscription(Header, names.TICK_ACK, self._on_ack, qos)
        self.create_subscription(Header, names.RECORDER_PROGRESS, self._on_progress, names.latched_qos())
        self.reporters: dict[str, ActuatorReporter] = {}       # actuators run in this node
        self.record_only: set[str] = set()
        self.later: list = []                       # this tick's record-only messages, sent after /clock
        self.done = False
        self.next_graph_check = 0.0
        steady = Clock_(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self._poll, clock=steady)                      # wall time

    def _number(self, name: str, default: float, positive: bool = False) -> float:
        value = declare(self, name, float(default))
        if not (math.isfinite(value) and (value > 0 if positive else value >= 0)):
            raise ValueError(f"parameter '{name}' must be a {'positive' if positive else 'non-negative'} "
                             f"number, got {value!r}")
        return value

    def _window(self) -> int:
        value = declare(self, "recorder_window_ticks", RECORDER_WINDOW_TICKS)
        if not 1 <= value <= RECORD_DEPTH // 4:
            raise ValueError(f"parameter 'recorder_window_ticks' must be in [1, {RECORD_DEPTH // 4}] "
                             f"(inside the {RECORD_DEPTH}-message history), got {value}")
        return value

    # ---- events -> protocol ------------------------------------------------------------------
    def _on_joints(self, msg: JointState) -> None:
        t = convert.from_stamp(msg.header.stamp)
        for joint, (position, _, _) in convert.joints_from_joint_state(msg).items():
            name = joint.rsplit("_", 1)[0]
            if name in self.reporters or not math.isfinite(position):
                continue                            # our own report, or a bad one
            if joint == "wingtip_actual_deg":
                self.actual["wingtip"] = position
            elif name in self.sim.actuators:
                if name != "wingtip":
                    self.actual[name] = position
                self.protocol.reported_at(name, t)
        self._advance()

    def _on_ack(self, msg: Header) -> None:
        self.protocol.acked_at(msg.frame_id, convert.from_stamp(msg.stamp))
        self._advance()

    def _on_progress(self, msg: Header) -> None:
        self.protocol.recorder_progress(convert.from_stamp(msg.stamp))
        self._advance()

    def _on_drop_weight(self, msg: Float64) -> None:
        try:
            self.sim.drop_weight(float(msg.data))
            self.get_logger().warning(f"t = {self.sim.t:.0f} s: drop weight of {msg.data} kg released")
        except ValueError as exc:
            self.get_logger().warning(f"ignoring drop weight command: {exc}")

    def _on_command(self, name: str, msg: Float64) -> None:
        """A command for an actuator this node runs itself (as actuator_node would take it)."""
        try:
            accepted = self.sim.command(name, msg.data)
        except (ValueError, TypeError) as exc:
            self.get_logger().warning(f"{name}: rejected command {msg.data!r}: {exc}")
            return
        if self.sim.actuators[name].last_command_clamped:
            self.get_logger().warning(f"{name}: command {msg.data} out of range: clamped to {accepted}")

    def _poll(self) -> None:
        now = time.monotonic()
        if self.protocol.phase == "start" or now >= self.next_graph_check:
            self._check_graph()
            self.next_graph_check = now + GRAPH_CHECK_S
        self._advance()

    # ---- protocol -> actions -----------------------------------------------------------------
    def _advance(self) -> None:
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
                self._publish_clock(action.t)
            elif isinstance(action, lockstep.Integrate):
                self.sim.set_external_actuators(self.actual)
                self.sim.step(action.t - self.sim.t)
            elif isinstance(action, lockstep.Tick):
                self._publish_tick()
            elif isinstance(action, lockstep.UseInternal):
                self._run_internally(action.actuators)
            elif isinstance(action, lockstep.Log):
                self._log(action)
            elif isinstance(action, lockstep.Done):
                self._publish_later()
                self.done = True

    def _log(self, entry: lockstep.Log) -> None:
        if entry.level == "warning":        # one call site per severity (rclpy's logger asks it)
            self.get_logger().warning(entry.text)
        else:
            self.get_logger().info(entry.text)

    def _publish_clock(self, t: float) -> None:
        self.pub[names.CLOCK].publish(convert.clock(t))
        if self.reporters and t > self.sim.t:           # the actuators run here step to the new time
            depth = max(self.sim.x[2], 0.0)
            pressure = self.sim.env.pressure_pa(depth)
            for name, reporter in self.reporters.items():
                act = self.sim.actuators[name]
                act.step(t - self.sim.t, depth, pressure)
                self.actual[name] = act.actual
                reporter.publish(t, pressure)
        elif self.reporters:                             # t = 0: report where they start
            for reporter in self.reporters.values():
                reporter.publish(t, 0.0)
        self._publish_later()

    def _publish_tick(self) -> None:
        """The tick's messages, /glider/status first so the controllers start at once. Topics no
        node but the recorder reads (`self.record_only`, e.g. odometry) wait until the next /clock
        is out, while the actuators work: recording then adds little to the lockstep's wait.
        Pressure and depth always reach the pump before that /clock."""
        sim = self.sim
        t = sim.t
        reading = sim.sample_sensors()
        state = sim.state()
        status = DiagnosticStatus(name="glider/dynamics", level=DiagnosticStatus.OK, message="running")
        values = {"depth_m": state.depth_m, "on_seabed": sim.on_seabed, "antenna_out": antenna_out(sim),
                  "touchdowns": int(sim.info[0]), "touchdown_vertical_speed_mps": sim.touchdown_vertical_speed,
                  "speed_mps": state.speed_through_water_mps}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        messages = [(names.STATUS, DiagnosticArray(header=Header(stamp=convert.to_stamp(t)), status=[status]))]
        if reading["gps"] is not None:                  # before the depth, IMU and altimeter that
            messages.append((names.GPS_FIX, convert.navsatfix(reading["gps"], t)))   # end a mission tick
        messages += [(names.DEPTH, convert.depth(reading)),
                     (names.IMU, convert.imu(reading, t)),
                     (names.ALTIMETER, convert.altimeter(reading["altitude_m"], t,
                                                         sim.sensors.altimeter.max_range_m)),
                     (names.PRESSURE, convert.fluid_pressure(reading, t)),
                     (names.ODOM, convert.odometry(state))]
        for topic, msg in messages:
            if topic in self.record_only:
                self.later.append((topic, msg))
            else:
                self.pub[topic].publish(msg)

    def _publish_later(self) -> None:
        for topic, msg in self.later:
            self.pub[topic].publish(msg)
        self.later.clear()

    def _run_internally(self, actuators) -> None:
        """Take over actuators whose nodes are absent: their commands, reports and power."""
        if not self.reporters:
            self.joint_pub = self.create_publisher(JointState, names.ACTUATORS, self.pub_qos)
            self.power_pub = self.create_publisher(DiagnosticArray, names.POWER, self.pub_qos)
        for name in sorted(actuators):
            act = self.sim.actuators[name]
            self.reporters[name] = ActuatorReporter(name, act, self.joint_pub, self.power_pub)
            self.create_subscription(Float64, names.ACTUATOR_TOPICS[name][0],
                                     lambda msg, n=name: self._on_command(n, msg), names.reliable_qos())
            self.actual[name] = act.actual

    # ---- graph queries ---------------------------------------------------------------------
    def _check_graph(self) -> None:
        nodes = set(self.get_node_names())
        present = names.RECORDER_READER in nodes
        ready = present and self._recorder_subscribed() if self.protocol.phase == "start" else present
        if present and not self.protocol.recorder_present and self.protocol.phase != "start":
            self.get_logger().info("a recorder joined: /clock now waits for what it has written")
        elif self.protocol.recorder_present and not present:
            self.get_logger().warning("the recorder left the graph: no longer waiting for it")
        self.protocol.graph(nodes, present, ready)
        self._find_record_only()

    def _find_record_only(self) -> None:
        """The topics whose only subscriber is the recorder (nodes may join: refreshed every 2 s)."""
        self.record_only = set()
        for topic in (names.ODOM, names.IMU, names.ALTIMETER, names.GPS_FIX):
            infos = self.get_subscriptions_info_by_topic(topic)
            if infos and all(i.node_name == names.RECORDER_READER for i in infos):
                self.record_only.add(topic)

    def _recorder_subscribed(self) -> bool:
        """The recorder subscribes to this node's topics (and this node's publishers have matched
        it: a volatile writer sends nothing to a reader it has not matched yet), to the actuator
        commands and to the controllers' acks and mission state."""
        topics = RECORDED_TOPICS + tuple(names.ACTUATOR_TOPICS[a][0] for a in self.sim.actuators)
        if self.protocol.controllers:               # what every lockstep controller publishes
            topics += (names.TICK_ACK, names.MISSION_STATE)
        for topic in topics:
            infos = self.get_subscriptions_info_by_topic(topic)
            if not any(info.node_name == names.RECORDER_READER for info in infos):
                return False
            if topic in self.pub and self.pub[topic].get_subscription_count() < len(infos):
                return False
        return True

    def finish(self) -> None:
        self._publish_later()


def main(argv=None) -> int:
    return run_nodes([DynamicsNode], argv)


if __name__ == "__main__":
    sys.exit(main())
