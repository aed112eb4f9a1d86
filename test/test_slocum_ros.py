"""A Slocum mission file through the ROS 2 graph (real rclpy, Fast DDS on loopback): mission_node's
`mission_file` flies comet's nsb3.mi on the G2 graph (config/ros/slocum_nsb3.params.yaml) and the bag
shows its yo; a mission file the reader refuses leaves mission_node up with the reader's error in its
state; mission/start and mission/abort drive it. The recorded run is on a loaded machine. Domains 150-169
only."""
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from rosgraph import ROOT, busy_cores, graph, mission_graph, node_cmd, ros_env, spawn, stop

pytestmark = pytest.mark.ros
PARAMS = ROOT / "config/ros/slocum_nsb3.params.yaml"
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", ROOT.parent / "shared"))   # ../shared beside the repo
NSB3 = SHARED / "data/slocum/comet2019/nsb3/missions/nsb3.mi"
BAD = ROOT / "test/data/slocum/missions"
PARAMS_MISSION = "/work/shared/data/slocum/comet2019/nsb3/missions/nsb3.mi"   # the params file's example
SEABED_M = 45.0          # config/scenarios/slocum_nsb3.yaml
D_ALTITUDE_M = 4.0       # yo10.ma d_target_altitude: on the 45 m seabed the dives turn on it
C_TARGET_M = 3.0         # yo10.ma c_target_depth
HULL_M = 0.3             # never on the seabed


def params(tmp_path, mission: Path, **changes) -> Path:
    text = PARAMS.read_text().replace("../scenarios/slocum_nsb3.yaml",
                                      str(ROOT / "config/scenarios/slocum_nsb3.yaml"))
    text = text.replace(PARAMS_MISSION, str(mission))
    for old, new in changes.items():
        text = text.replace(old, new)
    path = tmp_path / "slocum.params.yaml"
    path.write_text(text)
    return path


