"""recorder_node and bag_player over real DDS: the nodes run as subprocesses, the test publishes
and subscribes with its own rclpy context. Each test has its own ROS_DOMAIN_ID, discovery is
localhost-only, and every process started here is killed in `finally`."""
import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Quaternion  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64, Header  # noqa: E402

from glider_msgs_py.bag import BagWriter, bag_topics, decode_bag, read_bag  # noqa: E402
from glider_msgs_py.names import CLOCK, RECORDER_PROGRESS, full_name, latched_qos, recorded_qos, reliable_qos  # noqa: E402,E501
from glider_msgs_py.names import DEPTH as _DEPTH  # noqa: E402
from glider_msgs_py.names import IMU as _IMU  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
DEPTH, IMU = full_name(_DEPTH), full_name(_IMU)          # /glider/depth, /glider/imu
NS = 1_000_000_000
TICK_NS = 100_000_000                     # 0.1 s of sim time per tick


def _env(domain):
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def _spawn(module, params, domain, log_path):
    args = [sys.executable, "-m", module, "--ros-args"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    log = open(log_path, "wb")
    try:
        return subprocess.Popen(args, cwd=ROOT, env=_env(domain), stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
    finally:
        log.close()                       # the child keeps its own descriptor


def _kill(proc):
    """End the process's group (it was started in its own, as a terminal's Ctrl-C would reach it)."""
    if proc is not None and proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def _log(path):
    try:
        return Path(path).read_text(errors="replace")[-4000:]
    except OSError:
        return "<no log>"


@contextlib.contextmanager
def _ros(domain, monkeypatch, name):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def _policies(pid):
    """Scheduling policy -> (name, nice) of the process's threads under it."""
    out = {os.SCHED_IDLE: [], os.SCHED_OTHER: []}
    for tid in os.listdir(f"/proc/{pid}/task"):
        name = Path(f"/proc/{pid}/task/{tid}/comm").read_text().strip()
        nice = os.getpriority(os.PRIO_PROCESS, int(tid))
        out.setdefault(os.sched_getscheduler(int(tid)), []).append((name, nice))
    return out


def _spin_until(executor, cond, timeout, proc=None, log_path=None, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return
        if proc is not None and proc.poll() is not None and not cond():
            executor.spin_once(timeout_sec=0.05)     # last deliveries
            if cond():
                return
            pytest.fail(f"{what}: process exited with {proc.returncode}\n{_log(log_path)}")
        executor.spin_once(timeout_sec=0.02)
    what = what() if callable(what) else what
    pytest.fail(f"timed out waiting for {what}\n{_log(log_path) if log_path else ''}")


def _clock(t_ns):
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(t_ns, NS)
    return m


def _imu(t_ns, k):
    m = Imu()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, NS)
    m.header.frame_id = "base_link"
    m.orientation = Quaternion(w=1.0)
    m.angular_velocity.z = 0.001 * k
    return m


def _depth(k):
    return 0.5 * k + 0.125                 # exact in binary


def _publish_ticks(node, executor, pubs, ticks, with_imu=True):
    """Sim time advances 0.1 s per tick: /clock first, then the data stamped with it."""
    clock_pub, depth_pub, imu_pub = pubs
    for k in range(1, ticks + 1):
        t = k * TICK_NS
        clock_pub.publish(_clock(t))
        time.sleep(0.01)                   # the clock reaches the recorder before the data
        depth_pub.publish(Float64(data=_depth(k)))
        if with_imu:
            imu_pub.publish(_imu(t, k))
        executor.spin_once(timeout_sec=0.0)
        time.sleep(0.02)
    for pub in pubs:
        assert pub.wait_for_all_acked(Duration(seconds=5))


def _make_publishers(node):
    return (node.create_publisher(Clock, CLOCK, reliable_qos()),
            node.create_publisher(Float64, DEPTH, reliable_qos()),
            node.create_publisher(Imu, IMU, reliable_qos()))


def _wait_recorder(executor, pubs, proc, log_path, imu=True):
    clock_pub, depth_pub, imu_pub = pubs
    # /clock: the recorder's TimeSource subscribes too, so wait for both subscriptions
    _spin_until(executor, lambda: clock_pub.get_subscription_count() >= 2
                and depth_pub.get_subscription_count() >= 1
                and (not imu or imu_pub.get_subscription_count() >= 1),
                25.0, proc, log_path, "recorder subscriptions")


# --------------------------------------------------------------------------- recording


def test_record_then_sigint_gives_complete_bag(tmp_path, monkeypatch):
    domain, ticks = 71, 50
    bag_dir = tmp_path / "rec"
    log_path = tmp_path / "recorder.log"
    proc = None
    with _ros(domain, monkeypatch, "test_pub_sigint") as (node, executor):
        pubs = _make_publishers(node)
        try:
            proc = _spawn("glider_sim.ros.nodes.recorder_node",
                          {"output": bag_dir, "discovery_period_s": 0.2}, domain, log_path)
            _wait_recorder(executor, pubs, proc, log_path)
            # on its own, the recorder takes and writes at idle priority (its main thread); its DDS
            # threads run at nice 10 and the watchdog that raises the main thread when it is
            # starved of CPU at nice 0
            _spin_until(executor, lambda: _policies(proc.pid)[os.SCHED_IDLE] == [("python", 0)], 10.0,
                        proc, log_path, lambda: f"idle priority: {_policies(proc.pid)}")
            policies = _policies(proc.pid)
            assert policies[os.SCHED_IDLE] == [("python", 0)], policies
            others = policies[os.SCHED_OTHER]
            assert ("priority_watch", 0) in others and len(others) > 3, policies
            assert {nice for name, nice in others if name != "priority_watch"} == {10}, policies
            _publish_ticks(node, executor, pubs, ticks)
            time.sleep(0.5)
            proc.send_signal(signal.SIGINT)
            rc = proc.wait(timeout=10)
            assert rc == 0, _log(log_path)
        finally:
            _kill(proc)

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {e["topic_metadata"]["name"]: e["message_count"] for e in info["topics_with_message_count"]}
    assert counts == {CLOCK: ticks, DEPTH: ticks, IMU: ticks}, _log(log_path)
    assert info["message_count"] == 3 * ticks == info["files"][0]["message_count"]
    assert info["custom_data"] == {}
    assert bag_topics(bag_dir) == {CLOCK: "rosgraph_msgs/msg/Clock", DEPTH: "std_msgs/msg/Float64",
                                   IMU: "sensor_msgs/msg/Imu"}

    decoded = decode_bag(bag_dir)
    assert len(decoded) == 3 * ticks
    # and the mcap tools read the recording on their own (schemas, channels, summary)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag_dir / "rec_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        tools = [(ch.topic, m.log_time, ros) for _s, ch, m, ros in reader.iter_decoded_messages()]
    assert sorted((t, lt) for t, lt, _r in tools) == sorted((t, lt) for t, _ty, lt, _m in decoded)
    assert [r.data for t, _lt, r in tools if t == DEPTH] == [_depth(k) for k in range(1, ticks + 1)]
    assert [t for _topic, _ty, t, _m in decoded] == sorted(t for _topic, _ty, t, _m in decoded)
    by_topic = {}
    for topic, _type, t, msg in decoded:
        by_topic.setdefault(topic, []).append((t, msg))
    expected_times = [k * TICK_NS for k in range(1, ticks + 1)]
    assert [m.data for _t, m in by_topic[DEPTH]] == [_depth(k) for k in range(1, ticks + 1)]
    assert [t for t, _m in by_topic[DEPTH]] == expected_times        # logged at sim time
    assert [t for t, _m in by_topic[CLOCK]] == expected_times
    assert [m.clock.sec * NS + m.clock.nanosec for _t, m in by_topic[CLOCK]] == expected_times
    assert [t for t, _m in by_topic[IMU]] == expected_times
    assert [m.header.stamp.sec * NS + m.header.stamp.nanosec for _t, m in by_topic[IMU]] == expected_times
    assert info["starting_time"]["nanoseconds_since_epoch"] == TICK_NS
    assert info["duration"]["nanoseconds"] == (ticks - 1) * TICK_NS


def test_a_clock_sent_before_the_recorder_matched_its_writer_is_recorded(tmp_path, monkeypatch):
    """The graph's writers are transient local (names.recorded_qos), and a /clock sent once by a writer
    that has not discovered the recorder yet still reaches it: the recorder subscribes to a topic once a
    writer offers it, with that writer's durability, so its reader gets the writer's history. It used to
    subscribe to /clock at start (its own TimeSource's subscription names the topic) with a volatile
    reader, which gets nothing sent before the match: a fleet graph then waited forever for the
    recorder's first progress (CI, 2026-12-19)."""
    domain = 78
    bag_dir = tmp_path / "rec"
    log_path = tmp_path / "recorder.log"
    proc = None
    with _ros(domain, monkeypatch, "test_early_clock_progress") as (node, executor):
        progress = []
        node.create_subscription(Header, RECORDER_PROGRESS, lambda m: progress.append(
            m.stamp.sec * NS + m.stamp.nanosec), latched_qos())
        try:
            proc = _spawn("glider_sim.ros.nodes.recorder_node",
                          {"output": bag_dir, "discovery_period_s": 0.2}, domain, log_path)
            _spin_until(executor, lambda: "recorder_node" in node.get_node_names(), 25.0, proc, log_path,
                        "the recorder in the graph")
            end = time.monotonic() + 1.0                  # its discovery passes see /clock, no writer yet
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.05)
            with _ros(domain, monkeypatch, "test_early_clock_writer") as (writer_node, _):
                # a new participant: it publishes before discovery has shown it any reader
                writer_node.create_publisher(Clock, CLOCK, recorded_qos(100)).publish(_clock(TICK_NS))
                _spin_until(executor, lambda: TICK_NS in progress, 20.0, proc, log_path,
                            lambda: f"the recorder's progress to {TICK_NS} (got {progress})")
        finally:
            _kill(proc)


def test_unstamped_messages_taken_before_clock_is_subscribed_wait_for_its_history(tmp_path, monkeypatch):
    """A /clock writer that appears between two discovery passes, after the depth writer: the depth
    messages taken before the recorder subscribes to /clock wait for its (transient-local) history
    and are logged at the /clock sent before each. They used to take the recorder's own clock, and
    a graph bag lacked the depth of t = 1 s and held another tick's twice (CI, 2026-12-19)."""
    domain, ticks = 90, 20
    bag_dir = tmp_path / "rec"
    log_path = tmp_path / "recorder.log"
    proc = None
    with _ros(domain, monkeypatch, "test_clock_after_depth") as (node, executor):
        depth_pub = node.create_publisher(Float64, DEPTH, recorded_qos(100))
        try:
            proc = _spawn("glider_sim.ros.nodes.recorder_node",
                          {"output": bag_dir, "discovery_period_s": 5.0}, domain, log_path)
            _spin_until(executor, lambda: depth_pub.get_subscription_count() >= 1, 25.0, proc, log_path,
                        "the recorder's depth subscription")
            clock_pub = node.create_publisher(Clock, CLOCK, recorded_qos(100))
            # the recorder's TimeSource matches the new writer; its next discovery pass is seconds away
            _spin_until(executor, lambda: clock_pub.get_subscription_count() >= 1, 10.0, proc, log_path,
                        "the recorder's TimeSource on /clock")
            for k in range(1, ticks + 1):                     # a burst: many ticks in one take
                clock_pub.publish(_clock(k * TICK_NS))
                depth_pub.publish(Float64(data=_depth(k)))
            assert "recording /clock" not in _log(log_path)   # the burst came before the subscription
            _spin_until(executor, lambda: "recording /clock" in _log(log_path), 15.0, proc, log_path,
                        "the recorder's /clock subscription")
            time.sleep(1.0)
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=10) == 0, _log(log_path)
        finally:
            _kill(proc)
    decoded = decode_bag(bag_dir)
    depth = [(t, msg.data) for topic, _ty, t, msg in decoded if topic == DEPTH]
    assert depth == [(k * TICK_NS, _depth(k)) for k in range(1, ticks + 1)], _log(log_path)
    clock = [t for topic, _ty, t, _m in decoded if topic == CLOCK]
    assert clock == [k * TICK_NS for k in range(1, ticks + 1)]


