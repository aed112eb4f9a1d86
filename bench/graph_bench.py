"""Real-time factor of the ROS 2 graph on the default 2-cycle virtual-mooring scenario."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import yaml

from glider_sim.launcher import launch
from glider_sim.vehicle import config_path


def _files(tmp: Path) -> Path:
    scenario = yaml.safe_load(config_path("scenarios/virtual_mooring_24h.yaml").read_text())
    scenario["cycles"] = 2
    scenario["vehicle"] = str(config_path("vehicles/tsukuyomi.yaml"))
    (tmp / "mooring_2cycles.yaml").write_text(yaml.safe_dump(scenario))
    params = yaml.safe_load(config_path("ros/graph.params.yaml").read_text())
    params["/**"]["ros__parameters"]["scenario"] = str(tmp / "mooring_2cycles.yaml")
    (tmp / "params.yaml").write_text(yaml.safe_dump(params))
    return tmp / "params.yaml"


def graph_rtf(single_process: bool, record: bool, domain: int) -> tuple[float, float, float, dict]:
    """(real-time factor, simulated seconds, stop seconds, messages missing from the bag per topic).
    Wall time counts from process start to the end of the schedule; stop seconds from there until
    every node has exited (with the recorder: until the bag is closed, so a recorder that lags
    behind shows here)."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        result = launch(_files(tmp), tmp / "bag", single_process=single_process, record=record,
                        env={"ROS_DOMAIN_ID": str(domain)}, timeout_s=1800)
        if any(code != 0 for code in result["exit_codes"].values()):
            raise RuntimeError(f"graph run failed: {result}")
        stop_s = time.perf_counter() - start - result["wall_s"]
        sim_s = _simulated_seconds(result["logs"])
        return (sim_s / result["wall_s"], sim_s, stop_s,
                _missing(tmp / "bag", result["scenario"]) if record else {})


def _missing(bag: Path, scenario_file: str) -> dict:
    """Per lockstep topic, how many messages the bag lacks: a recorder that cannot keep up must
    not make the recorded figure look faster by dropping them. Every 1 s tick has one message on
    each of these (the actuators: one per actuator node), over the bag's span (less the last)."""
    from glider_msgs_py.bag import read_metadata
    from glider_sim.scenario import load_scenario
    actuators = load_scenario(scenario_file).vehicle.raw.get("actuators", {})
    meta = read_metadata(bag)
    ticks = int(meta["duration"]["nanoseconds"] // 1_000_000_000) - 1
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    per_tick = {"/glider/depth": 1, "/glider/odom": 1, "/glider/imu": 1, "/glider/status": 1,
                "/glider/tick_ack": 1, "/glider/actuators": len(actuators)}
    return {topic: n * ticks - counts.get(topic, 0) for topic, n in per_tick.items()
            if counts.get(topic, 0) < n * ticks}


def _simulated_seconds(log_dir: str) -> float:
    """The schedule's last event time, from its log ('t = ... s: ...')."""
    last = 0.0
    for name in os.listdir(log_dir):
        for line in open(os.path.join(log_dir, name)):
            if "]: t = " in line:
                last = max(last, float(line.split("]: t = ")[1].split(" s")[0]))
    return last
