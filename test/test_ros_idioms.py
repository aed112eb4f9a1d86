"""The graph as ROS 2 tools see it: `ros2 param describe` (through the DescribeParameters service),
`-r __ns:=/glider2` moving a vehicle with no code of ours, a late `ros2 topic echo --once` (with the
QoS it would pick) getting the current /clock and mission state, and the one rclpy call that is not
documented API (the recorder's batch take). Every process runs in its own process group."""
import math
import time

import pytest
from rosgraph import ROOT, RosClient, graph, mission_graph, node_cmd
from test_graph_ros import YO

pytestmark = pytest.mark.ros
MISSION_PARAMS = ROOT / "config/ros/mission.params.yaml"
MISSION = ROOT / "config/missions/virtual_mooring.yaml"


def describe(client, node: str) -> dict:
    """What `ros2 param describe <node> <every parameter>` shows: name -> ParameterDescriptor."""
    from rcl_interfaces.srv import DescribeParameters, ListParameters
    listing = client.node.create_client(ListParameters, f"{node}/list_parameters")
    describing = client.node.create_client(DescribeParameters, f"{node}/describe_parameters")
    assert client.spin(90, until=lambda: listing.service_is_ready() and describing.service_is_ready()), node
    names = client.call(listing, ListParameters.Request()).result.names
    descriptors = client.call(describing, DescribeParameters.Request(names=names)).descriptors
    return {d.name: d for d in descriptors}


def test_every_parameter_of_every_node_has_a_description_a_type_and_its_range(tmp_path):
    """Every node class of the package: dynamics, mission, actuator and recorder nodes composed in one
    process, schedule_node and bag_player on their own."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from glider_msgs_py.bag import BagWriter
    from glider_sim.ros.lockstep import MAX_WINDOW_TICKS
    domain = 64
    bag = tmp_path / "tiny"          # one message on a hidden topic (unrecorded): the player waits
    writer = BagWriter(bag)
    writer.add_topic("/_unheard", "std_msgs/msg/Float64")
    writer.write("/_unheard", serialize_message(Float64()), 0)
    writer.close()
    commands = [
        node_cmd("single_process", "--record", "--vehicle", "/:mission_node:pump,battery,roll_mass",
                 "--ros-args", "--params-file", str(MISSION_PARAMS), "-p", f"scenario:={MISSION}",
                 "-p", f"output:={tmp_path / 'bag'}", "-p", "autostart:=false"),
        node_cmd("schedule_node", "--ros-args", "-r", "__ns:=/elsewhere", "-p", f"scenario:={YO}"),
        node_cmd("bag_player", "--ros-args", "-p", f"bag:={bag}", "-p", "publish_clock:=false",
                 "-p", "wait_for_subscribers_s:=120"),
    ]
    with graph(commands, domain, stdout=None, stderr=None) as (client, _procs):
        nodes = ["/glider/dynamics_node", "/glider/mission_node", "/glider/pump_node", "/glider/battery_node",
                 "/glider/roll_mass_node", "/recorder_node", "/elsewhere/schedule_node", "/bag_player"]
        described = {node: describe(client, node) for node in nodes}
    for node, params in described.items():
        assert {"use_sim_time", "start_type_description_service"} <= set(params), node
        for name, d in params.items():
            assert d.description.strip(), f"{node}: parameter {name} has no description"
            assert d.type != ParameterType.PARAMETER_NOT_SET, f"{node}: parameter {name} has no type"
    dynamics, mission = described["/glider/dynamics_node"], described["/glider/mission_node"]
    assert {"scenario", "dt", "lockstep_controllers", "recorder_window_ticks", "fleet"} <= set(dynamics)
    window = dynamics["recorder_window_ticks"].integer_range[0]
    assert (window.from_value, window.to_value) == (1, MAX_WINDOW_TICKS)
    assert dynamics["lockstep_controllers"].type == ParameterType.PARAMETER_STRING_ARRAY
    lat = mission["watch_circle_lat_deg"].floating_point_range[0]
    assert (lat.from_value, lat.to_value) == (-90.0, 90.0)
    assert mission["cycles"].type == ParameterType.PARAMETER_INTEGER
    assert mission["watch_circle_radius_m"].floating_point_range[0].to_value == math.inf
    assert {"output", "topics", "chunk_period_s", "idle_priority"} <= set(described["/recorder_node"])
    assert {"bag", "rate", "publish_clock"} <= set(described["/bag_player"])


def echo_qos(node, topic: str):
    """The QoS `ros2 topic echo` subscribes with (ros2cli.qos.choose_qos, without --qos options): the
    sensor-data profile, reliable if every publisher is, transient local if every publisher is."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy, qos_profile_sensor_data
    offered = [i.qos_profile for i in node.get_publishers_info_by_topic(topic)]
    assert offered, f"nobody publishes {topic}"
    qos = qos_profile_sensor_data
    qos = type(qos)(history=qos.history, depth=qos.depth, reliability=qos.reliability,
                    durability=qos.durability)
    if all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered):
        qos.reliability = ReliabilityPolicy.RELIABLE
    if all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered):
        qos.durability = DurabilityPolicy.TRANSIENT_LOCAL
    return qos