def test_sigkill_keeps_flushed_chunks(tmp_path, monkeypatch):
    domain, ticks = 72, 40
    bag_dir = tmp_path / "killed"
    log_path = tmp_path / "recorder.log"
    proc = None
    with _ros(domain, monkeypatch, "test_pub_sigkill") as (node, executor):
        pubs = _make_publishers(node)
        try:
            proc = _spawn("glider_sim.ros.nodes.recorder_node",
                          {"output": bag_dir, "topics": f"[{CLOCK},{DEPTH}]",
                           "chunk_period_s": 1.0, "discovery_period_s": 0.2}, domain, log_path)
            _wait_recorder(executor, pubs, proc, log_path, imu=False)
            _publish_ticks(node, executor, pubs, ticks)          # imu too: must not be recorded
            time.sleep(0.5)
            proc.send_signal(signal.SIGKILL)
            assert proc.wait(timeout=10) == -signal.SIGKILL
        finally:
            _kill(proc)

    # the provisional metadata.yaml is there, saying nothing was counted
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 0 and info["relative_file_paths"] == ["killed_0.mcap"]
    messages = read_bag(bag_dir)
    assert {m[0] for m in messages} <= {CLOCK, DEPTH}
    kill_time = ticks * TICK_NS
    depth = [(t, msg.data) for topic, _ty, t, msg in decode_bag(bag_dir) if topic == DEPTH]
    sent = [(k * TICK_NS, _depth(k)) for k in range(1, ticks + 1)]
    assert depth == sent[:len(depth)], _log(log_path)                 # a clean prefix
    assert all(t in {d[0] for d in depth} for t, _v in sent if t <= kill_time - 1.5 * NS), \
        f"only {len(depth)} of {ticks} depth messages survived\n{_log(log_path)}"
    clock_times = [t for topic, _ty, t, _d in messages if topic == CLOCK]
    assert clock_times == [t for t, _v in sent[:len(clock_times)]]
    assert len(clock_times) >= 25


