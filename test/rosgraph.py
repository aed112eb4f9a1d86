"""What the ROS tests share: node processes each in its own process group (started as a terminal
starts them, so that a signal to the group reaches everything a node started), the graph of them
as one context manager, a test-side rclpy client spun by hand, and CPU load on every core."""
import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=str(ROOT) + os.pathsep + env.get("PYTHONPATH", ""))
    return env


def node_cmd(module: str, *args: str) -> list[str]:
    """`python -m glider_sim.ros.nodes.<module> args...` on this interpreter."""
    return [sys.executable, "-m", f"glider_sim.ros.nodes.{module}", *args]


class RosClient:
    """A test-side rclpy context on its own domain, spun by hand. Its node is in the vehicle's
    namespace (/glider by default), so the relative names of glider_msgs_py.names resolve as the
    graph's nodes resolve them."""

    def __init__(self, domain: int, namespace: str = "/glider"):
        import rclpy
        from rclpy.experimental import EventsExecutor
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("test_client", namespace=namespace, context=self.ctx)
        self.executor = EventsExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def spin(self, seconds: float, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
            if until is not None and until():
                return True
        return False

    def call(self, client, request, timeout: float = 30.0):
        """A service call, spun until its answer comes (asserted within `timeout`)."""
        future = client.call_async(request)
        assert self.spin(timeout, until=future.done), f"no answer from {client.srv_name}"
        return future.result()

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.ctx)


def spawn(args: list, **kw) -> subprocess.Popen:
    """A node process in its own process group (as a terminal starts it), so that `stop` reaches it and
    anything it started (the ROS wheels' bootstrapper re-executes the interpreter)."""
    return subprocess.Popen(args, start_new_session=True, **kw)


def signal_group(proc, sig) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, sig)


def stop(proc):
    """Ctrl-C to the process group, as a terminal sends it; SIGKILL to the group after 15 s."""
    if proc.poll() is None:
        signal_group(proc, signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            signal_group(proc, signal.SIGKILL)
            proc.wait()
    signal_group(proc, signal.SIGKILL)           # nothing the node started outlives it


@contextlib.contextmanager
def graph(commands: list[list[str]], domain: int, namespace: str = "/glider", **popen):
    """Start every command (each a node process in its own process group) on `domain`, and a
    RosClient in `namespace`; yields (client, processes). At the end the client closes and every
    group gets Ctrl-C (SIGKILL after 15 s), whatever the block raised."""
    env = ros_env(domain)
    popen.setdefault("stdout", subprocess.DEVNULL)
    popen.setdefault("stderr", subprocess.STDOUT)
    procs = []
    client = None
    try:
        procs = [spawn(cmd, env=env, **popen) for cmd in commands]
        client = RosClient(domain, namespace=namespace)
        yield client, procs
    finally:
        if client is not None:
            client.close()
        for proc in procs:
            stop(proc)


def mission_graph(actuators, *ros_args: str) -> list[list[str]]:
    """The commands of a mission graph without a recorder: one actuator node per actuator, mission_node
    and dynamics_node, every one with the same `--ros-args ...` (a params file, remaps)."""
    return ([node_cmd("actuator_node", a, "--ros-args", *ros_args) for a in actuators]
            + [node_cmd(module, "--ros-args", *ros_args) for module in ("mission_node", "dynamics_node")])


@contextlib.contextmanager
def busy_cores(count: int = 2):
    """`count` CPU-bound processes (each in its own process group) while the block runs."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True:\n    pass\n"], start_new_session=True)
             for _ in range(count)]
    try:
        yield procs
    finally:
        for proc in procs:
            signal_group(proc, signal.SIGKILL)
            proc.wait()
