"""All graph nodes composed in one process and one executor (same topics, same lockstep)."""
from __future__ import annotations

import sys

from glider_sim.nodes.common import run_nodes


def main(argv=None) -> int:
    from glider_sim.nodes.actuator_node import ActuatorNode
    from glider_sim.nodes.dynamics_node import DynamicsNode
    from glider_sim.nodes.recorder_node import RecorderNode
    argv = sys.argv if argv is None else argv
    if "--mission" in argv:
        from glider_sim.nodes.mission_node import MissionNode as Controller
    else:
        from glider_sim.nodes.schedule_node import ScheduleNode as Controller
    actuators = [a for a in ("pump", "battery", "wingtip", "roll_mass") if f"--{a}" in argv]
    factories = [DynamicsNode, Controller] + [lambda a=a: ActuatorNode(a) for a in actuators]
    if "--record" in argv:
        factories.insert(0, RecorderNode)
    return run_nodes(factories, argv)


if __name__ == "__main__":
    sys.exit(main())
