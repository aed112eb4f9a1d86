"""All graph nodes composed in one process and one executor (same topics, same lockstep).

    python -m glider_sim.ros.nodes.single_process [--record] --vehicle NS:CONTROLLER:ACTUATOR,... ...
        --ros-args --params-file FILE

One `--vehicle` per vehicle: its namespace ('/' for the single vehicle in the nodes' default
namespace, /glider), its controller (mission_node or schedule_node) and its actuator nodes. With
namespaces (a fleet) dynamics_node runs in the root namespace, where the fleet's namespaces are.
"""
from __future__ import annotations

import sys

from glider_msgs_py import names
from glider_sim.ros.nodes.actuator_node import ActuatorNode
from glider_sim.ros.nodes.common import run_nodes
from glider_sim.ros.nodes.dynamics_node import DynamicsNode
from glider_sim.ros.nodes.mission_node import MissionNode
from glider_sim.ros.nodes.recorder_node import RecorderNode
from glider_sim.ros.nodes.schedule_node import ScheduleNode


def vehicles(argv: list[str]) -> list[tuple[str, str, list[str]]]:
    """(namespace, controller, actuators) of each `--vehicle NS:CONTROLLER:ACT1,ACT2` argument."""
    out = []
    for i, arg in enumerate(argv[:-1]):
        if arg == "--vehicle":
            namespace, controller, actuators = argv[i + 1].split(":")
            namespace = "" if namespace == "/" else namespace
            out.append((namespace, controller, [a for a in actuators.split(",") if a]))
    return out


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    controllers = {"mission_node": MissionNode, "schedule_node": ScheduleNode}
    plan = vehicles(argv)
    fleet = any(namespace for namespace, _, _ in plan)
    factories = [lambda: DynamicsNode(namespace="/") if fleet else DynamicsNode()]
    for namespace, controller, actuators in plan:
        namespace = namespace or names.NAMESPACE
        factories.append(lambda c=controllers[controller], ns=namespace: c(namespace=ns))
        factories += [lambda a=a, ns=namespace: ActuatorNode(a, namespace=ns) for a in actuators]
    if "--record" in argv:
        factories.insert(0, RecorderNode)
    return run_nodes(factories, argv)


if __name__ == "__main__":
    sys.exit(main())
