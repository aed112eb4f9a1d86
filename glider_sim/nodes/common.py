"""Running rclpy nodes: our own SIGINT/SIGTERM handling so that every node can finalize its work."""
from __future__ import annotations

import signal
import threading
from typing import Callable, Iterable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

SIM_TIME = [Parameter("use_sim_time", Parameter.Type.BOOL, True)]


def run_nodes(factories: Iterable[Callable[[], object]], argv=None) -> int:
    """Init rclpy, build the nodes, spin them in one executor until a signal or until any node sets
    `done`; then call each node's `finish()` (if any) before shutdown. Returns the exit code."""
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    nodes = []
    code = 0
    try:
        nodes = [factory() for factory in factories]
        executor = SingleThreadedExecutor()
        for node in nodes:
            executor.add_node(node)
        while not stop.is_set() and rclpy.ok() and not any(getattr(n, "done", False) for n in nodes):
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        for node in nodes:
            finish = getattr(node, "finish", None)
            if finish is not None:
                try:
                    finish()
                except Exception as exc:          # finishing must not stop the others finishing
                    print(f"{node.get_name()}: finish failed: {exc}")
                    code = 1
            node.destroy_node()
        rclpy.try_shutdown()
    return code
