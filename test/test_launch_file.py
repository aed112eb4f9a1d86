"""launch/glider_graph.launch.py without the `launch` package (pip installs have none): its `nodes()`
runs against minimal stand-ins of launch and launch_ros, and must start what `glider-sim launch` starts."""
import importlib.util
import sys
import types
from pathlib import Path

import yaml

from glider_sim.launcher import graph_nodes, load_fleet
from glider_sim.resources import config_path

LAUNCH_FILE = Path(__file__).resolve().parent.parent / "launch" / "glider_graph.launch.py"


def _stand_ins(monkeypatch):
    class Node:
        def __init__(self, **kw):
            self.kw = kw

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    def module(name, **attrs):
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, m)

    module("launch", LaunchDescription=list)
    module("launch.actions", DeclareLaunchArgument=lambda *a, **k: (a, k), OpaqueFunction=lambda **k: k)
    module("launch.substitutions", LaunchConfiguration=LaunchConfiguration)
    module("launch_ros")
    module("launch_ros.actions", Node=Node)
    spec = importlib.util.spec_from_file_location("glider_graph_launch", LAUNCH_FILE)
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)
    return launch_file


def test_the_launch_file_starts_a_fleet_as_glider_sim_launch_does(monkeypatch):
    launch_file = _stand_ins(monkeypatch)
    fleet = config_path("fleets/two_moorings.yaml")
    nodes = launch_file.nodes({"fleet": str(fleet), "mission": "false", "scenario": "", "out": "BAG"})
    started = [(n.kw["executable"], n.kw["namespace"]) for n in nodes]
    expected = [(exe, ns or None) for _, exe, ns in graph_nodes(load_fleet(fleet)[1])]
    assert started == expected
    assert ("mission_node", "/glider1") in started and ("mission_node", "/glider2") in started
    assert ("pump_node", "/glider2") in started and started[-1] == ("dynamics_node", None)
    recorder = next(n for n in nodes if n.kw["executable"] == "recorder_node")
    assert recorder.kw["parameters"][1] == {"output": "BAG"}
    params = yaml.safe_load(Path(recorder.kw["parameters"][0]).read_text())
    assert params["/**"]["ros__parameters"]["fleet"] == ["glider1", "glider2"]
    assert params["dynamics_node"]["ros__parameters"]["actuator_wait_s"] == 0.0


def test_the_launch_file_starts_every_actuator_of_the_vehicle(monkeypatch, tmp_path):
    """A wingtip Slocum gets its wingtip_node (the old launch file started pump, battery and roll mass
    only)."""
    launch_file = _stand_ins(monkeypatch)
    nodes = launch_file.nodes({"fleet": "", "mission": "false", "scenario": "slocum_yo", "out": "BAG"})
    started = {n.kw["executable"] for n in nodes}
    assert started == {"recorder_node", "pump_node", "battery_node", "wingtip_node", "roll_mass_node",
                       "schedule_node", "dynamics_node"}
