"""Start-up of `ros2 run glider_sim dynamics_node` (the installed executable, warm numba cache) to
its first tick, against the floor every rclpy node pays: a minimal node's first published message."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

TALKER = """
import rclpy
from rosgraph_msgs.msg import Clock
rclpy.init()
node = rclpy.create_node("talker")
pub = node.create_publisher(Clock, "/clock", 10)
msg = Clock()
msg.clock.sec = 1
while rclpy.ok():
    pub.publish(msg)
    rclpy.spin_once(node, timeout_sec=0.01)
"""


def _first_clock_s(cmd: list[str], domain: int, timeout_s: float = 120.0) -> float:
    """Wall seconds from spawning `cmd` to the first /clock > 0 seen by a probe node."""
    import rclpy
    from rosgraph_msgs.msg import Clock
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=sys.prefix,
               PATH=f"{Path(sys.prefix) / 'bin'}{os.pathsep}{os.environ['PATH']}")
    env.pop("PYTHONPATH", None)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("startup_probe", context=ctx)
    seen: list[float] = []
    node.create_subscription(Clock, "/clock", lambda m: m.clock.sec > 0 and seen.append(time.monotonic()), 10)
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    start = time.monotonic()
    proc = subprocess.Popen(cmd, env=env, cwd="/tmp", start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not seen and time.monotonic() - start < timeout_s:
            executor.spin_once(timeout_sec=0.01)
        if not seen:
            raise RuntimeError(f"no /clock from {cmd} within {timeout_s} s")
        return seen[0] - start
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGINT)
        while proc.poll() is None:                   # it waits for the probe's acks at exit
            executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def measure_startup(domain: int = 70, repeats: int = 3) -> dict:
    dynamics = [str(Path(sys.prefix) / "lib/glider_sim/dynamics_node"), "--ros-args",
                "-p", "internal_actuators:=true"]
    talker = [sys.executable, "-c", TALKER]
    _first_clock_s(dynamics, domain)                 # warm-up: the numba cache is written once
    node = min(_first_clock_s(dynamics, domain) for _ in range(repeats))
    floor = min(_first_clock_s(talker, domain) for _ in range(repeats))
    return {"dynamics_node_startup_s": round(node, 2), "rclpy_node_startup_s": round(floor, 2),
            "target_dynamics_node_startup_s": 5.0}


if __name__ == "__main__":
    print(measure_startup())
