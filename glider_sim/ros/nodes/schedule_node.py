"""schedule_node: drives the actuators from a scenario's step list over topics.

It runs the same glider_sim.engine.scenario.Schedule as the in-process runner. On every `status` tick it
fires the steps whose conditions are met, publishes their commands, and then acknowledges the tick
on `tick_ack` (it is a lockstep controller of dynamics_node). When the schedule is finished it
publishes 'finished' on `mission/state` (latched) and exits. Topics are relative to the node's
namespace: /glider unless `-r __ns:=...` moves it.
"""
from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64, Header, String

from glider_msgs_py import names
from glider_sim.engine.scenario import Schedule
from glider_sim.ros import convert
from glider_sim.ros.nodes.common import (
    RECORD_DEPTH,
    SIM_TIME,
    describe_sim_time,
    node_id,
    publish_state,
    run_nodes,
    scenario_parameter,
)
from glider_sim.ros.nodes.readiness import publishers_matched


def status_values(msg: DiagnosticArray) -> dict[str, str]:
    for status in msg.status:
        if status.name == "glider/dynamics":
            return {kv.key: kv.value for kv in status.values}
    return {}


class ScheduleNode(Node):
    is_controller = True          # a single-process graph ends when every controller is done

    def __init__(self, namespace: str = names.NAMESPACE):
        super().__init__("schedule_node", namespace=namespace, parameter_overrides=SIM_TIME)
        describe_sim_time(self)
        self.scenario = scenario_parameter(self)
        self.schedule = Schedule(self.scenario)
        qos = names.reliable_qos()
        pub_qos = names.recorded_qos(RECORD_DEPTH)          # a late-matched recorder gets them
        self.cmd = {name: self.create_publisher(Float64, topic, pub_qos)
                    for name, (topic, _, _) in names.ACTUATOR_TOPICS.items()}
        self.state_pub = self.create_publisher(String, names.MISSION_STATE, names.latched_qos())
        self.ack_pub = self.create_publisher(Header, names.TICK_ACK, pub_qos)
        self.create_subscription(DiagnosticArray, names.STATUS, self._on_status, qos)
        self.actuators = [a for a in names.ACTUATOR_TOPICS if a in self.scenario.vehicle.actuators]
        self.pending: DiagnosticArray | None = None
        self.ready = False
        self.create_timer(0.02, self._check_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.done = False

    def _check_ready(self) -> None:
        """No tick is answered before every command topic reaches its actuator node, and every
        topic of this node the recorder (if any). Checked once the first tick is in: by then
        dynamics_node has seen the recorder."""
        if not self.ready and self.pending is not None:
            own = [*(self.cmd[a] for a in self.actuators), self.state_pub, self.ack_pub]
            publishers = {pub.topic_name: pub for pub in own}
            required = {self.cmd[a].topic_name: f"{a}_node" for a in self.actuators}
            self.ready = publishers_matched(self, publishers, required)
        if self.ready and self.pending is not None:
            msg, self.pending = self.pending, None
            self._on_status(msg)

    def _on_status(self, msg: DiagnosticArray) -> None:
        if not self.ready:
            self.pending = msg
            return
        values = status_values(msg)
        if not values:
            return
        t = convert.from_stamp(msg.header.stamp)
        try:
            depth = float(values["depth_m"])
            on_seabed = values["on_seabed"] == "True"
            antenna_out = values["antenna_out"] == "True"
        except (KeyError, ValueError) as exc:
            self.get_logger().warning(f"ignoring malformed status: {exc}")
            return
        for step in self.schedule.update(t, depth, on_seabed, antenna_out):
            for actuator, value in step.set.items():
                self.cmd[actuator].publish(Float64(data=float(value)))
            publish_state(self.state_pub, convert.mission_state(step.name))
            self.get_logger().info(f"t = {t:.0f} s: {step.name} at {depth:.1f} m")
        if self.schedule.finished and not self.done:
            publish_state(self.state_pub, convert.mission_state("finished"))
            self.done = True
        self.ack_pub.publish(Header(stamp=msg.header.stamp, frame_id=node_id(self)))


def main(argv=None) -> int:
    return run_nodes([ScheduleNode], argv)


if __name__ == "__main__":
    sys.exit(main())
