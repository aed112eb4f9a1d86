"""Running rclpy nodes: our own SIGINT/SIGTERM handling so that every node can finalize its work."""
from __future__ import annotations

import faulthandler
import math
import signal
import sys
import threading
import time
from collections import deque
from typing import Callable, Iterable

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from glider_msgs_py import names
from glider_sim.config import ConfigError
from glider_sim.engine.scenario import load_scenario
from glider_sim.ros import convert
from glider_sim.ros.lockstep import ACK_TIMEOUT_S, RECORD_DEPTH, RECORDER_WINDOW_TICKS  # noqa: F401
from glider_sim.ros.resources import find_scenario

SIM_TIME = [Parameter("use_sim_time", Parameter.Type.BOOL, True)]
PARAMETER_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
                   float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}
POWER_PERIOD_S = 10.0    # an actuator's power is published on change, else this often (sim time)


def node_id(node) -> str:
    """The node's fully qualified name without its leading slash ('mission_node' in the root
    namespace, 'glider1/mission_node' in a fleet): how it signs its tick acknowledgements."""
    return node.get_fully_qualified_name().lstrip("/")


class NodeConfigError(RuntimeError):
    """A node's parameters are missing or have the wrong type; the message names them."""


ROS_ARGV: list[str] = []           # the command line run_nodes was given (params files)


def params_file_list(argv) -> list[str]:
    """The --params-file arguments of a ROS command line."""
    argv = list(argv or [])
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == "--params-file"]


def params_files(argv) -> str:
    """The --params-file arguments of a ROS command line, for error messages."""
    return ", ".join(params_file_list(argv)) or "<command line>"


def descriptor(description: str, default, low=None, high=None,
               dynamic_typing: bool = False) -> ParameterDescriptor:
    """What `ros2 param describe` shows of a parameter (rcl_interfaces/ParameterDescriptor): its
    description, its type (that of `default`) and, where it has one, its range [low, high]."""
    kind = (ParameterType.PARAMETER_STRING_ARRAY if isinstance(default, (list, tuple))
            else PARAMETER_TYPES[type(default)])
    out = ParameterDescriptor(description=description, type=kind, dynamic_typing=dynamic_typing)
    if low is not None or high is not None:
        if kind == ParameterType.PARAMETER_INTEGER:
            out.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=1)]
        else:
            out.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if low is None else float(low),
                to_value=math.inf if high is None else float(high), step=0.0)]
    return out


def declare(node, name: str, default, description: str, low=None, high=None):
    """Declare a parameter with its descriptor (`descriptor`); a value of the wrong type or out of
    range in the params file becomes a clear error that names the parameter."""
    try:
        return node.declare_parameter(name, default, descriptor(description, default, low, high)).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        raise NodeConfigError(f"{node.get_name()}: parameter '{name}' has the wrong type (expected "
                              f"{type(default).__name__}) or is out of range: {exc}") from None


def describe_sim_time(node) -> None:
    """rclpy declares `use_sim_time` itself, without a description: give it one."""
    node.set_descriptor("use_sim_time", ParameterDescriptor(
        description="true: the node's clock follows /clock (the graph's simulation time)",
        type=ParameterType.PARAMETER_BOOL))


def scenario_path_parameter(node, default: str) -> str:
    """The file named by the node's 'scenario' parameter (`default` when unset), found as
    glider_sim.ros.resources.find_scenario does: relative to the --params-file's folder, the current
    folder, or the package's config, or by name."""
    value = declare(node, "scenario", "", "scenario (or mission) YAML: a path, found from the "
                    "--params-file's folder, the current folder or the package's config, or a name; "
                    f"empty: {default}") or default
    return str(find_scenario(value, params_file_list(ROS_ARGV or sys.argv)))


def scenario_parameter(node):
    """Load the scenario named by the 'scenario' parameter (vehicle, environment, initial state)."""
    return load_scenario(scenario_path_parameter(node, "scenarios/virtual_mooring_24h.yaml"))


