"""The graph's vocabulary: topic and service names, QoS profiles and frame ids (REP-103/105).

Earth frame `map` (and `odom`) is ENU, the body frame `base_link` is FLU; the engine works in
NED/FRD and glider_msgs_py.convert does the conversion.
"""
from __future__ import annotations

NAMESPACE = "/glider"

CLOCK = "/clock"
ODOM = "/glider/odom"
PRESSURE = "/glider/pressure"
DEPTH = "/glider/depth"
IMU = "/glider/imu"
ALTIMETER = "/glider/altimeter"
GPS_FIX = "/glider/gps/fix"
ACTUATORS = "/glider/actuators"              # sensor_msgs/JointState, one joint per actuator node
POWER = "/glider/power"                      # diagnostic_msgs/DiagnosticArray, per-actuator power and energy
STATUS = "/glider/status"                    # diagnostic_msgs/DiagnosticArray: simulation truth
TICK_ACK = "/glider/tick_ack"                # std_msgs/Header (frame_id = node): a controller ended a tick
MISSION_STATE = "/glider/mission/state"      # std_msgs/String
MISSION_DIAGNOSTICS = "/glider/mission/diagnostics"
LEAK = "/glider/faults/leak"                 # std_msgs/Bool: a leak detector input (fault injection)
DROP_WEIGHT = "/glider/drop_weight/cmd"      # std_msgs/Float64: kg of emergency weight released

# actuator name -> (command topic, joint name, unit of the Float64 command)
ACTUATOR_TOPICS = {
    "pump": ("/glider/pump/cmd", "pump_cc", "cm^3, + = more buoyant"),
    "battery": ("/glider/battery/cmd", "battery_mm", "mm, + = forward"),
    "wingtip": ("/glider/wingtip/cmd", "wingtip_deg", "deg, + = rolls to starboard"),
    "roll_mass": ("/glider/roll_mass/cmd", "roll_mass_mm", "mm, + = starboard"),
    "rudder": ("/glider/rudder/cmd", "rudder_deg", "deg, + = turns to starboard"),
}

# recorder_node takes its subscriptions' messages in batches from a node no executor spins (one
# wake-up per batch instead of one per message); the graph sees the subscriptions under this name
RECORDER_READER = "recorder_node_reader"
# std_msgs/Header from recorder_node: stamp = the last /clock it has written to the bag (flow control)
RECORDER_PROGRESS = "/recorder/progress"

SRV_START = "/glider/mission/start"
SRV_ABORT = "/glider/mission/abort"
SRV_PAUSE_AT_SURFACE = "/glider/mission/pause_at_surface"

FRAME_MAP = "map"
FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
FRAME_PRESSURE = "pressure_sensor"
FRAME_ALTIMETER = "altimeter"
FRAME_GPS = "gps"


def vehicle_namespace(node_namespace: str) -> str:
    """The vehicle a node belongs to: its ROS namespace (`-r __ns:=/glider1` in a fleet), or /glider
    for a node in the root namespace (the single-vehicle graph)."""
    return NAMESPACE if node_namespace in ("", "/") else "/" + node_namespace.strip("/")


def in_namespace(topic: str, namespace: str) -> str:
    """A vehicle topic or service of this module (/glider/...) in `namespace` (/glider1/...); /clock
    and the recorder's topic are shared by the whole graph and stay as they are."""
    if not topic.startswith(NAMESPACE + "/"):
        return topic
    return vehicle_namespace(namespace) + topic[len(NAMESPACE):]


def reliable_qos(depth: int = 100):
    """Reliable, volatile, keep-last: used for every graph topic so that lockstep never loses a tick."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def recorded_qos(depth: int):
    """The per-tick topics: reliable, keep-last `depth` (the recorder may lag that far behind), and
    transient local, so that a recorder whose reader matched a writer late still gets what the writer
    sent before. Under load the reader side of a match can trail the writer side by hundreds of ticks:
    the writers had matched the recorder (the start-up check), its reader had not matched them, and a
    volatile reader would drop those messages."""
    return latched_qos(depth)


# History of the state topics (mission state and diagnostics): a late subscriber gets up to this many
# past messages, the newest last. More than a mission emits within the recorder's flow-control window,
# so the recorder (which may lag that far) loses none of them either.
STATE_HISTORY = 100


def latched_qos(depth: int = 1):
    """Reliable, transient local, keep-last: a late subscriber gets the last `depth` messages at once
    (the ROS convention for state; `ros2 topic echo --qos-durability transient_local` asks for it)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
