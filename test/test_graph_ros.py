"""The ROS 2 graph on real rclpy and Fast DDS (loopback): layout, robustness, lockstep runs, bags."""
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosgraph import ROOT, RosClient, ros_env, signal_group, spawn, stop

YO = ROOT / "config/scenarios/slocum_yo.yaml"
EXECUTABLES = ("dynamics_node", "pump_node", "battery_node", "wingtip_node", "roll_mass_node",
               "schedule_node", "recorder_node", "bag_player")
pytestmark = pytest.mark.ros


def params_file(tmp_path, scenario=YO, extra: str = "") -> Path:
    text = (ROOT / "config/ros/graph.params.yaml").read_text()
    text = text.replace("../scenarios/virtual_mooring_24h.yaml", str(scenario))
    path = tmp_path / "graph.params.yaml"
    path.write_text(text + extra)
    return path


# ---------------------------------------------------------------- ros2 run layout
def test_ros2_run_layout_is_installed():
    """What ros2cli resolves for `ros2 run glider_sim <node>`, checked through ament_index."""
    os.environ["AMENT_PREFIX_PATH"] = sys.prefix + os.pathsep + os.environ.get("AMENT_PREFIX_PATH", "")
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    prefix = Path(get_package_prefix("glider_sim"))
    assert prefix.resolve() == Path(sys.prefix).resolve()
    share = Path(get_package_share_directory("glider_sim"))
    assert (share / "package.xml").is_file()
    assert (prefix / "share/ament_index/resource_index/packages/glider_sim").is_file()
    assert (share / "launch/glider_graph.launch.py").is_file()
    assert (share / "config/ros/graph.params.yaml").is_file()
    for exe in EXECUTABLES:
        path = prefix / "lib/glider_sim" / exe
        assert path.is_file(), path
        assert os.access(path, os.X_OK), f"{path} is not executable"
        assert path.read_text().startswith("#!/usr/bin/env python3")


