"""mission_node in the ROS 2 graph (real rclpy, Fast DDS on loopback): the default mission, moved
onto a 500 m seabed, gives the engine's state sequence and surfacings, and its recording is complete
on a loaded machine; services and parameters drive it."""
import math
import sys
from pathlib import Path

import pytest
from rosgraph import ROOT, busy_cores, graph, mission_graph

pytestmark = pytest.mark.ros
MISSION = ROOT / "config/missions/virtual_mooring.yaml"
PARAMS = ROOT / "config/ros/mission.params.yaml"
SEABED_M = 500.0
CYCLES = 2


@pytest.fixture(scope="module")
def shallow_mission(tmp_path_factory):
    """The default mission on a 500 m seabed with a 10 min sleep, two cycles
    (glider_sim.forecast.truth.shallow_variant): ~4.5 h of sim time instead of ~18.7 h, with every
    state of both cycles, a GPS correction between them and three surfacings to compare."""
    from glider_sim.forecast.truth import shallow_variant
    return shallow_variant(MISSION, tmp_path_factory.mktemp("shallow") / "shallow_mooring.yaml",
                           seabed_m=SEABED_M, cycles=CYCLES)


@pytest.fixture(scope="module")
def engine_run(shallow_mission):
    from glider_control.config import load_mission
    from glider_control.runner import MissionRunner
    return MissionRunner(load_mission(shallow_mission)).run()


@pytest.fixture(scope="module")
def loaded_run(shallow_mission, tmp_path_factory):
    """The shallow mission through the multi-process graph, recorded, while two CPU-bound processes
    hold both cores from before the first node starts until the last one has exited."""
    from glider_sim.ros.launcher import failed_nodes, launch
    tmp = tmp_path_factory.mktemp("mission")
    params = tmp / "mission.params.yaml"
    params.write_text(PARAMS.read_text().replace("../missions/virtual_mooring.yaml", str(shallow_mission)))
    out = tmp / "bag"
    with busy_cores(2) as hogs:
        result = launch(params, out, timeout_s=1200, env={"ROS_DOMAIN_ID": "61"})
        assert all(hog.poll() is None for hog in hogs)        # the load lasted the whole run
    assert not failed_nodes(result), failed_nodes(result)
    return out


@pytest.fixture(scope="module")
def graph_track(loaded_run, shallow_mission):
    from glider_control import report
    from glider_control.config import load_mission
    mission = load_mission(shallow_mission)
    return report.from_bag(loaded_run, mission.config, mission.scenario.environment), mission


