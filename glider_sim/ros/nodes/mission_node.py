"""mission_node: the virtual-mooring controller (glider_control) on the graph's topics.

It reads only what the vehicle would: pressure depth, IMU attitude, altimeter, GPS fixes, the
actuators' reported positions and power, and a leak input (`faults/leak`, std_msgs/Bool).
It is a lockstep controller of dynamics_node: it steps the controller once per `status` tick,
after that tick's sensor messages, publishes the commands that changed, then acknowledges the tick
once its states are out (common.LatchedState: no wait in a callback).
Services (std_srvs/Trigger): `mission/start`, `mission/abort`, `mission/pause_at_surface`. Topics
and services are relative to the node's namespace: /glider unless `-r __ns:=...` moves it.
Parameters: `scenario` (the mission YAML), `autostart`, `mission_file` (a Slocum .mi: see below), and the
between-cycle changes
watch_circle_lat_deg, watch_circle_lon_deg, watch_circle_radius_m, seabed_depth_m, max_depth_m,
sleep_s, cycles (set with `ros2 param set`; they take effect when the glider next leaves the
surface: at the end of the surfacing, or of PRE_DIVE before the first dive).
With `mission_file` set, the node flies that Slocum mission (glider_control.slocum.frontseat) on the
vehicle of `scenario` instead, on the same topics: one control cycle every u_cycle_time of sim time,
mission/state gives the active behaviour stack, and when the mission ends `(done: why)` (the frontseat's
reason, or mission_duration_s); mission/start starts it (autostart false), mission/abort aborts it as the
abend behaviour does. A file the reader refuses leaves the node up in an error state
(mission/state `error: file:line: field: problem`), acknowledging ticks and commanding nothing.
"""
from __future__ import annotations

import math
import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, NavSatFix, Range
from std_msgs.msg import Bool, Float64, Header, String
from std_srvs.srv import Trigger

from glider_control.config import load_mission
from glider_control.mission import MissionController, Observation
from glider_control.slocum.frontseat import Frontseat
from glider_control.slocum.reader import MissionError, read_mission
from glider_msgs_py import names
from glider_sim.engine.scenario import load_scenario
from glider_sim.ros import convert
from glider_sim.ros.nodes.common import (
    RECORD_DEPTH,
    SIM_TIME,
    LatchedState,
    declare,
    describe_sim_time,
    node_id,
    run_nodes,
    scenario_path_parameter,
)
from glider_sim.ros.nodes.readiness import publishers_matched

DIAGNOSTICS_PERIOD_S = 600.0                     # sim time between routine diagnostics
CHANGE_PARAMS = {"watch_circle_lat_deg": "circle_lat_deg", "watch_circle_lon_deg": "circle_lon_deg",
                 "watch_circle_radius_m": "circle_radius_m", "seabed_depth_m": "seabed_depth_m",
                 "max_depth_m": "max_depth_m", "sleep_s": "sleep_s", "cycles": "cycles"}
# parameter -> (description, range): the changes `ros2 param set` makes between cycles
CHANGE_DESCRIPTIONS = {
    "watch_circle_lat_deg": ("watch circle centre latitude [deg]", (-90.0, 90.0)),
    "watch_circle_lon_deg": ("watch circle centre longitude [deg]", (-180.0, 180.0)),
    "watch_circle_radius_m": ("watch circle radius [m]", (0.0, None)),
    "seabed_depth_m": ("charted seabed depth at the mooring [m]", (0.0, None)),
    "max_depth_m": ("deepest the glider dives [m]", (0.0, None)),
    "sleep_s": ("time on the seabed between dives [s]", (0.0, None)),
    "cycles": ("dive cycles to run", (0, 2**31 - 1)),
}


