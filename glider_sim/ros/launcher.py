"""`glider-sim launch` and `glider-sim replay` for pip installs (no ros2 launch there).

Starts every node of the graph as its own process (or all in one process), waits until the
schedule or the mission (a scenario file with a `mission:` block runs mission_node) is finished,
then stops the nodes with SIGINT: the others together, the recorder last, so the bag is complete.
The recorder is given as long as it makes progress to close the bag; one that stalls for
RECORDER_STALL_S is killed and its bag repaired (glider_msgs_py.bag.repair_bag).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from glider_msgs_py.bag import repair_bag
from glider_msgs_py.names import NAMESPACE
from glider_sim.config import ConfigError, load_yaml
from glider_sim.engine.actuators import ACTUATOR_TYPES
from glider_sim.engine.scenario import load_scenario
from glider_sim.ros.lockstep import ACK_TIMEOUT_S
from glider_sim.ros.resources import find_scenario

STOP_TIMEOUT_S = ACK_TIMEOUT_S + 15.0      # a node waits up to ACK_TIMEOUT_S for its readers at exit
RECORDER_STALL_S = 30.0                    # no CPU time used and no byte written for this long


def ros_env(extra: dict | None = None) -> dict:
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra or {})
    return env


def scenario_from_params(params_file: str | Path) -> Path:
    """The scenario named under /** in a params file, found as the nodes find it (relative to that
    file's folder first: glider_sim.ros.resources.find_scenario)."""
    data = load_yaml(params_file)
    try:
        value = data["/**"]["ros__parameters"]["scenario"]
    except (KeyError, TypeError):
        raise ConfigError(params_file, "/**.ros__parameters.scenario", "is missing") from None
    if not isinstance(value, str):
        raise ConfigError(params_file, "/**.ros__parameters.scenario", f"must be a path, got {value!r}")
    return find_scenario(value, [params_file], field="/**.ros__parameters.scenario")


def _node(module: str, params_file: Path, overrides: dict, *args: str, remap: list[str] = ()) -> list[str]:
    cmd = [sys.executable, "-m", module, *args, "--ros-args", *remap, "--params-file", str(params_file)]
    for key, value in overrides.items():
        cmd += ["-p", f"{key}:={value}"]
    return cmd


def _stop(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    """SIGINT to all, then wait for each (SIGKILL after STOP_TIMEOUT_S); their exit codes by name."""
    for proc in procs.values():
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    deadline = time.monotonic() + STOP_TIMEOUT_S
    codes = {}
    for name, proc in procs.items():
        try:
            codes[name] = proc.wait(max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            print(f"{name} still ran {STOP_TIMEOUT_S:.0f} s after SIGINT: killed", file=sys.stderr)
            proc.kill()
            codes[name] = proc.wait()
    return codes


def node_log(log_dir: str | Path, name: str) -> Path:
    """Where `launch` writes a node's output ('glider1/pump_node' -> glider1_pump_node.log)."""
    return Path(log_dir) / f"{name.replace('/', '_')}.log"


def failed_nodes(result: dict, lines: int = 40) -> str:
    """The nodes of a `launch` result that exited with a non-zero code (-9: killed at the stop),
    each with the end of its log (where a hung shutdown has printed its stacks); '' when none."""
    out = []
    for name, code in result["exit_codes"].items():
        if code != 0:
            log = node_log(result["logs"], name)
            tail = log.read_text(errors="replace").splitlines()[-lines:] if log.exists() else []
            out.append(f"{name} exited with {code}; {log}:\n" + "\n".join(tail))
    return "\n".join(out)


def _activity(pid: int, bag_dir: Path) -> tuple:
    """CPU ticks used by the process and bytes in the bag directory: a closing recorder changes one."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        cpu = int(fields[11]) + int(fields[12])            # utime + stime
    except (OSError, IndexError, ValueError):
        cpu = None
    size = sum(f.stat().st_size for f in bag_dir.glob("*.mcap")) if bag_dir.is_dir() else 0
    return cpu, size


def stop_recorder(proc: subprocess.Popen, bag_dir: Path, stall_s: float = RECORDER_STALL_S) -> int:
    """SIGINT, then wait as long as the recorder makes progress (drains, writes the summary). One
    that stalls for `stall_s` is killed and its bag repaired."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    seen, since = None, time.monotonic()
    while proc.poll() is None:
        now_seen = _activity(proc.pid, bag_dir)
        if now_seen != seen:
            seen, since = now_seen, time.monotonic()
        elif time.monotonic() - since > stall_s:
            proc.kill()
            proc.wait()
            report = repair_bag(bag_dir)
            print(f"recorder_node stalled for {stall_s:.0f} s and was killed; bag repaired: "
                  f"{report}", file=sys.stderr)
            break
        time.sleep(0.2)
    return proc.returncode


ACTUATOR_ORDER = tuple(ACTUATOR_TYPES)       # pump, battery, wingtip, roll_mass, rudder


def vehicle_plan(scenario_path: Path, namespace: str = "", parameters: dict | None = None) -> dict:
    """What the graph runs for one vehicle: its controller, its actuator nodes, its namespace."""
    scenario = load_scenario(scenario_path)
    return {"namespace": namespace, "scenario": scenario_path, "parameters": dict(parameters or {}),
            "controller": "mission_node" if {"mission", "mission_file"} & set(load_yaml(scenario_path))
            else "schedule_node",
            "actuators": [a for a in ACTUATOR_ORDER if a in scenario.vehicle.actuators]}


def load_fleet(fleet_file: str | Path) -> tuple[Path, list[dict]]:
    """A fleet file: `params` (the graph's params file) and `gliders: {name: {scenario, parameters}}`,
    one namespace (/name) per glider. Paths are found from the fleet file's folder first."""
    fleet_file = Path(fleet_file).resolve()
    data = load_yaml(fleet_file)
    gliders = data.get("gliders")
    if not isinstance(gliders, dict) or not gliders:
        raise ConfigError(fleet_file, "gliders", "must map each glider's name to its scenario")
    params = find_scenario(str(data.get("params", "ros/mission.params.yaml")), [fleet_file], field="params")
    vehicles = []
    for name, entry in gliders.items():
        if not (isinstance(name, str) and name.isidentifier()):
            raise ConfigError(fleet_file, f"gliders.{name}", "a glider's name must be a ROS name (letters, "
                              "digits, underscores)")
        if not isinstance(entry, dict) or not isinstance(entry.get("scenario"), str):
            raise ConfigError(fleet_file, f"gliders.{name}.scenario", "is missing")
        extra = entry.get("parameters", {})
        if not isinstance(extra, dict):
            raise ConfigError(fleet_file, f"gliders.{name}.parameters", "must map node parameters to values")
        path = find_scenario(entry["scenario"], [fleet_file], field=f"gliders.{name}.scenario")
        vehicles.append(vehicle_plan(path, f"/{name}", extra))
    return params, vehicles


def graph_nodes(vehicles: list[dict], record: bool = True) -> list[tuple[str, str, str | None]]:
    """The processes of a multi-process graph, in start order: (process name, executable, namespace).
    The namespace is relative, as a launch file gives it: None keeps the node's default (/glider:
    the one vehicle), '' is the root (the recorder; dynamics_node of a fleet), 'glider1' a fleet's
    vehicle. Shared by `launch` and launch/glider_graph.launch.py."""
    out = [("recorder_node", "recorder_node", "")] if record else []
    for v in vehicles:
        namespace = v["namespace"].strip("/") or None
        prefix = namespace + "/" if namespace else ""
        out += [(f"{prefix}{a}_node", f"{a}_node", namespace) for a in v["actuators"]]
        out.append((prefix + v["controller"], v["controller"], namespace))
    fleet = any(v["namespace"] for v in vehicles)
    return out + [("dynamics_node", "dynamics_node", "" if fleet else None)]


def launch(params_file: str | Path | None, out_dir: str | Path, single_process: bool = False,
           timeout_s: float | None = None, env: dict | None = None, log_dir: str | Path | None = None,
           record: bool = True, fleet: str | Path | None = None) -> dict:
    """Run the graph until every schedule or mission finishes; returns timing and exit codes.
    `fleet`: a fleet file instead of `params_file` (one namespace per glider, one /clock, one
    recorder). `record=False` runs it without the recorder (out_dir then only holds the logs)."""
    if fleet is not None:
        params_file, vehicles = load_fleet(fleet)
    else:
        params_file = Path(params_file).resolve()
        vehicles = [vehicle_plan(scenario_from_params(params_file))]
    out_dir = Path(out_dir).resolve()
    if out_dir.exists() and any(out_dir.iterdir()):
        raise ConfigError(out_dir, "--out", "bag directory exists and is not empty")
    env = ros_env(env)
    log_dir = Path(log_dir) if log_dir else out_dir.parent / (out_dir.name + "_logs")
    log_dir.mkdir(parents=True, exist_ok=True)
    params_file = resolved_params(params_file, vehicles, record, fleet is not None, log_dir / "params.yaml")
    procs: dict[str, subprocess.Popen] = {}

    def start(name, cmd):
        log = open(node_log(log_dir, name), "w")
        procs[name] = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT)

    t0 = time.perf_counter()
    try:
        if single_process:
            plan = [f"{v['namespace'] or '/'}:{v['controller']}:{','.join(v['actuators'])}"
                    for v in vehicles]
            start("graph", _node("glider_sim.ros.nodes.single_process", params_file,
                                 {"output": str(out_dir)}, *(["--record"] if record else []),
                                 *[arg for p in plan for arg in ("--vehicle", p)]))
            controllers = [procs["graph"]]
        else:
            controller_names = {v["controller"] for v in vehicles}
            for name, exe, namespace in graph_nodes(vehicles, record):
                remap = ["-r", f"__ns:=/{namespace}"] if namespace is not None else []
                actuator = exe.removesuffix("_node")
                if actuator in ACTUATOR_TYPES:
                    cmd = _node("glider_sim.ros.nodes.actuator_node", params_file, {}, actuator, remap=remap)
                else:
                    cmd = _node(f"glider_sim.ros.nodes.{exe}", params_file,
                                {"output": str(out_dir)} if exe == "recorder_node" else {}, remap=remap)
                start(name, cmd)
            controllers = [procs[name] for name, exe, _ in graph_nodes(vehicles, record)
                           if exe in controller_names]
        while any(c.poll() is None for c in controllers):
            if timeout_s is not None and time.perf_counter() - t0 > timeout_s:
                break
            dead = [n for n, p in procs.items() if p.poll() not in (None, 0)]
            if dead:
                break
            time.sleep(0.05)
        wall = time.perf_counter() - t0
    finally:
        recorder = ("recorder_node" if "recorder_node" in procs
                    else "graph" if single_process and record else None)
        others = [n for n in procs if n != recorder]
        codes = _stop({n: procs[n] for n in others})
        if recorder in procs:
            codes[recorder] = stop_recorder(procs[recorder], out_dir)
    return {"wall_s": wall, "exit_codes": codes, "bag": str(out_dir), "logs": str(log_dir),
            "scenario": str(vehicles[0]["scenario"]),
            "vehicles": {v["namespace"] or NAMESPACE: str(v["scenario"]) for v in vehicles}}


def resolved_params(params_file: Path, vehicles: list[dict], record: bool, fleet: bool, out: Path) -> Path:
    """A copy of the params file with absolute scenario paths (and, for a fleet, the vehicles and each
    namespace's own entries), plus what the launcher knows: it starts the actuator nodes itself."""
    params = load_yaml(params_file)
    common = params.setdefault("/**", {}).setdefault("ros__parameters", {})
    if fleet:
        common["fleet"] = [v["namespace"].strip("/") for v in vehicles]
        common["fleet_scenarios"] = [str(v["scenario"]) for v in vehicles]
        common.pop("scenario", None)
        for v in vehicles:
            params[f"{v['namespace']}/**"] = {"ros__parameters": {"scenario": str(v["scenario"]),
                                                                  **v["parameters"]}}
    else:
        common["scenario"] = str(vehicles[0]["scenario"])
    dynamics = params.setdefault("/**/dynamics_node", {}).setdefault("ros__parameters", {})
    dynamics["actuator_wait_s"] = 0.0                 # the actuator nodes are started here: wait for them
    if not record:
        dynamics["wait_for_recorder"] = False
    out.write_text(yaml.safe_dump(params, sort_keys=False))
    return out


def replay(bag: str | Path, rate: float = 1.0, env: dict | None = None) -> int:
    cmd = [sys.executable, "-m", "glider_sim.ros.nodes.bag_player", "--ros-args",
           "-p", f"bag:={Path(bag).resolve()}", "-p", f"rate:={float(rate)}"]
    return subprocess.call(cmd, env=ros_env(env))


__all__ = ["launch", "replay", "scenario_from_params"]