def test_a_stalled_recorder_is_killed_and_its_bag_repaired(tmp_path, monkeypatch):
    """The launcher's stop: a recorder that makes no progress at all (here SIGSTOPped) for
    `stall_s` is SIGKILLed, and its bag is repaired into one that third-party readers open."""
    from glider_sim.ros.launcher import stop_recorder
    domain, ticks = 76, 40
    bag_dir = tmp_path / "stalled"
    log_path = tmp_path / "recorder.log"
    proc = None
    with _ros(domain, monkeypatch, "test_pub_stall") as (node, executor):
        pubs = _make_publishers(node)
        try:
            proc = _spawn("glider_sim.ros.nodes.recorder_node",
                          {"output": bag_dir, "discovery_period_s": 0.2}, domain, log_path)
            _wait_recorder(executor, pubs, proc, log_path)
            _publish_ticks(node, executor, pubs, ticks)
            time.sleep(0.5)
            proc.send_signal(signal.SIGSTOP)
            start = time.monotonic()
            assert stop_recorder(proc, bag_dir, stall_s=2.0) == -signal.SIGKILL
            assert 2.0 <= time.monotonic() - start < 10.0
        finally:
            _kill(proc)

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]
    depth = [m.data for topic, _t, m in got if topic == DEPTH]
    assert depth == [_depth(k) for k in range(1, len(depth) + 1)]          # a clean prefix
    assert len(depth) >= ticks - 12, _log(log_path)      # all but the last chunk (1 s = 10 ticks)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(got) and "glider_sim.repaired" in info["custom_data"]


