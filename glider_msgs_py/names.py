"""The graph's vocabulary: topic and service names, QoS profiles and frame ids (REP-103/105).

Vehicle topics and services are relative names (REP-144 / ROS 2 topic and service names): a node
resolves them against its namespace, which is NAMESPACE unless `-r __ns:=/glider2` (or a launch
file's namespace) moves it. /clock and the recorder's progress are absolute: shared by the graph.

Earth frame `map` (and `odom`) is ENU, the body frame `base_link` is FLU; the engine works in
NED/FRD and glider_sim.ros.convert does the conversion.
"""
from __future__ import annotations

NAMESPACE = "/glider"                 # a vehicle node's namespace unless remapped

CLOCK = "/clock"
ODOM = "odom"
PRESSURE = "pressure"
DEPTH = "depth"
IMU = "imu"
ALTIMETER = "altimeter"
GPS_FIX = "gps/fix"
ACTUATORS = "actuators"                     # sensor_msgs/JointState, one joint per actuator node
POWER = "power"                             # diagnostic_msgs/DiagnosticArray, per-actuator power and energy
STATUS = "status"                           # diagnostic_msgs/DiagnosticArray: simulation truth
TICK_ACK = "tick_ack"                       # std_msgs/Header (frame_id = node): a controller ended a tick
MISSION_STATE = "mission/state"             # std_msgs/String
MISSION_DIAGNOSTICS = "mission/diagnostics"
LEAK = "faults/leak"                        # std_msgs/Bool: a leak detector input (fault injection)
DROP_WEIGHT = "drop_weight/cmd"             # std_msgs/Float64: kg of emergency weight released

# /clock and the sensors have volatile writers (a late subscriber gets the current message, not a
# backlog); the recorder loses none of them: the graph starts once its readers have matched them
VOLATILE_TOPICS = (CLOCK, ODOM, PRESSURE, DEPTH, IMU, ALTIMETER, GPS_FIX, STATUS)

# actuator name -> (command topic, joint name, unit of the Float64 command)
ACTUATOR_TOPICS = {
    "pump": ("pump/cmd", "pump_cc", "cm^3, + = more buoyant"),
    "battery": ("battery/cmd", "battery_mm", "mm, + = forward"),
    "wingtip": ("wingtip/cmd", "wingtip_deg", "deg, + = rolls to starboard"),
    "roll_mass": ("roll_mass/cmd", "roll_mass_mm", "mm, + = starboard"),
    "rudder": ("rudder/cmd", "rudder_deg", "deg, + = turns to starboard"),
}

# recorder_node takes its subscriptions' messages in batches from a node no executor spins (one
# wake-up per batch instead of one per message); the graph sees the subscriptions under this name
RECORDER_READER = "recorder_node_reader"
# std_msgs/Header from recorder_node: stamp = the last /clock it has written to the bag (flow control)
RECORDER_PROGRESS = "/recorder/progress"
# diagnostic_msgs/DiagnosticArray from recorder_node (latched): per recorded topic, how many writers its
# reader has matched on the reader's side (a volatile reader drops what a writer sends before that)
RECORDER_MATCHED = "/recorder/matched"

SRV_START = "mission/start"
SRV_ABORT = "mission/abort"
SRV_PAUSE_AT_SURFACE = "mission/pause_at_surface"

FRAME_MAP = "map"
FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
FRAME_PRESSURE = "pressure_sensor"
FRAME_ALTIMETER = "altimeter"
FRAME_GPS = "gps"


def full_name(name: str, namespace: str = NAMESPACE) -> str:
    """A name of this module as a node in `namespace` resolves it (absolute names stay): how a bag
    recorded from that vehicle names the topic ('odom' in /glider2 -> /glider2/odom)."""
    if name.startswith("/"):
        return name
    return namespace.rstrip("/") + "/" + name


def reliable_qos(depth: int = 100):
    """Reliable, volatile, keep-last: the subscriptions, and the writers of /clock and the sensors (a
    late subscriber such as `ros2 topic echo` gets the current message, not a backlog). `depth`
    covers what a reader may lag behind (the recorder: its flow-control window)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def recorded_qos(depth: int):
    """The actuators' reports, the commands and the acknowledgements: reliable, keep-last `depth`
    (as far as the recorder may lag behind under flow control), and transient local, so that a
    reader whose side of a match comes late still gets what the writer sent before."""
    return latched_qos(depth)


def latched_qos(depth: int = 1):
    """Reliable, transient local, keep-last: a late subscriber gets the last `depth` messages at once
    (the ROS convention for state; `ros2 topic echo --qos-durability transient_local` asks for it)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
