"""dynamics_node: owns simulation time, integrates the engine, publishes the vehicle's sensors.

Lockstep, one tick per engine step (all on reliable topics):
  1. publish the sensors and /glider/status at t_k; controllers (param `lockstep_controllers`)
     answer on /glider/tick_ack after issuing their commands;
  2. publish /clock = t_k+1; every actuator node steps its emulator to t_k+1 and publishes its
     JointState stamped t_k+1;
  3. integrate [t_k, t_k+1] with those positions, and repeat.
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
from glider_sim.nodes.common import RECORD_DEPTH, SIM_TIME, declare, run_nodes, scenario_parameter
from glider_sim.scenario import antenna_out

RECORDED_TOPICS = (names.ODOM, names.PRESSURE, names.DEPTH, names.IMU, names.ALTIMETER, names.GPS_FIX,
                   names.STATUS, names.CLOCK, names.ACTUATORS, names.POWER)


class DynamicsNode(Node):
    def __init__(self):
        super().__init__("dynamics_node", parameter_overrides=SIM_TIME)
        self.scenario = scenario_parameter(self)
        self.dt = self._positive("dt", self.scenario.dt_s)
        self.rtf = declare(self, "real_time_factor", 0.0)
        if not (math.isfinite(self.rtf) and self.rtf >= 0):
            raise ValueError(f"parameter 'real_time_factor' must be >= 0, got {self.rtf}")
        self.max_wait = self._positive("max_wait_s", 5.0)
        self.controllers = set(declare(self, "lockstep_controllers", [""])) - {""}
        self.wait_for_recorder = declare(self, "wait_for_recorder", False)
        duration = declare(self, "duration_s", 0.0)
        self.duration = duration if duration > 0 else math.inf
        from glider_sim.simulator import Simulator
        sc = self.scenario
        self.sim = Simulator(sc.vehicle, sc.environment, seed=sc.seed)
        init = dict(sc.initial)
        start_positions = init.pop("actuators", {})
        self.sim.reset(actuators=start_positions, **init)
        self.actual = {name: act.actual for name, act in self.sim.actuators.items()}
        self.sim.set_external_actuators(self.actual)
        self.expected = set(self.sim.actuators)
        qos = names.reliable_qos()
        pub_qos = names.reliable_qos(RECORD_DEPTH)      # the recorder may lag behind
        self.pub = {
            names.CLOCK: self.create_publisher(Clock, names.CLOCK, pub_qos),
            names.ODOM: self.create_publisher(Odometry, names.ODOM, pub_qos),
            names.PRESSURE: self.create_publisher(FluidPressure, names.PRESSURE, pub_qos),
            names.DEPTH: self.create_publisher(Float64, names.DEPTH, pub_qos),
            names.IMU: self.create_publisher(Imu, names.IMU, pub_qos),
            names.ALTIMETER: self.create_publisher(Range, names.ALTIMETER, pub_qos),
            names.GPS_FIX: self.create_publisher(NavSatFix, names.GPS_FIX, pub_qos),
            names.STATUS: self.create_publisher(DiagnosticArray, names.STATUS, pub_qos),
        }
        self.create_subscription(JointState, names.ACTUATORS, self._on_joints, qos)
        self.create_subscription(Float64, names.DROP_WEIGHT, self._on_drop_weight, qos)
        self.create_subscription(Header, names.TICK_ACK, self._on_ack, qos)
        self.reported: dict[str, float] = {}        # actuator -> stamp of its last JointState
        self.acked: dict[str, float] = {}
        self.phase = "start"                        # start -> acks -> joints -> acks ...
        self.clock_t = 0.0
        self.wait_since = time.monotonic()
        self.next_wall = time.monotonic()
        self.done = False
        self.ticks = 0
        self.record_only: set[str] = set()
        self.later: list = []                       # this tick's record-only messages, sent after /clock
        steady = Clock_(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self._poll, clock=steady)                      # wall time
        self.create_timer(2.0, self._find_record_only, clock=steady)

    def _positive(self, name: str, default: float) -> float:
        value = declare(self, name, float(default))
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"parameter '{name}' must be a positive number, got {value!r}")
        return value

    # ---- lockstep -----------------------------------------------------------------
    def _publish_clock(self, t: float) -> None:
        self.clock_t = t
        self.pub[names.CLOCK].publish(convert.clock(t))
        self.wait_since = time.monotonic()

    def _publish_state(self) -> None:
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
                     (names.ALTIMETER, convert.altimeter(reading["altitude_m"], t, sim.sensors.altimeter.max_range_m)),
                     (names.PRESSURE, convert.fluid_pressure(reading, t)),
                     (names.ODOM, convert.odometry(state))]
        for topic, msg in messages:
            if topic in self.record_only:
                self.later.append((topic, msg))
            else:
                self.pub[topic].publish(msg)
        self.wait_since = time.monotonic()

    def _publish_later(self) -> None:
        for topic, msg in self.later:
            self.pub[topic].publish(msg)
        self.later.clear()

    def _find_record_only(self) -> None:
        """The topics whose only subscriber is the recorder (refreshed every 2 s: nodes may join)."""
        self.record_only = set()
        for topic in (names.ODOM, names.IMU, names.ALTIMETER, names.GPS_FIX):
            infos = self.get_subscriptions_info_by_topic(topic)
            if infos and all(i.node_name == names.RECORDER_READER for i in infos):
                self.record_only.add(topic)

    def _recorder_ready(self) -> bool:
        """The recorder subscribes to this node's topics (and this node's publishers have matched
        it: a volatile writer sends nothing to a reader it has not matched yet), to the actuator
        commands and to the controllers' acks and mission state."""
        topics = RECORDED_TOPICS + tuple(names.ACTUATOR_TOPICS[a][0] for a in self.expected)
        if self.controllers:                        # what every lockstep controller publishes
            topics += (names.TICK_ACK, names.MISSION_STATE)
        for topic in topics:
            infos = self.get_subscriptions_info_by_topic(topic)
            if not any(info.node_name == names.RECORDER_READER for info in infos):
                return False
            if topic in self.pub and self.pub[topic].get_subscription_count() < len(infos):
                return False
        return True

    def _on_joints(self, msg: JointState) -> None:
        t = convert.from_stamp(msg.header.stamp)
        for joint, (position, _, _) in convert.joints_from_joint_state(msg).items():
            name = joint.rsplit("_", 1)[0]
            if joint == "wingtip_actual_deg":
                self.actual["wingtip"] = position
            elif name in self.expected:
                if name != "wingtip":
                    self.actual[name] = position
                self.reported[name] = t
        self._advance_if_ready()

    def _on_drop_weight(self, msg: Float64) -> None:
        try:
            self.sim.drop_weight(float(msg.data))
            self.get_logger().warning(f"t = {self.sim.t:.0f} s: drop weight of {msg.data} kg released")
        except ValueError as exc:
            self.get_logger().warning(f"ignoring drop weight command: {exc}")

    def _on_ack(self, msg: Header) -> None:
        self.acked[msg.frame_id] = convert.from_stamp(msg.stamp)
        self._advance_if_ready()

    def _all(self, seen: dict[str, float], who: set, t: float) -> bool:
        return all(abs(seen.get(name, -1.0) - t) < 1e-6 for name in who)

    def _advance_if_ready(self) -> None:
        if self.phase == "start":
            if self._all(self.reported, self.expected, 0.0) and (not self.wait_for_recorder or self._recorder_ready()):
                self._find_record_only()
                self.phase = "acks"
                self._publish_state()
        if self.phase == "acks" and self._all(self.acked, self.controllers, self.sim.t):
            if self.sim.t >= self.duration - 1e-9:
                self._publish_later()
                self.done = True
                return
            if self.rtf > 0 and time.monotonic() < self.next_wall:
                return                               # the poll timer resumes when it is time
            self.next_wall = time.monotonic() + (self.dt / self.rtf if self.rtf > 0 else 0.0)
            self.phase = "joints"
            self._publish_clock(self.sim.t + self.dt)
            self._publish_later()
        if self.phase == "joints" and self._all(self.reported, self.expected, self.clock_t):
            self._integrate()

    def finish(self) -> None:
        self._publish_later()

    def _integrate(self) -> None:
        self.sim.set_external_actuators(self.actual)
        self.sim.step(self.clock_t - self.sim.t)
        self.ticks += 1
        self.phase = "acks"
        self._publish_state()
        self._advance_if_ready()

    def _poll(self) -> None:
        if self.phase == "start":
            self._publish_clock(0.0)                 # repeated until every actuator node answered
        self._advance_if_ready()
        waited = time.monotonic() - self.wait_since
        if waited > self.max_wait and self.phase in ("acks", "joints"):
            who = self.controllers if self.phase == "acks" else self.expected
            seen = self.acked if self.phase == "acks" else self.reported
            late = sorted(n for n in who if abs(seen.get(n, -1.0) - (self.sim.t if self.phase == "acks" else self.clock_t)) > 1e-6)
            self.get_logger().warning(f"no answer from {late} for {waited:.1f} s at t = {self.clock_t:.0f} s: "
                                      "going on with their last values")
            for name in late:
                seen[name] = self.sim.t if self.phase == "acks" else self.clock_t
            self._advance_if_ready()


def main(argv=None) -> int:
    return run_nodes([DynamicsNode], argv)


if __name__ == "__main__":
    sys.exit(main())
