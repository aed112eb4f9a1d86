"""launch/glider_graph.launch.py without the `launch` package (pip installs have none): it runs
against stand-ins of the launch and launch_ros classes it uses, which resolve a node's namespace as
launch_ros does (a GroupAction scopes a PushRosNamespace; a relative namespace goes below the one
pushed before it, an absolute one replaces it). It must start what `glider-sim launch` starts, in
the namespaces the nodes then resolve their relative topics in, and declare every argument it reads."""
import importlib.util
import sys
import types
from pathlib import Path

import yaml

from glider_sim.ros.launcher import graph_nodes, load_fleet
from glider_sim.ros.resources import config_path

LAUNCH_FILE = Path(__file__).resolve().parent.parent / "launch" / "glider_graph.launch.py"


def _push(outer: str | None, namespace: str) -> str:
    """launch_ros: PushRosNamespace(namespace) after `outer` (None: nothing pushed)."""
    if namespace.startswith("/") or not outer:
        combined = namespace
    else:
        combined = outer.rstrip("/") + "/" + namespace
    return "/" + combined.strip("/")


class Args(dict):
    """The launch context: argument values; records which arguments the launch file reads."""

    def __init__(self, values):
        super().__init__(values)
        self.read = set()


def _stand_ins(monkeypatch):
    declared = {}

    class Node:
        def __init__(self, **kw):
            self.kw = kw

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            context.read.add(self.name)
            return context[self.name]

    class PushRosNamespace:
        def __init__(self, namespace):
            self.namespace = namespace

    class GroupAction:
        def __init__(self, actions):
            self.actions = list(actions)

    def declare(name, default_value="", description=""):
        assert description, f"launch argument '{name}' has no description"
        declared[name] = default_value
        return name

    def module(name, **attrs):
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, m)

    module("launch", LaunchDescription=list)
    module("launch.actions", DeclareLaunchArgument=declare, GroupAction=GroupAction,
           OpaqueFunction=lambda function: function)
    module("launch.substitutions", LaunchConfiguration=LaunchConfiguration)
    module("launch_ros")
    module("launch_ros.actions", Node=Node, PushRosNamespace=PushRosNamespace)
    spec = importlib.util.spec_from_file_location("glider_graph_launch", LAUNCH_FILE)
    launch_file = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(launch_file)
    return launch_file, declared


def run(monkeypatch, outer: str | None = None, **given):
    """`ros2 launch glider_sim glider_graph.launch.py name:=value ...` (under PushRosNamespace(outer)):
    [(executable, namespace the node runs in, Node kwargs)], the declared arguments, those read."""
    launch_file, defaults = _stand_ins(monkeypatch)
    description = launch_file.generate_launch_description()
    declared = {a for a in description if isinstance(a, str)}
    context = Args({**defaults, **given})
    opaque = [a for a in description if callable(a)]
    assert len(opaque) == 1
    started = []
    for group in opaque[0](context):
        namespace = outer
        for action in group.actions:
            if hasattr(action, "namespace"):          # PushRosNamespace
                pushed = action.namespace
                if not isinstance(pushed, str):
                    pushed = pushed.perform(context)
                namespace = _push(namespace, pushed)
            else:
                assert "namespace" not in action.kw, "the namespace comes from a PushRosNamespace"
                started.append((action.kw["executable"], namespace or "/", action.kw))
    return started, declared, defaults, context.read


def test_the_launch_file_declares_what_it_reads_with_the_documented_defaults(monkeypatch):
    started, declared, defaults, read = run(monkeypatch)
    assert declared == {"mission", "scenario", "fleet", "namespace", "out"}
    assert read <= declared
    assert defaults == {"mission": "false", "scenario": "", "fleet": "", "namespace": "glider",
                        "out": "glider_bag"}


def test_one_glider_runs_in_the_namespace_argument(monkeypatch):
    started, *_ = run(monkeypatch)
    where = {exe: ns for exe, ns, _ in started}
    assert where == {"recorder_node": "/", "pump_node": "/glider", "battery_node": "/glider",
                     "roll_mass_node": "/glider", "schedule_node": "/glider", "dynamics_node": "/glider"}
    started, *_ = run(monkeypatch, mission="true", namespace="glider2")
    where = {exe: ns for exe, ns, _ in started}
    assert where["mission_node"] == where["dynamics_node"] == where["pump_node"] == "/glider2"
    assert where["recorder_node"] == "/"


def test_an_outer_push_ros_namespace_moves_the_whole_graph(monkeypatch):
    started, *_ = run(monkeypatch, outer="/sea_trial", mission="true")
    where = {exe: ns for exe, ns, _ in started}
    assert where["mission_node"] == where["dynamics_node"] == "/sea_trial/glider"
    assert where["recorder_node"] == "/sea_trial"
    fleet = str(config_path("fleets/two_moorings.yaml"))
    started, *_ = run(monkeypatch, outer="/sea_trial", fleet=fleet)
    assert ("mission_node", "/sea_trial/glider1") in [(e, n) for e, n, _ in started]
    assert [n for e, n, _ in started if e == "dynamics_node"] == ["/sea_trial"]


def test_the_launch_file_starts_a_fleet_as_glider_sim_launch_does(monkeypatch):
    fleet = config_path("fleets/two_moorings.yaml")
    nodes, *_ = run(monkeypatch, fleet=str(fleet), out="BAG")
    started = [(exe, ns) for exe, ns, _ in nodes]
    expected = [(exe, "/" + ("glider" if ns is None else ns))
                for _, exe, ns in graph_nodes(load_fleet(fleet)[1])]
    assert started == expected
    assert ("mission_node", "/glider1") in started and ("mission_node", "/glider2") in started
    assert ("pump_node", "/glider2") in started and started[-1] == ("dynamics_node", "/")
    recorder = next(kw for exe, _, kw in nodes if exe == "recorder_node")
    assert recorder["parameters"][1] == {"output": "BAG"}
    params = yaml.safe_load(Path(recorder["parameters"][0]).read_text())
    assert params["/**"]["ros__parameters"]["fleet"] == ["glider1", "glider2"]
    assert params["/**/dynamics_node"]["ros__parameters"]["actuator_wait_s"] == 0.0


def test_the_launch_file_starts_every_actuator_of_the_vehicle(monkeypatch):
    """A wingtip Slocum gets its wingtip_node (the old launch file started pump, battery and roll mass
    only)."""
    nodes, *_ = run(monkeypatch, scenario="slocum_yo", out="BAG")
    started = {exe for exe, _, _ in nodes}
    assert started == {"recorder_node", "pump_node", "battery_node", "wingtip_node", "roll_mass_node",
                       "schedule_node", "dynamics_node"}