def topic_series(bag: Path, topic: str) -> list[tuple[float, object]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [(t * 1e-9, reader.deserialize(raw, c.msgtype).data) for c, t, raw in reader.messages(conns)]


def half_cycles(depths: list[float]) -> list[float]:
    """The depths of the completed turns, in order (dive, climb, dive, ...): the extreme depth of each run
    between two crossings of mid-water; the first run (from the surface at the start) is no turn."""
    mid = 0.5 * (SEABED_M - D_ALTITUDE_M + C_TARGET_M)
    turns, run = [], []
    for z in depths:
        if run and (z > mid) != (run[-1] > mid):
            turns.append(max(run) if run[-1] > mid else min(run))
            run = []
        run.append(z)
    return turns[1:]


@pytest.fixture(scope="module")
def nsb3_bag(tmp_path_factory):
    """nsb3.mi for 30 min of sim time through `glider-sim launch` (the multi-process graph, recorded),
    while two CPU-bound processes hold both cores from before the first node starts until the end."""
    if not NSB3.is_file():
        pytest.skip("comet 2019 data not present")
    tmp = tmp_path_factory.mktemp("slocum")
    out = tmp / "bag"
    with busy_cores(2) as hogs:
        proc = spawn([str(Path(sys.executable).with_name("glider-sim")), "launch", "--config",
                      str(params(tmp, NSB3)), "--out", str(out), "--timeout", "900"],
                     env=ros_env(150), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            log, _ = proc.communicate(timeout=1000)
        finally:
            stop(proc)
        assert all(hog.poll() is None for hog in hogs)             # the load lasted the whole run
    assert proc.returncode == 0, log
    return out


def logged_states(log: Path) -> list[str]:
    """The mission/state texts mission_node logged as it published them ('t = 5 s: <text> at 0.1 m')."""
    return re.findall(r"\]: t = \d+ s: (slocum: .*) at -?[\d.]+ m$", log.read_text(), flags=re.M)


@pytest.mark.slow
def test_the_loaded_nsb3_bag_is_complete_tick_by_tick_with_every_state(nsb3_bag):
    """Flow control and the latched states: the load slows the graph instead of losing data. Every tick
    is in the bag, and every state mission_node published (its log) is in it, in order."""
    from glider_sim.ros.lockstep import lockstep_gaps
    assert lockstep_gaps(nsb3_bag, actuators=3) == {}                  # pump, battery, rudder
    published = logged_states(nsb3_bag.parent / "bag_logs" / "mission_node.log")
    recorded = [s for _, s in topic_series(nsb3_bag, "/glider/mission/state")]
    assert len(published) >= 4                                         # start, prepare_to_dive, yo, end
    assert recorded == published


@pytest.mark.slow
def test_nsb3_through_the_graph_dives_and_climbs_under_the_yo(nsb3_bag):
    """The yo turns each dive on its altitude target above the 45 m seabed and each climb at its 3 m
    target; its pump commands alternate between the clipped d_/c_bpump_value at those turns. The next leg
    starts one control cycle after the target is seen, as in the comet 2019 files, so a climb rises up to
    one cycle's ascent (4 s at up to 0.4 m/s) and the pump's reversal past its target."""
    depths = [z for _, z in topic_series(nsb3_bag, "/glider/depth")]
    assert len(depths) >= 1790                                     # every tick of the 1800 s
    turns = half_cycles(depths)
    dives, climbs = turns[0::2], turns[1::2]
    assert len(dives) >= 2 and len(climbs) >= 2                    # at least two yos in 30 min
    for z in dives:                                                # the altitude band, off the seabed
        assert SEABED_M - D_ALTITUDE_M - 1.5 <= z <= SEABED_M - HULL_M, dives
    for z in climbs:
        assert C_TARGET_M - 2.5 <= z <= C_TARGET_M + 0.5, climbs
    pump = [v for _, v in topic_series(nsb3_bag, "/glider/pump/cmd")]
    signs = [math.copysign(1.0, v) for v in pump]
    changes = [s for i, s in enumerate(signs) if i == 0 or s != signs[i - 1]]
    assert len(changes) >= 2 * len(dives)                          # down, up, down, up ...
    assert all(abs(v) == pytest.approx(233.0) for v in pump)       # +-1000 cc clipped to the pump's +-233
    states = [s for _, s in topic_series(nsb3_bag, "/glider/mission/state")]
    assert any(":yo" in s for s in states) and any(":prepare_to_dive" in s for s in states)
    assert states[-1].endswith("(done: mission_duration_s)")       # the node says why it ended


@pytest.mark.parametrize("name, field, domain", [("bad_behavior.mi", "behavior", 151),
                                                 ("missing_ma.mi", "args_from_file", 152)])
def test_a_refused_mission_file_leaves_mission_node_up_with_the_error_in_its_state(tmp_path, name, field,
                                                                                   domain):
    """mission_node with a mission the reader refuses: no exit, mission/state latched with the reader's
    file:line: field error, and mission/start refused with it."""
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from glider_control.slocum.reader import MissionError, read_mission
    from glider_msgs_py import names
    with pytest.raises(MissionError) as refused:
        read_mission(BAD / name)
    assert refused.value.field == field
    with graph([node_cmd("mission_node", "--ros-args", "--params-file", str(params(tmp_path, BAD / name)))],
               domain) as (client, (proc,)):
        states = []
        client.node.create_subscription(String, names.MISSION_STATE, lambda m: states.append(m.data),
                                        names.latched_qos())
        start = client.node.create_client(Trigger, names.SRV_START)
        assert client.spin(60, until=lambda: bool(states) and start.service_is_ready())
        assert states[-1] == f"error: {refused.value}"
        reply = client.call(start, Trigger.Request())
        assert not reply.success and str(refused.value) in reply.message
        client.spin(2)
        assert proc.poll() is None                                 # still up


def test_start_and_abort_services_drive_the_slocum_mission(tmp_path):
    """autostart off: the stack stays unstarted until mission/start; mission/abort in the yo sets the
    abend abort: the glider climbs and the node ends the mission at the surface, saying why. The mission
    has no duration (mission_duration_s 0): the abort, sent after a wall-time wait, lands at a sim time
    that depends on the graph's speed, and only the surfacing may end it."""
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from glider_msgs_py import names
    if not NSB3.is_file():
        pytest.skip("comet 2019 data not present")
    path = params(tmp_path, NSB3, **{"autostart: true": "autostart: false",
                                     "wait_for_recorder: true": "wait_for_recorder: false",
                                     "mission_duration_s: 1800.0": "mission_duration_s: 0.0"})
    commands = mission_graph(("pump", "battery", "rudder"), "--params-file", str(path))
    with graph(commands, 153) as (client, procs):
        mission_node = procs[3]
        states = []
        client.node.create_subscription(String, names.MISSION_STATE, lambda m: states.append(m.data),
                                        names.latched_qos())
        start = client.node.create_client(Trigger, names.SRV_START)
        abort = client.node.create_client(Trigger, names.SRV_ABORT)
        assert client.spin(60, until=lambda: start.service_is_ready() and abort.service_is_ready())
        assert client.spin(30, until=lambda: bool(states))
        assert states[-1] == "slocum: waiting for mission/start"
        assert client.call(start, Trigger.Request()).success
        assert client.spin(180, until=lambda: any(":yo" in s for s in states))
        client.spin(3)                                             # under way in the dive
        reply = client.call(abort, Trigger.Request())
        assert reply.success and "mission/abort service" in reply.message
        ended = "(done: aborted: mission/abort service)"
        assert client.spin(300, until=lambda: any(s.endswith(ended) for s in states)), states[-3:]
        assert client.spin(60, until=lambda: mission_node.poll() is not None)   # and the node ends with it
        assert mission_node.returncode == 0
        assert states[-1].endswith(ended)                          # nothing after the end