def test_recording_on_a_loaded_machine_is_complete_and_opens_in_rosbags(loaded_run, engine_run):
    """Flow control: the load slows the graph instead of losing data. Every tick is in the bag,
    and rosbags (a third-party reader that needs the MCAP summary and end magic) opens it."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from glider_msgs_py.bag import read_metadata
    from glider_sim.ros.lockstep import lockstep_gaps
    assert lockstep_gaps(loaded_run, actuators=3) == {}       # pump, battery, roll mass
    with AnyReader([loaded_run], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        counts = {}
        for connection, _t, _raw in reader.messages():
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
        depths = [reader.deserialize(raw, c.msgtype).data
                  for c, _t, raw in reader.messages(connections=[c for c in reader.connections
                                                                 if c.topic == "/glider/depth"])]
    # the whole mission, at 1 s ticks: as long as on the engine (the graph's transitions are within
    # 5 % of the engine's, test_graph_mission_gives_the_engine_state_sequence_and_surfacings)
    engine_end_s = next(e["t"] for e in engine_run.controller.events
                        if e["transition"] and e["state"] == "COMPLETE")
    assert counts["/glider/tick_ack"] == pytest.approx(engine_end_s, rel=0.05)
    assert max(depths) > SEABED_M - 5.0                       # down to the 500 m seabed
    meta = read_metadata(loaded_run)
    assert meta["message_count"] == sum(counts.values())


def test_mission_node_is_installed_for_ros2_run():
    import os
    os.environ["AMENT_PREFIX_PATH"] = sys.prefix + os.pathsep + os.environ.get("AMENT_PREFIX_PATH", "")
    from ament_index_python.packages import get_package_prefix, get_package_share_directory
    exe = Path(get_package_prefix("glider_sim")) / "lib/glider_sim/mission_node"
    assert exe.is_file() and os.access(exe, os.X_OK)
    share = Path(get_package_share_directory("glider_sim"))
    for rel in ("config/missions/virtual_mooring.yaml", "config/ros/mission.params.yaml"):
        assert (share / rel).is_file(), rel


def test_graph_mission_gives_the_engine_state_sequence_and_surfacings(engine_run, graph_track):
    from glider_control import report
    track, mission = graph_track
    ctl = engine_run.controller
    engine_states = [(e["t"], e["state"]) for e in ctl.events if e["transition"]]
    assert [s for _, s in track.transitions] == [s for _, s in engine_states]
    for (tg, _), (te, _) in zip(track.transitions, engine_states):
        assert tg == pytest.approx(te, rel=0.05, abs=60.0)
    graph_fixes = report.surfacings(track, mission.config.circle_radius_m)
    engine_fixes = report.surfacings(report.from_runner(engine_run), mission.config.circle_radius_m)
    assert len(graph_fixes) == len(engine_fixes) == 3
    for g, e in zip(graph_fixes, engine_fixes):
        # within 5 % of the distance from the mooring point (and of the watch radius)
        miss = math.hypot(g["north_m"] - e["north_m"], g["east_m"] - e["east_m"])
        assert miss <= 0.05 * max(e["distance_m"], mission.config.circle_radius_m)
        assert g["inside"] == e["inside"]
    assert set(track.energy_wh) >= {"DIVE", "BRAKE", "SLEEP", "ASCEND", "SURFACE"}
    assert sum(track.energy_wh.values()) == pytest.approx(sum(ctl.energy_j.values()) / 3600.0, rel=0.05)


def test_start_abort_services_and_parameter_checks(tmp_path):
    """autostart off: nothing happens until /start; /abort mid-dive ends in EMERGENCY_ASCENT at the
    surface with the reason published; an invalid parameter change is refused."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from glider_msgs_py import names
    domain = 62
    params = tmp_path / "mission.params.yaml"
    params.write_text(PARAMS.read_text().replace("../missions/virtual_mooring.yaml", str(MISSION))
                      .replace("autostart: true", "autostart: false")
                      .replace("wait_for_recorder: true", "wait_for_recorder: false"))
    with graph(mission_graph(("pump", "battery", "roll_mass"), "--params-file", str(params)),
               domain) as (client, procs):
        states = []
        client.node.create_subscription(String, names.MISSION_STATE, lambda m: states.append(m.data),
                                        names.reliable_qos())
        start = client.node.create_client(Trigger, names.SRV_START)
        abort = client.node.create_client(Trigger, names.SRV_ABORT)
        set_params = client.node.create_client(SetParameters, "mission_node/set_parameters")
        assert client.spin(60, until=lambda: start.service_is_ready() and abort.service_is_ready()
                           and set_params.service_is_ready())
        bad = client.call(set_params, SetParameters.Request(
            parameters=[Parameter("watch_circle_radius_m", value=0.0).to_parameter_msg()]))
        assert not bad.results[0].successful and "circle_radius_m" in bad.results[0].reason
        client.spin(3)
        assert states == ["IDLE"] or states == []             # waiting for /start
        assert client.call(start, Trigger.Request()).success
        assert client.spin(120, until=lambda: "DIVE" in states)
        client.spin(2)
        reply = client.call(abort, Trigger.Request())
        assert reply.success and "abort_requested" in reply.message
        assert client.spin(180,
                           until=lambda: procs[3].poll() is not None)   # mission_node exits at the surface
        client.spin(1)
        assert states[-1] == "EMERGENCY_ASCENT: abort_requested"
        assert procs[3].returncode == 0
