"""schedule_node: drives the actuators from a scenario's step list over topics.

It runs the same glider_sim.engine.scenario.Schedule as the in-process runner. On every `status` tick it
fires the steps whose conditions are met, publishes their commands, and then acknowledges the tick
on `tick_ack` (it is a lockstep controller of dynamics_node), once its states are out
(common.LatchedState: no wait in a callback). When the schedule is finished it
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
    LatchedState,
    describe_sim_time,
    node_id,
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
        self.states = LatchedState(self)        # mission/state: latched, none lost
        self.state_pub = self.states.publisher(String, names.MISSION_STATE)
        self.ack_pub = self.create_publisher(Header, names.TICK_ACK, pub_qos)
        self.create_subscription(DiagnosticArray, names.STATUS, self._on_status, qos)
        self.actuators = [a for a in names.ACTUATOR_TOPICS if a in self.scenario.vehicle.actuators]
        self.pending: list[DiagnosticArray] = []     # ticks in before readiness, or while a state waits
        self.ready = False
        self.create_timer(0.02, self._check_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.over = False        # the schedule is finished; `done` follows once that tick's state is out
        self.done = False

    def _check_ready(self) -> None:
        """No tick is answered before every command topic reaches its actuator node, and every
        topic of this node the recorder (if any). Checked once the first tick is in: by then
        dynamics_node has seen the recorder."""
        if not self.ready and self.pending:
            own = [*(self.cmd[a] for a in self.actuators), self.state_pub, self.ack_pub]
            publishers = {pub.topic_name: pub for pub in own}
            required = {self.cmd[a].topic_name: f"{a}_node" for a in self.actuators}
            self.ready = publishers_matched(self, publishers, required)
            self._run_pending()

    def _on_status(self, msg: DiagnosticArray) -> None:
        self.pending.append(msg)
        self._run_pending()

    def _run_pending(self) -> None:
        """Step the ticks in order; a tick whose state waits for its readers (LatchedState) is
        acknowledged once the state is out, and the next one waits for that."""
        while self.ready and self.pending and not self.states.busy:
            msg = self.pending.pop(0)
            if not self._step(msg):
                continue
            if self.states.busy:
                self.states.then(lambda stamp=msg.header.stamp: self._end_tick(stamp, resume=True))
                return
            self._end_tick(msg.header.stamp)

    def _end_tick(self, stamp, resume: bool = False) -> None:
        self.ack_pub.publish(Header(stamp=stamp, frame_id=node_id(self)))
        self.done = self.done or self.over
        if resume:
            self._run_pending()

    def _step(self, msg: DiagnosticArray) -> bool:
        """One tick: fire the steps due; False for a malformed status (not acknowledged)."""
        values = status_values(msg)
        if not values:
            return False
        t = convert.from_stamp(msg.header.stamp)
        try:
            depth = float(values["depth_m"])
            on_seabed = values["on_seabed"] == "True"
            antenna_out = values["antenna_out"] == "True"
        except (KeyError, ValueError) as exc:
            self.get_logger().warning(f"ignoring malformed status: {exc}")
            return False
        for step in self.schedule.update(t, depth, on_seabed, antenna_out):
            for actuator, value in step.set.items():
                self.cmd[actuator].publish(Float64(data=float(value)))
            self.states.publish(self.state_pub, convert.mission_state(step.name))
            self.get_logger().info(f"t = {t:.0f} s: {step.name} at {depth:.1f} m")
        if self.schedule.finished and not self.over:
            self.states.publish(self.state_pub, convert.mission_state("finished"))
            self.over = True
        return True

    def finish(self) -> None:
        """At shutdown: the states still waiting go out (run_nodes then lets the readers take them)."""
        self.states.finish()


def main(argv=None) -> int:
    return run_nodes([ScheduleNode], argv)


if __name__ == "__main__":
    sys.exit(main())
