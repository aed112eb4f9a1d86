"""The ROS 2 graph on real rclpy and Fast DDS (loopback): layout, robustness, lockstep runs, bags."""
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
YO = ROOT / "config/scenarios/slocum_yo.yaml"
EXECUTABLES = ("dynamics_node", "pump_node", "battery_node", "wingtip_node", "roll_mass_node",
               "schedule_node", "recorder_node", "bag_player")
pytestmark = pytest.mark.ros


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + env.get("PYTHONPATH", ""))
    return env


def params_file(tmp_path, scenario=YO, extra: str = "") -> Path:
    text = (ROOT / "config/ros/graph.params.yaml").read_text()
    text = text.replace("../scenarios/virtual_mooring_24h.yaml", str(scenario))
    path = tmp_path / "graph.params.yaml"
    path.write_text(text + extra)
    return path


class RosClient:
    """A test-side rclpy context on its own domain, spun by hand."""

    def __init__(self, domain: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("test_client", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin(self, seconds: float, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return False

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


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
    env = ros_env(71)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env["PATH"]
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", f"scenario:={YO}"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    client = RosClient(71)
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
    from glider_msgs_py import convert, names
    domain = 72
    proc = subprocess.Popen([sys.executable, "-m", "glider_sim.nodes.actuator_node", "pump", "--ros-args",
                             "-p", f"scenario:={YO}"], env=ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    client = RosClient(domain)
    qos = names.reliable_qos()
    joints = []
    try:
        cmd = client.node.create_publisher(Float64, "/glider/pump/cmd", qos)
        clock = client.node.create_publisher(Clock, names.CLOCK, qos)
        client.node.create_subscription(JointState, names.ACTUATORS, lambda m: joints.append(m), qos)
        assert client.spin(30, until=lambda: cmd.get_subscription_count() > 0 and clock.get_subscription_count() > 0)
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


def test_wrongly_typed_params_yaml_is_refused_naming_parameter_and_file(tmp_path):
    bad = params_file(tmp_path)
    bad.write_text(bad.read_text().replace("real_time_factor: 0.0", "real_time_factor: fast"))
    proc = subprocess.run([sys.executable, "-m", "glider_sim.nodes.dynamics_node", "--ros-args",
                           "--params-file", str(bad), "-p", f"scenario:={YO}"],
                          env=ros_env(73), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "real_time_factor" in proc.stderr and "graph.params.yaml" in proc.stderr
    bad.write_text(params_file(tmp_path).read_text().replace(str(YO), str(tmp_path / "missing.yaml")))
    proc = subprocess.run([sys.executable, "-m", "glider_sim.nodes.schedule_node", "--ros-args",
                           "--params-file", str(bad)], env=ros_env(73), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "missing.yaml" in proc.stderr