STATE_ACK_TIMEOUT_S = 5.0     # wall time a state message waits for every reader to have the last one
STATE_POLL_S = 0.002          # wall time between checks of the readers' acknowledgements while one waits


class LatchedState:
    """A node's latched state writers (names.latched_qos(): transient local, depth 1, so a late
    subscriber gets the current state) that lose no state and never wait inside a callback.

    A reliable keep-last writer drops its oldest message when a new one comes, even for a reader
    that has not acknowledged it yet (the recorder, which may lag behind). So `publish` queues a
    state, and it goes out once every reader has acknowledged the one before it on that writer
    (asked without waiting), or after STATE_ACK_TIMEOUT_S (a reader that is gone). `then(fn)` runs
    `fn` (the node's tick acknowledgement) once every queue is out: until then the lockstep graph
    waits for the tick, while the executor serves the other callbacks; a steady timer polls the
    acknowledgements only while something waits."""

    def __init__(self, node, poll_s: float = STATE_POLL_S):
        self.node = node
        self.queues: dict = {}                     # publisher -> deque of waiting messages
        self.head_since: dict = {}                 # publisher -> when its first waiting message came up
        self.held: list[Callable[[], None]] = []
        self.timer = node.create_timer(poll_s, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.timer.cancel()

    def publisher(self, msg_type, topic: str):
        pub = self.node.create_publisher(msg_type, topic, names.latched_qos())
        self.queues[pub] = deque()
        return pub

    @property
    def busy(self) -> bool:
        """A state or a held callback is still waiting."""
        return bool(self.held) or any(self.queues.values())

    def publish(self, pub, msg) -> None:
        queue = self.queues[pub]
        if not queue:
            self.head_since[pub] = time.monotonic()
        queue.append(msg)
        if not self._flush():
            self.timer.reset()

    def then(self, fn: Callable[[], None]) -> bool:
        """Run `fn` now if nothing waits (True), else once every queued state is out (False)."""
        if not self.busy:
            fn()
            return True
        self.held.append(fn)
        self.timer.reset()
        return False

    def _flush(self, force: bool = False) -> bool:
        """Publish every waiting state whose writer has all acknowledgements in (each after its
        timeout, or all with `force`); True when no state waits any more."""
        now = time.monotonic()
        for pub, queue in self.queues.items():
            while queue:
                acked = pub.wait_for_all_acked(Duration(nanoseconds=0))
                late = now - self.head_since[pub] >= STATE_ACK_TIMEOUT_S
                if not (acked or late or force):
                    break
                if not acked:
                    print(f"{pub.topic_name}: not every reader has the previous state after "
                          f"{now - self.head_since[pub]:.1f} s", file=sys.stderr)
                pub.publish(queue.popleft())
                self.head_since[pub] = now
        return not any(self.queues.values())

    def _poll(self) -> None:
        if not self._flush():
            return
        self.timer.cancel()
        held, self.held = self.held, []
        for fn in held:
            fn()

    def finish(self) -> None:
        """At shutdown: publish what still waits (run_nodes then lets the readers take it)."""
        self.timer.cancel()
        self._flush(force=True)
        held, self.held = self.held, []
        for fn in held:
            fn()


SHUTDOWN_REPORT_S = 5.0       # after the readers' wait: a shutdown still running logs its stacks


def _wait_for_acks(node, deadline: float) -> None:
    """Before a node goes, let every reliable reader (the recorder, which may lag behind) take
    what the node published: its history goes with it. Bounded by `deadline` (monotonic)."""
    for pub in list(node.publishers):
        left = deadline - time.monotonic()
        try:
            if left <= 0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                print(f"{node.get_name()}: {pub.topic_name}: not every subscriber took all messages "
                      f"within {ACK_TIMEOUT_S:.0f} s", file=sys.stderr)
                return
        except Exception:                          # publisher already gone
            continue


def run_nodes(factories: Iterable[Callable[[], object]], argv=None) -> int:
    """Init rclpy, build the nodes, spin them in one executor until a signal or until a node sets
    `done` (of the controllers, `is_controller`: all); then call each node's `finish()` (if any,
    in reverse order) before shutdown. Returns the exit code."""
    ROS_ARGV[:] = list(argv if argv is not None else sys.argv)
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def report_hang_later() -> None:
        """From the first stop on: a shutdown that hangs prints every thread's stack to the log
        before the launcher's SIGKILL."""
        if not stop.is_set():
            stop.set()
            faulthandler.dump_traceback_later(ACK_TIMEOUT_S + SHUTDOWN_REPORT_S)

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: report_hang_later())
    nodes = []
    executor = None
    code = 0
    try:
        try:
            nodes = [factory() for factory in factories]
        except Exception as exc:                     # bad parameters or config: say which, exit 2
            if not isinstance(exc, (NodeConfigError, ConfigError, ValueError)):
                raise
            print(f"error ({params_files(argv if argv is not None else sys.argv)}): {exc}", file=sys.stderr)
            return 2
        executor = EventsExecutor()              # rclpy's event queue: ~6x the SingleThreadedExecutor here
        for node in nodes:
            executor.add_node(node)
        # a loop of spin_once() would run this Python loop once per event (per message: ~12 a tick);
        # the executor's own loop runs them all, and a wall-time timer ends it on a signal or
        # when a node is done (its timeout alone does not: it only counts while idle)
        finished = Future()

        controllers = [n for n in nodes if getattr(n, "is_controller", False)]
        others = [n for n in nodes if not getattr(n, "is_controller", False)]

        def check() -> None:
            """Done: a signal, any other node done (the schedule's end), or every controller done
            (a fleet's missions end one by one)."""
            if stop.is_set() or not rclpy.ok() or any(getattr(n, "done", False) for n in others) \
                    or (controllers and all(n.done for n in controllers)):
                finished.set_result(True)

        nodes[0].create_timer(0.05, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        while not finished.done() and rclpy.ok():
            executor.spin_until_future_complete(finished, timeout_sec=1.0)
    except KeyboardInterrupt:
        pass
    finally:
        report_hang_later()
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for node in reversed(nodes):             # last built, first finished: a recorder built
            finish = getattr(node, "finish", None)   # first takes what the others send at finish
            if finish is not None:
                try:
                    finish()
                except Exception as exc:          # finishing must not stop the others finishing
                    print(f"{node.get_name()}: finish failed: {exc}")
                    code = 1
            _wait_for_acks(node, deadline)
            if executor is not None:              # Jazzy: remove a node from its executor first
                executor.remove_node(node)
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
    return code


class ActuatorReporter:
    """Publishes one actuator emulator's report: its JointState (position as the vehicle reports it,
    velocity, hydraulic effort; the wingtip adds its true deflection as `wingtip_actual_deg`) and
    its power, on change or every POWER_PERIOD_S. Used by the actuator nodes and by dynamics_node
    for the actuators it runs itself."""

    def __init__(self, name: str, actuator, joint_pub, power_pub):
        self.name, self.act = name, actuator
        self.joint = names.ACTUATOR_TOPICS[name][1]
        self.joint_pub, self.power_pub = joint_pub, power_pub
        self.piston_area = getattr(actuator, "piston_area_m2", 0.0)
        self.last_power = None
        self.next_power_t = 0.0

    def publish(self, t: float, pressure_pa: float) -> None:
        act = self.act
        joints, positions, velocities = [self.joint], [act.position], [act.velocity]
        efforts = [pressure_pa * self.piston_area]               # hydraulic load [N] (pump only)
        if self.name == "wingtip":                                # open loop: the true deflection too
            joints.append(convert.actual_joint(self.joint))
            positions.append(act.actual)
            velocities.append(act.velocity)
            efforts.append(0.0)
        self.joint_pub.publish(convert.joint_state(joints, positions, velocities, efforts, t))
        if act.power_w != self.last_power or t >= self.next_power_t:
            self.power_pub.publish(convert.power_status(self.name, act.power_w, act.energy_j, t))
            self.last_power = act.power_w
            self.next_power_t = t + POWER_PERIOD_S
