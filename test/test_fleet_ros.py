"""Several gliders in one graph: a namespace per vehicle (/glider1/..., /glider2/...), one /clock,
one recorder, each glider with its own actuator nodes and mission node, from one fleet file."""
import math
import subprocess
import sys

import pytest
import yaml

pytestmark = pytest.mark.ros
CIRCLES = {"glider1": (34.0, 139.5), "glider2": (34.02, 139.5)}
SURFACE_S = 60.0         # seabed sleep and Iridium window [s]


def fleet_file(tmp_path):
    """The shipped fleet, each glider on the default mission moved onto a 500 m seabed for one
    cycle (glider_sim.forecast.truth.shallow_variant), with 1 min of sleep and of Iridium window
    (SURFACE_S) instead of 10: ~1.9 h of sim time instead of ~19 h."""
    from glider_sim.forecast.truth import shallow_variant
    from glider_sim.ros.resources import config_path
    fleet = yaml.safe_load(config_path("fleets/two_moorings.yaml").read_text())
    fleet["params"] = str(config_path("ros/mission.params.yaml"))
    mission = shallow_variant(config_path("missions/virtual_mooring.yaml"), tmp_path / "shallow.yaml")
    data = yaml.safe_load(mission.read_text())
    data["mission"]["states"]["surface"]["transmit_s"] = SURFACE_S
    data["mission"]["states"]["sleep"]["duration_s"] = SURFACE_S
    mission.write_text(yaml.safe_dump(data))
    for glider in fleet["gliders"].values():
        glider["scenario"] = str(mission)
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump(fleet))
    return path


@pytest.fixture(scope="module")
def fleet_bag(tmp_path_factory):
    from glider_sim.ros.launcher import failed_nodes, launch
    tmp = tmp_path_factory.mktemp("fleet")
    out = tmp / "bag"
    result = launch(None, out, fleet=fleet_file(tmp), timeout_s=1200, env={"ROS_DOMAIN_ID": "63"})
    assert not failed_nodes(result), failed_nodes(result)
    assert set(result["exit_codes"]) >= {"glider1/mission_node", "glider2/mission_node", "glider1/pump_node",
                                         "glider2/roll_mass_node", "dynamics_node", "recorder_node"}
    return out


def test_each_glider_finishes_its_mission_and_every_topic_belongs_to_a_glider(fleet_bag):
    from glider_msgs_py.bag import decode_bag, read_metadata
    topics = {e["topic_metadata"]["name"] for e in read_metadata(fleet_bag)["topics_with_message_count"]}
    shared = {"/clock"}
    assert not {t for t in topics if t.startswith("/glider/")}          # no vehicle left unnamespaced
    for topic in topics - shared:
        assert topic.split("/")[1] in CIRCLES, topic
    for name in CIRCLES:
        own = {f"/{name}/odom", f"/{name}/actuators", f"/{name}/mission/state", f"/{name}/tick_ack"}
        assert own <= topics
    states = {name: [] for name in CIRCLES}
    fixes = {name: [] for name in CIRCLES}
    for topic, _type, _t, msg in decode_bag(fleet_bag):
        name = topic.split("/")[1]
        if topic.endswith("/mission/state"):
            states[name].append(msg.data)
        elif topic.endswith("/gps/fix"):
            fixes[name].append((msg.latitude, msg.longitude))
    for name, (lat, lon) in CIRCLES.items():
        assert states[name] == ["PRE_DIVE", "DIVE", "BRAKE", "SLEEP", "ASCEND", "SURFACE", "COMPLETE"], states
        last_lat, last_lon = fixes[name][-1]                             # the surfacing after the cycle
        north = (last_lat - lat) * 111_195.0
        east = (last_lon - lon) * 111_195.0 * math.cos(math.radians(lat))
        assert math.hypot(north, east) < 1500.0, (name, north, east)      # inside its own watch circle
    (a_lat, _), (b_lat, _) = fixes["glider1"][-1], fixes["glider2"][-1]
    assert (b_lat - a_lat) * 111_195.0 > 700.0                         # glider2 went to its own circle


def test_the_fleet_bag_is_complete_for_each_glider(fleet_bag):
    """Every tick of each glider once; only /clock and the sensors have volatile writers, every
    other writer (the mission nodes' acks and commands too) keeps its history for a reader that
    matched it late."""
    from glider_msgs_py import names
    from glider_sim.ros.lockstep import lockstep_gaps, volatile_writers
    for name in CIRCLES:
        assert lockstep_gaps(fleet_bag, actuators=3, namespace=f"/{name}") == {}, name
    volatile = set(volatile_writers(fleet_bag))
    assert {"/clock", "/glider1/odom", "/glider2/status"} <= volatile
    assert volatile <= {names.full_name(t, f"/{name}") for t in names.VOLATILE_TOPICS for name in CIRCLES}


def test_a_bad_fleet_file_names_the_field(tmp_path):
    bad = tmp_path / "fleet.yaml"
    bad.write_text("gliders:\n  glider1: {parameters: {cycles: 1}}\n")
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", "launch", "--fleet", str(bad),
                           "--out", str(tmp_path / "bag")], capture_output=True, text=True, timeout=120,
                          start_new_session=True)
    assert proc.returncode == 2 and "gliders.glider1.scenario" in proc.stderr and str(bad) in proc.stderr