def test_installed_executable_starts_a_node(tmp_path):
    """lib/glider_sim/pump_node runs (with the venv's python3 first on PATH, as after activation)."""
    exe = Path(sys.prefix) / "lib/glider_sim/pump_node"
    env = ros_env(41)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env["PATH"]
    proc = spawn([str(exe), "--ros-args", "-p", f"scenario:={YO}"], env=env,
                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    client = RosClient(41)
    try:
        assert client.spin(30, until=lambda: client.node.count_subscribers("/glider/pump/cmd") > 0)
    finally:
        client.close()
        stop(proc)
    assert proc.returncode == 0, proc.stdout.read()


# ---------------------------------------------------------------- robustness
def test_actuator_node_survives_nan_inf_and_out_of_range_commands():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from glider_msgs_py import names
    from glider_sim.ros import convert
    domain = 42
    proc = spawn([sys.executable, "-m", "glider_sim.ros.nodes.actuator_node", "pump", "--ros-args",
                  "-p", f"scenario:={YO}"], env=ros_env(domain), stdout=subprocess.PIPE,
                 stderr=subprocess.STDOUT, text=True)
    client = RosClient(domain)
    qos = names.reliable_qos()
    joints = []
    try:
        cmd = client.node.create_publisher(Float64, "/glider/pump/cmd", qos)
        clock = client.node.create_publisher(Clock, names.CLOCK, qos)
        client.node.create_subscription(JointState, names.ACTUATORS, lambda m: joints.append(m), qos)
        assert client.spin(30, until=lambda: cmd.get_subscription_count() > 0
                           and clock.get_subscription_count() > 0)
        t = [0.0]

        def tick(n):
            for _ in range(n):
                clock.publish(convert.clock(t[0]))
                t[0] += 1.0
                client.spin(0.02)

        def position():
            return convert.joints_from_joint_state(joints[-1])["pump_cc"][0]

        cmd.publish(Float64(data=100.0))
        client.spin(0.3)
        tick(30)                                   # 20 cc/s at the surface: reaches 100 cc
        client.spin(0.5)
        assert position() == pytest.approx(100.0)
        for bad in (math.nan, math.inf, -math.inf):
            cmd.publish(Float64(data=bad))
        client.spin(0.3)
        tick(5)
        client.spin(0.5)
        assert proc.poll() is None, "node died on a NaN/inf command"
        assert position() == pytest.approx(100.0)   # last good command kept
        cmd.publish(Float64(data=1e6))
        client.spin(0.3)
        tick(30)
        client.spin(0.5)
        assert position() == pytest.approx(250.0)   # clamped to the vehicle's max_cc
    finally:
        client.close()
        stop(proc)
    log = proc.stdout.read()
    assert "rejected command nan" in log and "clamped to 250.0" in log


HANGING_SHUTDOWN = """
import sys, time
import rclpy.node
from glider_sim.ros.nodes import common
common.ACK_TIMEOUT_S = 0.5                     # the readers' wait; the stacks come 5 s after it
class Stuck(rclpy.node.Node):
    def __init__(self):
        super().__init__("stuck_node")
        print("spinning", flush=True)
    def finish(self):
        time.sleep(120)                        # a shutdown that never ends
sys.exit(common.run_nodes([Stuck]))
"""


def test_a_node_whose_shutdown_hangs_logs_its_stacks_before_the_launcher_kills_it(tmp_path):
    """run_nodes arms faulthandler at the first Ctrl-C: a node still shutting down ACK_TIMEOUT_S +
    SHUTDOWN_REPORT_S later prints every thread's stack to its log, before the launcher's SIGKILL
    (STOP_TIMEOUT_S after SIGINT). A CI run (2026-12-19) lost a node that way with nothing in its log."""
    from glider_sim.ros.launcher import STOP_TIMEOUT_S
    from glider_sim.ros.nodes.common import ACK_TIMEOUT_S, SHUTDOWN_REPORT_S
    assert ACK_TIMEOUT_S + SHUTDOWN_REPORT_S < STOP_TIMEOUT_S
    log_path = tmp_path / "stuck.log"
    with open(log_path, "w") as log:
        proc = spawn([sys.executable, "-c", HANGING_SHUTDOWN], env=ros_env(89), stdout=log,
                     stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while "spinning" not in log_path.read_text() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert "spinning" in log_path.read_text(), log_path.read_text()
        signal_group(proc, signal.SIGINT)
        sent = time.monotonic()
        while "in finish" not in log_path.read_text() and time.monotonic() - sent < 30:
            time.sleep(0.1)
        text = log_path.read_text()
        assert "Timeout (" in text and "in finish" in text and "in run_nodes" in text, text
        assert proc.poll() is None                  # still hung: the stacks came before any kill
    finally:
        stop(proc)


def test_failed_nodes_names_each_node_that_did_not_exit_cleanly_with_its_log_end(tmp_path):
    from glider_sim.ros.launcher import failed_nodes
    (tmp_path / "glider1_pump_node.log").write_text("".join(f"line {k}\n" for k in range(100)))
    (tmp_path / "dynamics_node.log").write_text("fine\n")
    result = {"exit_codes": {"glider1/pump_node": -9, "dynamics_node": 0}, "logs": str(tmp_path)}
    text = failed_nodes(result)
    assert text.startswith("glider1/pump_node exited with -9") and "dynamics_node" not in text
    assert text.endswith("line 99") and "line 60" in text and "line 59" not in text     # the last 40
    assert failed_nodes({"exit_codes": {"dynamics_node": 0}, "logs": str(tmp_path)}) == ""


def test_wrongly_typed_params_yaml_is_refused_naming_parameter_and_file(tmp_path):
    bad = params_file(tmp_path)
    bad.write_text(bad.read_text().replace("real_time_factor: 0.0", "real_time_factor: fast"))
    proc = subprocess.run([sys.executable, "-m", "glider_sim.ros.nodes.dynamics_node", "--ros-args",
                           "--params-file", str(bad), "-p", f"scenario:={YO}"],
                          env=ros_env(43), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "real_time_factor" in proc.stderr and "graph.params.yaml" in proc.stderr
    bad.write_text(params_file(tmp_path).read_text().replace(str(YO), str(tmp_path / "missing.yaml")))
    proc = subprocess.run([sys.executable, "-m", "glider_sim.ros.nodes.schedule_node", "--ros-args",
                           "--params-file", str(bad)], env=ros_env(43), capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2 and "missing.yaml" in proc.stderr


# ---------------------------------------------------------------- lockstep runs through the graph
def engine_trajectory(scenario_path=YO) -> dict:
    """The same scenario on the in-process engine, sampled every step: t -> (depth, pitch)."""
    from glider_sim.engine.scenario import ScenarioRunner, load_scenario
    runner = ScenarioRunner(load_scenario(scenario_path), record=False)
    sim = runner.sim
    runner._fire()
    out = {0: (float(sim.x[2]), float(sim.x[4]))}
    while not runner.schedule.finished:
        sim.step(1.0)
        runner._fire()
        out[round(sim.t)] = (float(sim.x[2]), float(sim.x[4]))
    return out


def run_graph(tmp_path, domain, single_process):
    from glider_sim.ros.launcher import failed_nodes, launch
    out = tmp_path / "bag"
    result = launch(params_file(tmp_path), out, single_process=single_process, timeout_s=240,
                    env={"ROS_DOMAIN_ID": str(domain)})
    assert not failed_nodes(result), failed_nodes(result)
    return out


@pytest.fixture(scope="module")
def multi_process_bag(tmp_path_factory):
    return run_graph(tmp_path_factory.mktemp("multi"), 44, single_process=False)


def graph_trajectory(bag) -> dict:
    from glider_msgs_py.bag import decode_bag
    from glider_sim.ros import convert
    out = {}
    for topic, _, _, msg in decode_bag(bag):
        if topic == "/glider/odom":
            s = convert.state_from_odometry(msg)
            out[round(convert.from_stamp(msg.header.stamp))] = (s["depth_m"], s["pitch_rad"])
    return out


def assert_matches_engine(bag):
    engine, graph = engine_trajectory(), graph_trajectory(bag)
    assert set(engine) <= set(graph)                      # every engine tick is in the bag: lockstep
    max_depth = max(d for d, _ in engine.values())
    assert max_depth > 60.0
    for t, (depth, pitch) in engine.items():
        assert abs(graph[t][0] - depth) <= 0.01 * max_depth, t
        assert abs(math.degrees(graph[t][1] - pitch)) <= 2.0, t


def test_multi_process_graph_bag_decodes_and_matches_engine(multi_process_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from glider_msgs_py.bag import read_metadata
    counts = {}
    with open(next(multi_process_bag.glob("*.mcap")), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for topic in ("/clock", "/glider/odom", "/glider/imu", "/glider/depth", "/glider/pressure",
                  "/glider/altimeter", "/glider/actuators", "/glider/power", "/glider/status",
                  "/glider/pump/cmd", "/glider/battery/cmd", "/glider/mission/state"):
        assert counts.get(topic, 0) > 0, topic
    meta = read_metadata(multi_process_bag)
    assert meta["message_count"] == sum(counts.values())           # SIGINT left a complete bag
    assert_matches_engine(multi_process_bag)


def actuator_nodes(scenario_path=YO) -> int:
    from glider_sim.engine.scenario import load_scenario
    return len(load_scenario(scenario_path).vehicle.actuators)


def test_multi_process_bag_holds_every_lockstep_message_once(multi_process_bag):
    """Every tick up to the last acknowledged one is in the bag exactly once on each per-tick
    topic (the unstamped depth at its tick's sim time): no message was lost to a recorder that
    subscribed late or fell behind."""
    from glider_msgs_py.bag import read_bag, stamp_ns
    from glider_sim.ros.lockstep import lockstep_gaps
    acks = [stamp_ns(d) for topic, _, _, d in read_bag(multi_process_bag) if topic == "/glider/tick_ack"]
    assert max(acks) > 500e9                                  # the whole yo, not a stub run
    assert lockstep_gaps(multi_process_bag, actuators=actuator_nodes()) == {}


def test_only_clock_and_the_sensors_have_volatile_writers(multi_process_bag):
    """As the bag's offered QoS shows: /clock and the sensors are volatile (a late subscriber gets the
    current message), every other writer is transient local (names.recorded_qos, latched_qos), so a
    reader whose side of the match comes late still gets what it sent; the bag is complete either way
    (test_multi_process_bag_holds_every_lockstep_message_once)."""
    from glider_msgs_py import names
    from glider_msgs_py.bag import bag_topics
    from glider_sim.ros.lockstep import volatile_writers
    topics = set(bag_topics(multi_process_bag))
    assert {"/clock", "/glider/tick_ack", "/glider/pump/cmd", "/glider/imu", "/glider/actuators"} <= topics
    volatile = {names.full_name(t) for t in names.VOLATILE_TOPICS} & topics
    assert {"/clock", "/glider/odom", "/glider/imu", "/glider/depth", "/glider/status"} <= volatile
    assert volatile_writers(multi_process_bag) == {t: ["volatile"] for t in volatile}


def test_lockstep_check_finds_a_lost_tick(multi_process_bag, tmp_path):
    """The completeness check itself: the same bag with one IMU message and one joint state
    left out is reported, with the tick."""
    from glider_msgs_py.bag import BagWriter, bag_topics, read_bag, stamp_ns
    from glider_sim.ros.lockstep import lockstep_gaps
    writer = BagWriter(tmp_path / "holed")
    for topic, type_name in bag_topics(multi_process_bag).items():
        writer.add_topic(topic, type_name)
    dropped = set()
    for topic, _type, log_ns, data in read_bag(multi_process_bag):
        if topic in ("/glider/imu", "/glider/actuators") and stamp_ns(data) == 300_000_000_000 \
                and topic not in dropped:
            dropped.add(topic)
            continue
        writer.write(topic, data, log_ns)
    writer.close()
    gaps = lockstep_gaps(tmp_path / "holed", actuators=actuator_nodes())
    assert gaps == {"/glider/imu": {"missing": 1, "duplicated": 0, "first_s": 300.0},
                    "/glider/actuators": {"missing": 1, "duplicated": 0, "first_s": 300.0}}


def one_yo(tmp_path) -> Path:
    """slocum_yo.yaml with one yo instead of two (about 520 s of sim time)."""
    import yaml

    from glider_sim.engine.vehicle import config_path
    data = yaml.safe_load(YO.read_text())
    data["cycles"] = 1
    data["vehicle"] = str(config_path(f"vehicles/{data['vehicle']}"))
    path = tmp_path / "one_yo.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_real_time_factor_paces_the_graph(tmp_path):
    """real_time_factor = 50: no tick starts before its wall-clock time, so one yo of about 520 s
    takes at least 520 / 50 s (unpaced it takes about 5 s with start-up), and the paced graph does
    not stall either; the bag is still complete."""
    from glider_msgs_py.bag import read_bag, stamp_ns
    from glider_sim.ros.launcher import failed_nodes, launch
    from glider_sim.ros.lockstep import lockstep_gaps
    path = params_file(tmp_path, scenario=one_yo(tmp_path))
    path.write_text(path.read_text().replace("real_time_factor: 0.0", "real_time_factor: 50.0"))
    result = launch(path, tmp_path / "bag", timeout_s=240, env={"ROS_DOMAIN_ID": "47"})
    assert not failed_nodes(result), failed_nodes(result)
    acks = [stamp_ns(d) for topic, _, _, d in read_bag(tmp_path / "bag") if topic == "/glider/tick_ack"]
    sim_s = max(acks) / 1e9
    assert sim_s > 450                                        # the whole yo, down to 60 m and back
    assert sim_s / 50 <= result["wall_s"] <= sim_s / 50 + 60
    assert lockstep_gaps(tmp_path / "bag", actuators=actuator_nodes()) == {}


def test_single_process_graph_matches_engine(tmp_path):
    from glider_sim.ros.lockstep import lockstep_gaps
    bag = run_graph(tmp_path, 45, single_process=True)
    assert_matches_engine(bag)
    assert lockstep_gaps(bag, actuators=actuator_nodes()) == {}       # the last tick too


def test_replay_publishes_the_same_messages_in_order(multi_process_bag):
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Float64

    from glider_msgs_py import names
    from glider_msgs_py.bag import decode_bag
    recorded = [(m.header.stamp.sec, m.header.stamp.nanosec, m.angular_velocity.x)
                for topic, _, _, m in decode_bag(multi_process_bag) if topic == "/glider/imu"]
    depths = [m.data for topic, _, _, m in decode_bag(multi_process_bag) if topic == "/glider/depth"]
    domain = 46
    client = RosClient(domain)
    got_imu, got_depth = [], []
    qos = names.reliable_qos(depth=1000)
    client.node.create_subscription(Imu, names.IMU, lambda m: got_imu.append(
        (m.header.stamp.sec, m.header.stamp.nanosec, m.angular_velocity.x)), qos)
    client.node.create_subscription(Float64, names.DEPTH, lambda m: got_depth.append(m.data), qos)
    proc = spawn([sys.executable, "-m", "glider_sim.ros.nodes.bag_player", "--ros-args",
                  "-p", f"bag:={multi_process_bag}", "-p", "rate:=0.0",
                  # the player waits that long (this client reads two of its topics): time for the
                  # client's readers to match its writers on a loaded machine
                  "-p", "wait_for_subscribers_s:=10.0"], env=ros_env(domain))
    try:
        client.spin(120, until=lambda: len(got_imu) >= len(recorded) and len(got_depth) >= len(depths))
    finally:
        stop(proc)
        client.close()
    assert got_imu == recorded
    assert got_depth == depths


def _pid_of(module: str, marker: str, timeout: float = 60.0) -> int:
    """The pid of the running `python -m module` whose command line holds `marker`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for pid in filter(str.isdigit, os.listdir("/proc")):
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if module.encode() in cmd and any(marker.encode() in part for part in cmd):
                return int(pid)
        time.sleep(0.1)
    raise AssertionError(f"no {module} process with {marker}")


def test_a_stalled_recorder_holds_the_graph_back_and_nothing_is_lost(tmp_path):
    """Flow control: while the recorder is stopped (SIGSTOP, as a recorder starved of CPU on a
    loaded machine), /clock runs at most recorder_window_ticks ahead of what it has written, then
    the run goes on; the bag is complete tick by tick and the dynamics node said why it waited."""
    import threading

    from rosgraph_msgs.msg import Clock

    from glider_msgs_py import names
    from glider_sim.ros.launcher import failed_nodes, launch
    from glider_sim.ros.lockstep import RECORDER_WINDOW_TICKS, lockstep_gaps
    domain, out = 48, tmp_path / "bag"
    result = {}
    runner = threading.Thread(target=lambda: result.update(launch(params_file(tmp_path), out, timeout_s=300,
                                                                  env={"ROS_DOMAIN_ID": str(domain)})))
    client = RosClient(domain)
    clock = []
    client.node.create_subscription(Clock, names.CLOCK, lambda m: clock.append(m.clock.sec),
                                    names.reliable_qos())
    runner.start()
    recorder = None
    try:
        recorder = _pid_of("glider_sim.ros.nodes.recorder_node", f"output:={out}")
        assert client.spin(120, until=lambda: clock and clock[-1] >= 100), "the graph did not start"
        os.kill(recorder, signal.SIGSTOP)
        at_stop = clock[-1]                              # the recorder has written no further
        last_change = time.monotonic()
        seen = at_stop
        while time.monotonic() - last_change < 3.0:      # until /clock stands still for 3 s
            client.spin(0.2)
            if clock[-1] != seen:
                seen, last_change = clock[-1], time.monotonic()
            assert seen <= at_stop + 5 * RECORDER_WINDOW_TICKS, "the graph does not wait"
        assert at_stop < seen <= at_stop + RECORDER_WINDOW_TICKS + 10, (at_stop, seen)
        client.spin(3.0)                                 # past max_wait_s: it says why it waits
        assert clock[-1] == seen
        os.kill(recorder, signal.SIGCONT)
    finally:
        if recorder is not None:
            os.kill(recorder, signal.SIGCONT)
        runner.join(300)
        client.close()
    assert not failed_nodes(result), failed_nodes(result)
    from glider_msgs_py.bag import read_bag, stamp_ns
    acks = [stamp_ns(d) for topic, _, _, d in read_bag(out) if topic == names.full_name(names.TICK_ACK)]
    assert max(acks) > 1000e9                            # then it went on to the end of the yo
    assert lockstep_gaps(out, actuators=actuator_nodes()) == {}
    log = (tmp_path / "bag_logs/dynamics_node.log").read_text()
    assert "for the recorder: it has written up to" in log
