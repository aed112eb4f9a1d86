"""pump_node, battery_node, wingtip_node, roll_mass_node, rudder_node: the engine's actuator emulators on
topics.

Each subscribes to its Float64 command topic and to /clock; on every clock tick it steps its emulator
to the new time (using the latest depth and pressure) and publishes its JointState (position as the
vehicle reports it, velocity, effort) on `actuators` and its power on `power`, in its namespace
(/glider unless `-r __ns:=...` moves it).
Out-of-range commands are clamped with a warning; NaN/inf commands are rejected and the last good
command is kept. The wingtip also publishes its true deflection as joint `wingtip_actual_deg`
(open-loop step counting can differ from it).
"""
from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64

from glider_msgs_py import names
from glider_sim.engine.actuators import build_actuators
from glider_sim.ros import convert
from glider_sim.ros.nodes.common import (
    RECORD_DEPTH,
    SIM_TIME,
    ActuatorReporter,
    describe_sim_time,
    run_nodes,
    scenario_parameter,
)
from glider_sim.ros.nodes.readiness import publishers_matched


class ActuatorNode(Node):
    def __init__(self, actuator: str, namespace: str = names.NAMESPACE):
        super().__init__(f"{actuator}_node", namespace=namespace, parameter_overrides=SIM_TIME)
        describe_sim_time(self)
        scenario = scenario_parameter(self)
        vehicle = scenario.vehicle
        acts = build_actuators(vehicle)
        if actuator not in acts:
            raise ValueError(f"vehicle {vehicle.source} has no '{actuator}' actuator")
        self.act = acts[actuator]
        self.act.reset(scenario.initial.get("actuators", {}).get(actuator, self.act.position))
        self.name = actuator
        cmd_topic, _, unit = names.ACTUATOR_TOPICS[actuator]
        qos = names.reliable_qos()
        pub_qos = names.recorded_qos(RECORD_DEPTH)
        self.joint_pub = self.create_publisher(JointState, names.ACTUATORS, pub_qos)
        self.power_pub = self.create_publisher(DiagnosticArray, names.POWER, pub_qos)
        self.reporter = ActuatorReporter(actuator, self.act, self.joint_pub, self.power_pub)
        cmd = self.create_subscription(Float64, cmd_topic, self._on_command, qos)
        self.create_subscription(Clock, names.CLOCK, self._on_clock, qos)
        if actuator == "pump":                      # only the pump's rates depend on depth and pressure
            self.create_subscription(Float64, names.DEPTH, self._on_depth, qos)
            self.create_subscription(FluidPressure, names.PRESSURE, self._on_pressure, qos)
        self.depth = 0.0
        self.pressure = 0.0
        self.t = None
        self.matched = False
        self.get_logger().info(f"{actuator}: command {cmd.topic_name} [{unit}]")

    def _on_command(self, msg: Float64) -> None:
        try:
            accepted = self.act.command(msg.data)
        except (ValueError, TypeError) as exc:
            self.get_logger().warning(f"rejected command {msg.data!r}: {exc}; keeping {self.act.target}")
            return
        if self.act.last_command_clamped:
            self.get_logger().warning(f"command {msg.data} out of range: clamped to {accepted}")

    def _on_depth(self, msg: Float64) -> None:
        if math.isfinite(msg.data):
            self.depth = msg.data

    def _on_pressure(self, msg: FluidPressure) -> None:
        sea = convert.sea_pressure_dbar(msg) * 1e4
        if math.isfinite(sea):
            self.pressure = max(sea, 0.0)

    def _matched(self) -> bool:
        publishers = {pub.topic_name: pub for pub in (self.joint_pub, self.power_pub)}
        return publishers_matched(self, publishers, {})

    def _on_clock(self, msg: Clock) -> None:
        t = convert.from_stamp(msg.clock)
        if not self.matched:               # answer no tick before every reader (recorder too) is matched
            self.matched = self._matched()
            if not self.matched:
                return                     # dynamics_node repeats the first /clock until all answer
        # a reader that matches later (a recorder that joined after /clock = 0) still gets every message:
        # the publishers are transient local with the whole record's history (names.recorded_qos)
        if self.t is not None and t > self.t:
            self.act.step(t - self.t, self.depth, self.pressure)
        self.t = t if self.t is None else max(self.t, t)
        self.reporter.publish(t, self.pressure)


def _main(actuator: str):
    return lambda argv=None: run_nodes([lambda: ActuatorNode(actuator)], argv)


pump_main = _main("pump")
battery_main = _main("battery")
wingtip_main = _main("wingtip")
roll_mass_main = _main("roll_mass")
rudder_main = _main("rudder")

if __name__ == "__main__":
    actuator = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else "pump"
    sys.exit(_main(actuator)(sys.argv))
