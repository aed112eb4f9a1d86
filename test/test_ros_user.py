"""The graph as a ROS 2 user meets it: the installed executables run exactly as `ros2 run glider_sim
<node> --ros-args ...` runs them (lib/glider_sim/<node>, the venv's python3 first on PATH, the
package found through AMENT_PREFIX_PATH, no source tree on PYTHONPATH), from a folder that is not
the source tree. Every process starts in its own process group and is ended with SIGINT to the group
(a terminal's Ctrl-C), then SIGKILL if it lingers."""
import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_graph_ros import RosClient

pytestmark = pytest.mark.ros
PREFIX = Path(sys.prefix)
PARAMS = PREFIX / "share/glider_sim/config/ros/mission.params.yaml"      # the installed one


def user_env(domain: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=str(PREFIX), PATH=f"{PREFIX / 'bin'}{os.pathsep}{env['PATH']}")
    return env


class Terminal:
    """`ros2 run glider_sim <node> <args>` in terminals of their own, in `cwd`."""

    def __init__(self, domain: int, cwd: Path):
        self.domain, self.cwd, self.procs = domain, cwd, {}

    def run(self, node: str, *args: str) -> subprocess.Popen:
        log = open(self.cwd / f"{node}.log", "w")
        self.procs[node] = subprocess.Popen([str(PREFIX / "lib/glider_sim" / node), *args],
                                            cwd=self.cwd, env=user_env(self.domain), stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)
        log.close()
        return self.procs[node]

    def log(self, node: str) -> str:
        return (self.cwd / f"{node}.log").read_text(errors="replace")

    def ctrl_c(self, node: str, timeout: float = 60.0) -> int:
        proc = self.procs[node]
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            return proc.wait()

    def close(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


@pytest.fixture
def terminal(request, tmp_path):
    term = Terminal(request.param, tmp_path / "elsewhere")
    term.cwd.mkdir()
    yield term
    term.close()


def _latched_states(client):
    """Subscribe the way `ros2 topic echo --qos-durability transient_local` does."""
    from std_msgs.msg import String

    from glider_msgs_py import names
    got = []
    client.node.create_subscription(String, names.MISSION_STATE, lambda m: got.append(m.data),
                                    names.latched_qos(10))
    return got


def _call(client, cli, request, timeout=30.0):
    future = cli.call_async(request)
    assert client.spin(timeout, until=future.done), "no answer from the service"
    return future.result()


@pytest.mark.parametrize("terminal", [81], indirect=True)
def test_the_readme_command_lines_start_a_paused_mission_change_the_circle_and_record(terminal):
    """README "Running the nodes yourself": the installed params file from another folder, a paused
    mission (-p autostart:=false beats the file's autostart: true), a watch circle set on the command
    line and changed with `ros2 param set`, a recorder; a late subscriber gets the current state at
    once (latched, depth 1), and the bag holds every state."""
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger

    from glider_msgs_py import names
    from glider_msgs_py.bag import mcap_readable, read_metadata
    p = ["--ros-args", "--params-file", str(PARAMS)]
    terminal.run("recorder_node", *p, "-p", "output:=mission_bag")
    for node in ("pump_node", "battery_node", "roll_mass_node"):
        terminal.run(node, *p)
    terminal.run("mission_node", *p, "-p", "autostart:=false", "-p", "watch_circle_lat_deg:=34.01")
    terminal.run("dynamics_node", *p)
    client = RosClient(81)
    try:
        start = client.node.create_client(Trigger, names.SRV_START)
        get = client.node.create_client(GetParameters, "mission_node/get_parameters")
        set_ = client.node.create_client(SetParameters, "mission_node/set_parameters")
        assert client.spin(90, until=lambda: start.service_is_ready() and set_.service_is_ready()), \
            terminal.log("mission_node")
        early = _latched_states(client)
        assert client.spin(60, until=lambda: early), terminal.log("mission_node")
        client.spin(2.0)
        assert early == ["IDLE"]                                   # paused: waiting for /start
        value = _call(client, get, GetParameters.Request(names=["watch_circle_lat_deg", "autostart"]))
        assert [v.double_value for v in value.values[:1]] == [34.01] and not value.values[1].bool_value
        reply = _call(client, set_, SetParameters.Request(
            parameters=[Parameter("watch_circle_radius_m", value=2000.0).to_parameter_msg()]))
        assert reply.results[0].successful
        assert _call(client, start, Trigger.Request()).success
        assert client.spin(120, until=lambda: "DIVE" in early), \
            (early, terminal.log("mission_node")[-3000:], terminal.log("dynamics_node")[-3000:])
        current = len(early) - 1
        late = _latched_states(client)                             # a late `ros2 topic echo`
        assert client.spin(10, until=lambda: late), early
        assert late[0] in early[current:], (late, early)           # the current state, not the first
    finally:
        client.close()
        for node in ("dynamics_node", "mission_node", "pump_node", "battery_node", "roll_mass_node"):
            assert terminal.ctrl_c(node) == 0, terminal.log(node)
        assert terminal.ctrl_c("recorder_node") == 0, terminal.log("recorder_node")
    bag = terminal.cwd / "mission_bag"                             # relative to where it was started
    assert mcap_readable(next(bag.glob("*.mcap")))
    topics = {e["topic_metadata"]["name"]: e["message_count"]
              for e in read_metadata(bag)["topics_with_message_count"]}
    assert topics["/glider/tick_ack"] > 500 and topics["/glider/mission/state"] >= 3   # IDLE PRE_DIVE DIVE


@pytest.mark.parametrize("terminal", [82], indirect=True)
def test_dynamics_node_alone_says_what_it_waits_for_then_simulates(terminal):
    """`ros2 run glider_sim dynamics_node` with nothing else: it names the nodes it waits for and how
    to start them; after actuator_wait_s (10 s) it runs them on the engine's emulators, and /clock,
    odometry, depth and the IMU move."""
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64

    from glider_msgs_py import names
    client = RosClient(82)
    got = {"clock": [], "odom": 0, "depth": [], "imu": 0}
    qos = names.reliable_qos()
    client.node.create_subscription(Clock, names.CLOCK, lambda m: got["clock"].append(m.clock.sec), qos)
    client.node.create_subscription(Odometry, names.ODOM, lambda m: got.update(odom=got["odom"] + 1), qos)
    client.node.create_subscription(Float64, names.DEPTH, lambda m: got["depth"].append(m.data), qos)
    client.node.create_subscription(Imu, names.IMU, lambda m: got.update(imu=got["imu"] + 1), qos)
    terminal.run("dynamics_node")
    started = time.monotonic()
    try:
        assert client.spin(60, until=lambda: "waiting for actuator nodes" in terminal.log("dynamics_node"))
        log = terminal.log("dynamics_node")
        for node in ("pump_node", "battery_node", "roll_mass_node"):
            assert f"ros2 run glider_sim {node}" in log
        assert client.spin(90, until=lambda: got["clock"] and max(got["clock"]) >= 100)
        assert time.monotonic() - started >= 10.0                 # it waited actuator_wait_s first
        assert "on the engine's own emulators (no node answered within 10 s)" in terminal.log("dynamics_node")
        assert got["odom"] >= 100 and got["imu"] >= 100 and len(got["depth"]) >= 100
        assert all(d < 2.0 for d in got["depth"])                 # Tsukuyomi floats at its initial pump
    finally:
        client.close()
        assert terminal.ctrl_c("dynamics_node") == 0, terminal.log("dynamics_node")


@pytest.mark.parametrize("terminal", [83], indirect=True)
def test_a_missing_scenario_names_the_folders_searched(terminal):
    proc = terminal.run("pump_node", "--ros-args", "--params-file", str(PARAMS),
                        "-p", "scenario:=nowhere.yaml")
    assert proc.wait(60) == 2
    log = terminal.log("pump_node")
    assert "nowhere.yaml" in log and "not found; searched" in log
    for folder in (PARAMS.parent, terminal.cwd, PREFIX / "share/glider_sim/config/missions"):
        assert str(folder) in log, folder


@pytest.mark.parametrize("terminal", [91], indirect=True)
def test_dynamics_node_waits_until_the_recorder_reads_clock_too(terminal):
    """With wait_for_recorder, t = 0 waits until the recorder subscribes to /clock as well as to the
    sensors: it times an unstamped message (depth) by the /clock sent before it. A recorder that
    subscribed to depth first logged two depths at one tick. Here a test node under the recorder's
    reader name subscribes to every topic dynamics_node offers but /clock, with the durability each
    writer offers, and reports what its readers matched as recorder_node does (/recorder/matched);
    then it subscribes to /clock too."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from glider_msgs_py import names
    from glider_msgs_py.bag import message_class
    client = RosClient(91)
    reader = client.rclpy.create_node(names.RECORDER_READER, context=client.ctx)
    client.executor.add_node(reader)
    matched = reader.create_publisher(DiagnosticArray, names.RECORDER_MATCHED, names.latched_qos())
    statuses = []
    client.node.create_subscription(DiagnosticArray, names.STATUS, statuses.append, names.reliable_qos(100))
    terminal.run("dynamics_node", "--ros-args", "-p", "wait_for_recorder:=true",
                 "-p", "internal_actuators:=true")
    subscribed = {}

    def report_matched() -> None:
        values = [KeyValue(key=t, value=str(sub.get_publisher_count())) for t, sub in subscribed.items()]
        matched.publish(DiagnosticArray(status=[DiagnosticStatus(values=values)]))

    def subscribe_all_but_clock() -> bool:
        for topic, types in reader.get_topic_names_and_types():
            offered = [i.qos_profile for i in reader.get_publishers_info_by_topic(topic)
                       if i.node_name == "dynamics_node"]
            skipped = (names.CLOCK, "/rosout", "/parameter_events", *subscribed)
            if offered and topic not in skipped:
                qos = names.reliable_qos(100)
                if offered[0].reliability == ReliabilityPolicy.BEST_EFFORT:
                    qos.reliability = ReliabilityPolicy.BEST_EFFORT
                if offered[0].durability == DurabilityPolicy.TRANSIENT_LOCAL:
                    qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
                subscribed[topic] = reader.create_subscription(message_class(types[0]), topic,
                                                               lambda _m: None, qos)
        report_matched()
        return {names.full_name(t) for t in (names.STATUS, names.DEPTH, names.ACTUATORS)} <= set(subscribed)
    try:
        assert client.spin(60, until=subscribe_all_but_clock), sorted(subscribed)
        # still subscribing to any topic offered late: only /clock is left out
        assert not client.spin(6, until=lambda: subscribe_all_but_clock() and statuses), \
            terminal.log("dynamics_node")
        assert "waiting for the recorder (wait_for_recorder is true)" in terminal.log("dynamics_node")
        subscribed[names.CLOCK] = reader.create_subscription(Clock, names.CLOCK, lambda _m: None,
                                                             names.reliable_qos(100))
        assert client.spin(30, until=lambda: report_matched() or statuses), terminal.log("dynamics_node")
        assert statuses[0].header.stamp.sec == 0 == statuses[0].header.stamp.nanosec      # t = 0 first
    finally:
        client.executor.remove_node(reader)
        reader.destroy_node()
        client.close()
        assert terminal.ctrl_c("dynamics_node") == 0, terminal.log("dynamics_node")
