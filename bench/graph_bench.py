"""Real-time factor of the ROS 2 graph on the virtual-mooring scenario (`cycles` of it)."""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from glider_sim.engine.vehicle import config_path
from glider_sim.ros.launcher import failed_nodes, launch


def _files(tmp: Path, cycles: int) -> Path:
    scenario = yaml.safe_load(config_path("scenarios/virtual_mooring_24h.yaml").read_text())
    scenario["cycles"] = cycles
    scenario["vehicle"] = str(config_path("vehicles/tsukuyomi.yaml"))
    (tmp / "mooring.yaml").write_text(yaml.safe_dump(scenario))
    params = yaml.safe_load(config_path("ros/graph.params.yaml").read_text())
    params["/**"]["ros__parameters"]["scenario"] = str(tmp / "mooring.yaml")
    (tmp / "params.yaml").write_text(yaml.safe_dump(params))
    return tmp / "params.yaml"


@contextlib.contextmanager
def busy_cores(count: int):
    """`count` CPU-bound processes (each in its own process group) while the block runs."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
             for _ in range(count)]
    try:
        yield
    finally:
        for proc in procs:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def graph_rtf(single_process: bool, record: bool, domain: int,
              busy: int = 0, cycles: int = 2) -> tuple[float, float, float, dict]:
    """(real-time factor, simulated seconds, stop seconds, messages missing from the bag per topic).
    Wall time counts from process start to the end of the schedule; stop seconds from there until
    every node has exited (with the recorder: until the bag is closed, so a recorder that lags
    behind shows here). `busy` CPU-bound processes run beside the graph the whole time."""
    with tempfile.TemporaryDirectory() as tmp, busy_cores(busy):
        tmp = Path(tmp)
        start = time.perf_counter()
        result = launch(_files(tmp, cycles), tmp / "bag", single_process=single_process, record=record,
                        env={"ROS_DOMAIN_ID": str(domain)}, timeout_s=3600)
        if failed_nodes(result):
            raise RuntimeError(f"graph run failed: {failed_nodes(result)}")
        stop_s = time.perf_counter() - start - result["wall_s"]
        sim_s = _simulated_seconds(result["logs"])
        return (sim_s / result["wall_s"], sim_s, stop_s,
                _missing(tmp / "bag", result["scenario"]) if record else {})


def _missing(bag: Path, scenario_file: str) -> dict:
    """Per lockstep topic, the ticks the bag lacks (glider_sim.ros.lockstep): a recorder that
    cannot keep up must not make the recorded figure look faster by dropping messages."""
    from glider_sim.engine.scenario import load_scenario
    from glider_sim.ros.lockstep import lockstep_gaps
    scenario = load_scenario(scenario_file)
    return lockstep_gaps(bag, actuators=len(scenario.vehicle.actuators), dt_s=scenario.dt_s)


def _simulated_seconds(log_dir: str) -> float:
    """The schedule's last event time, from its log ('t = ... s: ...')."""
    last = 0.0
    for name in os.listdir(log_dir):
        for line in open(os.path.join(log_dir, name)):
            if "]: t = " in line:
                last = max(last, float(line.split("]: t = ")[1].split(" s")[0]))
    return last