# --------------------------------------------------------------------------- replay


def _collect(node):
    got = {"depth": [], "clock": [], "imu": []}
    # with the publisher's source timestamp (wall ns): when the player published it
    node.create_subscription(Float64, DEPTH, lambda m, info: got["depth"].append(
        (info["source_timestamp"] / NS, m.data)), reliable_qos(1000))
    node.create_subscription(Clock, CLOCK, lambda m: got["clock"].append(
        m.clock.sec * NS + m.clock.nanosec), reliable_qos(1000))
    node.create_subscription(Imu, IMU, lambda m: got["imu"].append(m.header.stamp.sec * NS
                                                                     + m.header.stamp.nanosec),
                             reliable_qos(1000))
    return got


def _play(tmp_path, monkeypatch, domain, bag_path, params, expected):
    log_path = tmp_path / "player.log"
    proc = None
    with _ros(domain, monkeypatch, f"test_sub_{domain}") as (node, executor):
        got = _collect(node)
        try:
            # the player starts once every topic has a subscriber: give discovery up to 10 s (its default
            # of 2 s is for a graph whose subscribers are up before it)
            proc = _spawn("glider_sim.ros.nodes.bag_player",
                          {"bag": bag_path, "wait_for_subscribers_s": 10.0, **params}, domain, log_path)
            _spin_until(executor, lambda: proc.poll() is not None, 25.0, None, log_path,
                        "the player to finish")
            assert proc.returncode == 0, _log(log_path)
            _spin_until(executor, lambda: all(len(got[k]) >= n for k, n in expected.items()),
                        10.0, None, log_path, lambda: f"replayed messages {expected}, got "
                        f"{ {k: len(v) for k, v in got.items()} }")
            end = time.monotonic() + 0.3
            while time.monotonic() < end:                   # nothing more should come
                executor.spin_once(timeout_sec=0.05)
        finally:
            _kill(proc)
    return got