@pytest.fixture(scope="module")
def glider2(tmp_path_factory):
    """The mission graph's nodes (dynamics_node, mission_node, the actuator nodes) each started with
    `-r __ns:=/glider2`, a paused mission (autostart false); a client node in /glider2."""
    params = ["-r", "__ns:=/glider2", "--params-file", str(MISSION_PARAMS),
              "-p", f"scenario:={MISSION}", "-p", "autostart:=false", "-p", "wait_for_recorder:=false",
              "-p", "real_time_factor:=20.0"]
    with graph(mission_graph(("pump", "battery", "roll_mass"), *params), 65, namespace="/glider2",
               stdout=None, stderr=None) as (client, _procs):
        yield client


def test_a_node_started_with_ns_glider2_uses_glider2(glider2):
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import Trigger

    from glider_msgs_py import names
    client = glider2
    clock = []
    client.node.create_subscription(Clock, names.CLOCK, lambda m: clock.append(m.clock.sec),
                                    names.reliable_qos())
    start = client.node.create_client(Trigger, names.SRV_START)
    assert client.node.resolve_service_name(names.SRV_START) == "/glider2/mission/start"
    assert client.spin(90, until=lambda: start.service_is_ready() and clock and clock[-1] >= 20), clock[-3:]
    nodes = set(client.node.get_fully_qualified_node_names())
    assert {"/glider2/dynamics_node", "/glider2/mission_node", "/glider2/pump_node"} <= nodes
    topics = {t for t, _ in client.node.get_topic_names_and_types()}
    assert {"/clock", "/glider2/odom", "/glider2/status", "/glider2/tick_ack", "/glider2/mission/state",
            "/glider2/pump/cmd", "/glider2/actuators"} <= topics
    assert not [t for t in topics if t.startswith("/glider/")]
    # the lockstep runs: the mission node acknowledges under its namespaced name
    ticked = clock[-1]
    assert client.spin(30, until=lambda: clock[-1] >= ticked + 20)


def test_a_late_echo_gets_the_current_clock_and_the_current_mission_state(glider2):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from glider_msgs_py import names
    client = glider2
    clock, states = [], []
    client.node.create_subscription(Clock, names.CLOCK, lambda m: clock.append(m.clock.sec),
                                    names.reliable_qos())
    client.node.create_subscription(String, names.MISSION_STATE, lambda m: states.append(m.data),
                                    echo_qos(client.node, "/glider2/mission/state"))
    assert client.spin(60, until=lambda: states and clock and clock[-1] >= 30)
    assert states == ["IDLE"]
    start = client.node.create_client(Trigger, names.SRV_START)
    assert client.spin(30, until=start.service_is_ready)
    assert client.call(start, Trigger.Request()).success
    assert client.spin(120, until=lambda: len(states) >= 2), states        # PRE_DIVE, then DIVE ...
    client.spin(1.0)
    now_clock, now_state = clock[-1], states[-1]
    late_clock, late_states = [], []
    client.node.create_subscription(Clock, names.CLOCK, lambda m: late_clock.append(m.clock.sec),
                                    echo_qos(client.node, names.CLOCK))
    client.node.create_subscription(String, names.MISSION_STATE, lambda m: late_states.append(m.data),
                                    echo_qos(client.node, "/glider2/mission/state"))
    assert client.spin(30, until=lambda: late_clock and late_states)
    assert late_clock[0] >= now_clock, (late_clock[:3], now_clock)        # not the backlog from t = 0
    assert late_states[0] != "IDLE"
    assert late_states[0] in states[states.index(now_state):], (late_states, states)
    assert len(late_states) <= len(states) - states.index(now_state)      # no history first


def test_the_recorder_batch_take_still_returns_raw_bytes_and_the_source_timestamp():
    """recorder_node.take_raw calls `Subscription.handle.take_message(msg_type, raw)`, which rclpy's
    executor uses but does not document: this fails if rclpy changes it."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    from glider_msgs_py import names
    from glider_sim.ros.nodes.recorder_node import take_raw
    client = RosClient(66)
    try:
        reader = client.node.create_subscription(Float64, "depth", lambda _m: None, names.reliable_qos(),
                                                 raw=True)
        pub = client.node.create_publisher(Float64, "depth", names.reliable_qos())
        before = time.time_ns()
        for k in range(3):
            pub.publish(Float64(data=float(k)))
        taken = []
        deadline = time.monotonic() + 10.0
        while len(taken) < 3 and time.monotonic() < deadline:
            taken += list(take_raw(reader))
            time.sleep(0.01)
    finally:
        client.close()
    assert [data for data, _ in taken] == [serialize_message(Float64(data=float(k))) for k in range(3)]
    for _, info in taken:
        assert isinstance(info["source_timestamp"], int)
        assert before - 10**9 <= info["source_timestamp"] <= time.time_ns()