class MissionNode(Node):
    is_controller = True          # a single-process graph ends when every controller is done

    def __init__(self, namespace: str = names.NAMESPACE):
        super().__init__("mission_node", namespace=namespace, parameter_overrides=SIM_TIME)
        describe_sim_time(self)
        mission_file = declare(self, "mission_file", "", "a Slocum mission (.mi, its mafiles/ beside "
                               "missions/) flown on the scenario's vehicle; empty: the scenario's mission")
        autostart = declare(self, "autostart", True,
                            "true: start the mission at once; false: on the mission/start service")
        self.slocum = SlocumMode(self, mission_file, autostart) if mission_file else None
        if self.slocum is None:
            self._virtual_mooring(autostart)
        self.fitted = self.slocum.fitted if self.slocum else self.ctl.fitted
        qos = names.reliable_qos()
        pub_qos = names.recorded_qos(RECORD_DEPTH)          # a late-matched recorder gets them
        self.cmd = {a: self.create_publisher(Float64, names.ACTUATOR_TOPICS[a][0], pub_qos)
                    for a in self.fitted}
        self.drop_pub = self.create_publisher(Float64, names.DROP_WEIGHT, pub_qos)
        self.states = LatchedState(self)        # mission/state and diagnostics: latched, none lost
        self.state_pub = self.states.publisher(String, names.MISSION_STATE)
        self.diag_pub = self.states.publisher(DiagnosticArray, names.MISSION_DIAGNOSTICS)
        self.ack_pub = self.create_publisher(Header, names.TICK_ACK, pub_qos)
        self.create_subscription(Float64, names.DEPTH, self._on_depth, qos)
        self.create_subscription(Imu, names.IMU, self._on_imu, qos)
        self.create_subscription(Range, names.ALTIMETER, self._on_altimeter, qos)
        self.create_subscription(NavSatFix, names.GPS_FIX, self._on_fix, qos)
        self.create_subscription(JointState, names.ACTUATORS, self._on_joints, qos)
        self.create_subscription(DiagnosticArray, names.POWER, self._on_power, qos)
        self.create_subscription(Bool, names.LEAK, self._on_leak, qos)
        self.create_subscription(DiagnosticArray, names.STATUS, self._on_status, qos)
        ctl = self.slocum or self.ctl
        for srv, handler in ((names.SRV_START, ctl.start), (names.SRV_ABORT, ctl.abort),
                             (names.SRV_PAUSE_AT_SURFACE, ctl.pause_at_surface)):
            self.create_service(Trigger, srv, lambda req, resp, h=handler: self._trigger(h, resp))
        self.depth_count = 0
        self.depth = math.nan
        self.attitude = (math.nan, math.nan, math.nan)
        self.imu_t = self.alt_t = -1.0
        self.altitude = math.nan
        self.fix: tuple[float, float] | None = None
        self.positions: dict[str, float] = {}
        self.power: dict[str, float] = {}
        self.leak = False
        self.pending: list[DiagnosticArray] = []
        self.ticks = 0
        self.last_state = ""
        self.next_diagnostics = 0.0
        self.over = False        # the mission has ended; `done` follows once that tick's state is out
        self.done = False
        self.ready = False
        self.create_timer(0.02, self._check_ready, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.slocum is not None and self.slocum.error:      # no tick needed to say so
            self.slocum.publish_state(0.0)

    def _virtual_mooring(self, autostart: bool) -> None:
        self.mission = load_mission(scenario_path_parameter(self, "missions/virtual_mooring.yaml"))
        cfg = self.mission.config
        self.ctl = MissionController(cfg, self.mission.scenario.vehicle, autostart=autostart)
        for param, field in CHANGE_PARAMS.items():         # values given in the params file apply
            value = getattr(cfg, field)                     # from the first surfacing on
            text, (low, high) = CHANGE_DESCRIPTIONS[param]
            if high is None:
                high = 2**31 - 1 if field == "cycles" else math.inf
            given = declare(self, param, int(value) if field == "cycles" else float(value),
                            f"{text}; a change applies when the glider next leaves the surface", low, high)
            if given != value:
                self.ctl.request_change(field, given)
        self.add_on_set_parameters_callback(self._on_params)

    def _check_ready(self) -> None:
        """No tick is answered before the commands reach the actuator nodes (and the recorder).
        Checked once the first tick is in: by then dynamics_node has seen the recorder (if any)."""
        if not self.ready and self.pending:
            own = [*self.cmd.values(), self.state_pub, self.diag_pub, self.ack_pub, self.drop_pub]
            publishers = {pub.topic_name: pub for pub in own}
            required = {pub.topic_name: f"{a}_node" for a, pub in self.cmd.items()}
            self.ready = publishers_matched(self, publishers, required)
            self._try_tick()

    # ---- inputs (never raise on a bad message) ---------------------------------------------------
    def _on_depth(self, msg: Float64) -> None:
        self.depth, self.depth_count = float(msg.data), self.depth_count + 1
        self._try_tick()

    def _on_imu(self, msg: Imu) -> None:
        self.attitude, self.imu_t = convert.attitude_from_imu(msg), convert.from_stamp(msg.header.stamp)
        self._try_tick()

    def _on_altimeter(self, msg: Range) -> None:
        r = float(msg.range)
        # REP-117: +inf = no echo
        self.altitude = r if math.isfinite(r) and 0.0 <= r <= msg.max_range else math.nan
        self.alt_t = convert.from_stamp(msg.header.stamp)
        self._try_tick()

    def _on_fix(self, msg: NavSatFix) -> None:
        if msg.status.status >= 0 and math.isfinite(msg.latitude) and math.isfinite(msg.longitude):
            self.fix = (float(msg.latitude), float(msg.longitude))

    def _on_joints(self, msg: JointState) -> None:
        reported, _ = convert.actuator_positions(msg)
        for name, position in reported.items():
            if name in self.fitted and math.isfinite(position):
                self.positions[name] = position

    def _on_power(self, msg: DiagnosticArray) -> None:
        try:
            for actuator, (power_w, _) in convert.power_from_status(msg).items():
                self.power[actuator] = power_w
        except ValueError as exc:
            self.get_logger().warning(f"ignoring malformed power status: {exc}")

    def _on_leak(self, msg: Bool) -> None:
        self.leak = self.leak or bool(msg.data)

    def _on_params(self, params) -> SetParametersResult:
        try:
            for p in params:
                if p.name in CHANGE_PARAMS:
                    self.ctl.request_change(CHANGE_PARAMS[p.name], p.value)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _trigger(self, handler, response):
        response.success, response.message = handler()
        self.get_logger().info(f"service: {response.message}")
        return response

    # ---- lockstep ---------------------------------------------------------------------------
    def _on_status(self, msg: DiagnosticArray) -> None:
        self.pending.append(msg)
        self._try_tick()

    def _try_tick(self) -> None:
        """Step once the tick's depth, IMU and altimeter messages have all arrived, and acknowledge
        it once its states are out (LatchedState.then: the next tick waits, the executor does not)."""
        while self.ready and self.pending and not self.states.busy:
            t = convert.from_stamp(self.pending[0].header.stamp)
            if self.depth_count <= self.ticks or self.imu_t < t - 1e-6 or self.alt_t < t - 1e-6:
                return
            self.pending.pop(0)
            self.ticks += 1
            self._step(t)
            if self.states.busy:          # a state waits for its readers: acknowledge once it is out
                self.states.then(lambda t=t: self._end_tick(t, resume=True))
                return
            self._end_tick(t)

    def _end_tick(self, t: float, resume: bool = False) -> None:
        self.ack_pub.publish(Header(stamp=convert.to_stamp(t), frame_id=node_id(self)))
        if self.over and not self.done:
            self.done = True
        if resume:
            self._try_tick()

    def _step(self, t: float) -> None:
        if self.over:            # mission over: still acknowledge, for the rest of a single-process fleet
            return
        roll, pitch, heading = self.attitude
        if self.slocum is not None:
            self.slocum.step(t)
            return
        obs = Observation(t=t, depth_m=self.depth, pitch_rad=pitch, roll_rad=roll, heading_rad=heading,
                          altitude_m=self.altitude, fix=self.fix, actuators=dict(self.positions),
                          power_w=sum(self.power.values()), leak=self.leak)
        self.fix = None
        for name, value in self.ctl.update(obs).items():
            if name == "drop_weight":
                self.drop_pub.publish(Float64(data=float(value)))
            else:
                self.cmd[name].publish(Float64(data=float(value)))
        if self.ctl.state != self.last_state or (self.ctl.done and not self.over):
            self._publish_state(t)
        elif t >= self.next_diagnostics:
            self._publish_diagnostics(t)
        if self.ctl.done and not self.over:
            self.get_logger().info(f"mission over: {self.ctl.state} {self.ctl.reason}")
            self.over = True

    def finish(self) -> None:
        """At shutdown: the states still waiting go out (run_nodes then lets the readers take them)."""
        self.states.finish()

    def _publish_state(self, t: float) -> None:
        ctl = self.ctl
        self.last_state = ctl.state
        self.states.publish(self.state_pub, String(data=self._state_text()))
        self._publish_diagnostics(t)
        self.get_logger().info(f"t = {t:.0f} s: {self._state_text()} at {self.depth:.1f} m")

    def _state_text(self) -> str:
        return self.ctl.state + (f": {self.ctl.reason}" if self.ctl.reason else "")

    def _publish_diagnostics(self, t: float) -> None:
        ctl, text = self.ctl, self._state_text()
        self.next_diagnostics = t + DIAGNOSTICS_PERIOD_S
        level = DiagnosticStatus.ERROR if ctl.reason else DiagnosticStatus.OK
        status = DiagnosticStatus(level=level, name="glider/mission", hardware_id="mission_node",
                                  message=text,
                                  values=[KeyValue(key=k, value=v) for k, v in ctl.diagnostics().items()])
        self.states.publish(self.diag_pub,
                            DiagnosticArray(header=Header(stamp=convert.to_stamp(t)), status=[status]))


class SlocumMode:
    """mission_node's Slocum mode: the node's latest readings go to glider_control.slocum's Frontseat at
    every tick, its commands to the actuator topics; mission/state is the active behaviour stack."""

    def __init__(self, node: MissionNode, mission_file: str, autostart: bool):
        self.node = node
        scenario = load_scenario(scenario_path_parameter(node, "scenarios/slocum_nsb3.yaml"))
        self.fitted = set(scenario.vehicle.actuators)
        if not {"pump", "battery"} <= self.fitted:
            raise ValueError(f"{scenario.source}: vehicle {scenario.vehicle.name} has no pump and battery "
                             "to fly a Slocum mission_file with (config/scenarios/slocum_nsb3.yaml has)")
        self.duration_s = declare(node, "mission_duration_s", 0.0, "sim time to fly the Slocum mission "
                                  "[s]; 0: until it ends (surface end_action quit, or an abort at the "
                                  "surface)",
                                  0.0, math.inf)
        start = declare(node, "start_time", 0.0, "m_present_time at sim time 0 [epoch s] (start_when "
                        "at a UTC time counts from it)", 0.0, math.inf)
        self.running = autostart
        self.error: str | None = None
        self.ended: str | None = None        # why the mission ended (the frontseat's reason or the duration)
        self.frontseat = None
        self.last_text = ""
        try:
            mission = read_mission(mission_file)
        except (MissionError, OSError) as exc:            # OSError names the file it could not read
            self.error = str(exc)
            node.get_logger().error(f"mission_file refused: {exc}")
            return
        env = scenario.environment
        self.frontseat = Frontseat(mission, scenario.vehicle, start, env.origin_lat_deg, env.origin_lon_deg)
        node.get_logger().info(f"Slocum mission {mission_file}: {len(mission.behaviors)} behaviours, "
                               f"u_cycle_time {self.frontseat.cycle_s:g} s")

    def text(self) -> str:
        if self.error:
            return f"error: {self.error}"
        if not self.running:
            return "slocum: waiting for mission/start"
        text = self.frontseat.state_text()
        return text if self.frontseat.done or not self.ended else f"{text} (done: {self.ended})"

    def step(self, t: float) -> None:
        node, fs = self.node, self.frontseat
        if fs is not None and self.running and not node.over:
            if node.fix is not None:
                fs.gps(*node.fix)
                node.fix = None
            roll, pitch, heading = node.attitude
            commands = fs.step(t, node.depth, node.altitude, roll, pitch, heading, node.positions)
            for name, value in (commands or {}).items():
                node.cmd[name].publish(Float64(data=float(value)))
            if fs.done or (self.duration_s > 0 and t >= self.duration_s):
                self.ended = fs.done or "mission_duration_s"     # mission/state says why, either way
                node.get_logger().info(f"t = {t:.0f} s: Slocum mission over: {self.ended}")
                node.over = True
        self.publish_state(t)

    def publish_state(self, t: float) -> None:
        text = self.text()
        if text == self.last_text:
            return
        self.last_text = text
        self.node.states.publish(self.node.state_pub, String(data=text))
        level = DiagnosticStatus.ERROR if self.error else DiagnosticStatus.OK
        status = DiagnosticStatus(level=level, name="glider/mission", hardware_id="mission_node",
                                  message=text)
        self.node.states.publish(self.node.diag_pub,
                                 DiagnosticArray(header=Header(stamp=convert.to_stamp(t)), status=[status]))
        self.node.get_logger().info(f"t = {t:.0f} s: {text} at {self.node.depth:.1f} m")

    def start(self) -> tuple[bool, str]:
        if self.error:
            return False, f"cannot start: {self.error}"
        was, self.running = self.running, True
        return True, "Slocum mission already running" if was else "Slocum mission started"

    def abort(self) -> tuple[bool, str]:
        if self.frontseat is None:
            return False, f"no mission to abort: {self.error}"
        if not any(b.name == "abend" for b in self.frontseat.ctl.behaviors):
            return False, "the mission has no abend behaviour to abort with"
        self.frontseat.ctl.aborted = self.frontseat.ctl.aborted or "mission/abort service"
        return True, f"Slocum mission aborted: {self.frontseat.ctl.aborted}"

    def pause_at_surface(self) -> tuple[bool, str]:
        return False, "a Slocum mission has no pause at the surface: its surface behaviours decide"


def main(argv=None) -> int:
    return run_nodes([MissionNode], argv)


if __name__ == "__main__":
    sys.exit(main())