def test_replay_without_clock_in_bag_publishes_clock(tmp_path, monkeypatch):
    bag_dir = tmp_path / "play"
    n = 30
    t0 = 100 * NS
    w = BagWriter(bag_dir)
    w.add_topic(DEPTH, "std_msgs/msg/Float64")
    w.add_topic(IMU, "sensor_msgs/msg/Imu")
    times = [t0 + k * TICK_NS for k in range(n)]
    for k, t in enumerate(times):
        w.write(DEPTH, serialize_message(Float64(data=_depth(k))), t)
        w.write(IMU, serialize_message(_imu(t, k)), t)
    w.close()

    got = _play(tmp_path, monkeypatch, 73, bag_dir, {"rate": 0.0},
                {"depth": n, "imu": n, "clock": n})
    assert [v for _w, v in got["depth"]] == [_depth(k) for k in range(n)]
    assert got["imu"] == times
    assert got["clock"] == times                      # one /clock per recorded time, in order


def test_replay_recorded_clock_at_rate(tmp_path, monkeypatch):
    bag_dir = tmp_path / "withclock"
    n = 30
    w = BagWriter(bag_dir)
    w.add_topic(CLOCK, "rosgraph_msgs/msg/Clock")
    w.add_topic(DEPTH, "std_msgs/msg/Float64")
    times = [k * TICK_NS for k in range(1, n + 1)]
    for k, t in enumerate(times):
        w.write(CLOCK, serialize_message(_clock(t)), t)
        w.write(DEPTH, serialize_message(Float64(data=_depth(k))), t)
    w.close()

    rate = 10                                             # an integer works too (`rate:=10`)
    got = _play(tmp_path, monkeypatch, 74, bag_dir, {"rate": rate}, {"depth": n, "clock": n})
    assert [v for _w, v in got["depth"]] == [_depth(k) for k in range(n)]
    assert got["clock"] == times                      # the recorded /clock, not a synthetic one
    wall_span = got["depth"][-1][0] - got["depth"][0][0]
    expected_span = (times[-1] - times[0]) / NS / rate        # 0.29 s
    assert wall_span >= 0.8 * expected_span, wall_span
    assert wall_span < expected_span + 2.0, wall_span


@pytest.mark.parametrize("module, params", [
    ("glider_sim.ros.nodes.recorder_node", {}),
    ("glider_sim.ros.nodes.recorder_node", {"chunk_period_s": "fast"}),
    ("glider_sim.ros.nodes.bag_player", {}),
    ("glider_sim.ros.nodes.bag_player", {"bag": "/nonexistent/bag"}),
])
def test_bad_parameters_exit_2(tmp_path, module, params):
    if "chunk_period_s" in params:
        params = {"output": tmp_path / "never", **params}
    log_path = tmp_path / "node.log"
    proc = None
    try:
        proc = _spawn(module, params, 75, log_path)
        assert proc.wait(timeout=20) == 2, _log(log_path)
    finally:
        _kill(proc)
    assert "error" in _log(log_path)
