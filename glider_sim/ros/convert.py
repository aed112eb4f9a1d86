"""Typed converters between the engine (NED earth / FRD body) and common_interfaces messages.

ROS side follows REP-103/105: world frame `map` is ENU (x east, y north, z up), body frame
`base_link` is FLU (x forward, y left, z up). With R_ENU<-NED = Rz(90°)Rx(180°) and
R_FRD->FLU = Rx(180°), the engine's ZYX angles (roll φ, pitch θ, heading ψ) become the ZYX angles
(roll φ, pitch −θ, yaw 90° − ψ) of base_link in map, so R_map_base = T · R_EB · F.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Quaternion, Vector3
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, JointState, NavSatFix, NavSatStatus, Range
from std_msgs.msg import Float64, Header, String

from glider_msgs_py.names import FRAME_ALTIMETER, FRAME_BASE, FRAME_GPS, FRAME_MAP, FRAME_PRESSURE
from glider_sim.engine import frames
from glider_sim.engine.state import VehicleState

ATMOSPHERE_PA = 101325.0          # standard atmosphere added to sea pressure for absolute pressure
ALTIMETER_MIN_RANGE_M = 0.3
ALTIMETER_FOV_RAD = 0.26


# --- time -------------------------------------------------------------------------------------

def to_stamp(t: float) -> Time:
    """Seconds -> builtin_interfaces/Time, rounded to the nearest nanosecond (nanosec in [0, 1e9))."""
    sec = math.floor(t)
    nsec = round((t - sec) * 1e9)
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Time(sec=int(sec), nanosec=int(nsec))


def from_stamp(stamp: Time) -> float:
    """builtin_interfaces/Time -> seconds (nearest float; to_stamp(from_stamp(s)) == s for sim times)."""
    return stamp.sec + stamp.nanosec / 1e9


def clock(t: float) -> Clock:
    """rosgraph_msgs/Clock for /clock (use_sim_time)."""
    return Clock(clock=to_stamp(t))


def _header(t: float, frame_id: str = "") -> Header:
    return Header(stamp=to_stamp(t), frame_id=frame_id)


# --- frames -----------------------------------------------------------------------------------

def ned_to_enu(n: float, e: float, d: float) -> tuple[float, float, float]:
    """Earth NED -> ENU (REP-103): (x, y, z) = (e, n, −d)."""
    return float(e), float(n), -float(d)


def frd_to_flu(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Body FRD -> FLU (REP-103): (x, −y, −z); its own inverse."""
    return float(x), -float(y), -float(z)


def quaternion_from_ned_euler(roll: float, pitch: float, heading: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of base_link (FLU) in map (ENU) for engine ZYX angles (glider_sim.engine.frames)."""
    return frames.quaternion_from_euler(roll, pitch, heading)


def ned_euler_from_quaternion(q) -> tuple[float, float, float]:
    """Inverse of quaternion_from_ned_euler; q is (x, y, z, w) or a geometry_msgs/Quaternion;
    heading in [0, 2π)."""
    return frames.euler_from_quaternion(*((q.x, q.y, q.z, q.w) if hasattr(q, "w") else q))


def _quat_msg(roll: float, pitch: float, heading: float) -> Quaternion:
    x, y, z, w = quaternion_from_ned_euler(roll, pitch, heading)
    return Quaternion(x=x, y=y, z=z, w=w)


def _vec3(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


# --- state --------------------------------------------------------------------------------------

def odometry(state: VehicleState) -> Odometry:
    """nav_msgs/Odometry: pose in map (ENU), twist in child base_link (FLU) per Odometry.msg;
    covariances 0 (truth)."""
    msg = Odometry(header=_header(state.t, FRAME_MAP), child_frame_id=FRAME_BASE)
    p = msg.pose.pose.position
    p.x, p.y, p.z = ned_to_enu(state.north_m, state.east_m, state.depth_m)
    msg.pose.pose.orientation = _quat_msg(state.roll_rad, state.pitch_rad, state.heading_rad)
    v_frd = state.rotation_body_to_ned().T @ np.array([state.vel_north_mps, state.vel_east_mps,
                                                       state.vel_down_mps])
    msg.twist.twist.linear = _vec3(frd_to_flu(*v_frd))
    msg.twist.twist.angular = _vec3(frd_to_flu(state.p_radps, state.q_radps, state.r_radps))
    return msg


def state_from_odometry(msg: Odometry) -> dict:
    """Engine position/attitude (north_m, east_m, depth_m, roll_rad, pitch_rad, heading_rad) from an
    Odometry."""
    p = msg.pose.pose.position
    roll, pitch, heading = ned_euler_from_quaternion(msg.pose.pose.orientation)
    return {"north_m": p.y, "east_m": p.x, "depth_m": -p.z,
            "roll_rad": roll, "pitch_rad": pitch, "heading_rad": heading}


# --- sensors ------------------------------------------------------------------------------------

def imu(reading: dict, t: float) -> Imu:
    """sensor_msgs/Imu in base_link (FLU); covariances all 0 = 'known but unspecified' (Imu.msg;
    −1 = missing)."""
    return Imu(header=_header(t, FRAME_BASE),
               orientation=_quat_msg(reading["roll_rad"], reading["pitch_rad"], reading["heading_rad"]),
               angular_velocity=_vec3(frd_to_flu(reading["p_radps"], reading["q_radps"], reading["r_radps"])),
               linear_acceleration=_vec3(frd_to_flu(*reading["specific_force"])))


def attitude_from_imu(msg: Imu) -> tuple[float, float, float]:
    """Engine (roll, pitch, heading) from an Imu's orientation."""
    return ned_euler_from_quaternion(msg.orientation)


def fluid_pressure(reading: dict, t: float) -> FluidPressure:
    """sensor_msgs/FluidPressure: absolute pressure, Pa (FluidPressure.msg) = dbar·1e4 + 101325."""
    return FluidPressure(header=_header(t, FRAME_PRESSURE),
                         fluid_pressure=float(reading["pressure_dbar"]) * 1e4 + ATMOSPHERE_PA, variance=0.0)


def sea_pressure_dbar(msg: FluidPressure) -> float:
    """Sea (gauge) pressure in dbar from an absolute FluidPressure."""
    return (msg.fluid_pressure - ATMOSPHERE_PA) / 1e4


def depth(reading: dict) -> Float64:
    """std_msgs/Float64 depth, m, positive down."""
    return Float64(data=float(reading["depth_m"]))


def altimeter(altitude_m: float, t: float, max_range_m: float) -> Range:
    """sensor_msgs/Range (ULTRASOUND) in frame altimeter; NaN altitude -> +inf = no detection (REP-117)."""
    rng = float("inf") if math.isnan(altitude_m) else float(altitude_m)
    return Range(header=_header(t, FRAME_ALTIMETER), radiation_type=Range.ULTRASOUND,
                 field_of_view=ALTIMETER_FOV_RAD, min_range=ALTIMETER_MIN_RANGE_M,
                 max_range=float(max_range_m), range=rng)


def navsatfix(gps: dict, t: float, horizontal_std_m: float | None = None) -> NavSatFix:
    """sensor_msgs/NavSatFix at sea level; DIAGONAL_KNOWN σ² (m², ENU) on every axis if σ is given,
    else UNKNOWN."""
    msg = NavSatFix(header=_header(t, FRAME_GPS),
                    status=NavSatStatus(status=NavSatStatus.STATUS_FIX, service=NavSatStatus.SERVICE_GPS),
                    latitude=float(gps["lat_deg"]), longitude=float(gps["lon_deg"]), altitude=0.0,
                    position_covariance_type=NavSatFix.COVARIANCE_TYPE_UNKNOWN)
    if horizontal_std_m is not None:
        var = float(horizontal_std_m) ** 2
        msg.position_covariance = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    return msg


# --- actuators, power, mission --------------------------------------------------------------------

def joint_state(names, positions, velocities, efforts, t: float) -> JointState:
    """sensor_msgs/JointState with parallel name/position/velocity/effort arrays."""
    return JointState(header=_header(t), name=[str(n) for n in names], position=[float(x) for x in positions],
                      velocity=[float(x) for x in velocities], effort=[float(x) for x in efforts])


def joints_from_joint_state(msg: JointState) -> dict[str, tuple[float, float, float]]:
    """{name: (position, velocity, effort)}; empty arrays (allowed by JointState.msg) read as NaN."""
    n, nan = len(msg.name), [math.nan] * len(msg.name)
    cols = [list(a) if len(a) == n else nan for a in (msg.position, msg.velocity, msg.effort)]
    return {name: (cols[0][i], cols[1][i], cols[2][i]) for i, name in enumerate(msg.name)}


ACTUAL = "_actual"              # joint '<actuator>_actual_<unit>': the true position, where it can differ


def actual_joint(joint: str) -> str:
    """The joint of an actuator's true position: 'wingtip_deg' -> 'wingtip_actual_deg'."""
    name, unit = joint.rsplit("_", 1)
    return f"{name}{ACTUAL}_{unit}"


def actuator_positions(msg: JointState) -> tuple[dict[str, float], dict[str, float]]:
    """(reported, actual) positions by actuator name from a /glider/actuators JointState: joint
    '<actuator>_<unit>' is the position the vehicle reports, '<actuator>_actual_<unit>' the true one
    (the open-loop wingtip's step count can differ from its deflection). NaN stays NaN."""
    reported, actual = {}, {}
    for joint, (position, _, _) in joints_from_joint_state(msg).items():
        name = joint.rsplit("_", 1)[0]
        if name.endswith(ACTUAL):
            actual[name[:-len(ACTUAL)]] = position
        else:
            reported[name] = position
    return reported, actual


def power_status(actuator: str, power_w: float, energy_j: float, t: float) -> DiagnosticArray:
    """diagnostic_msgs/DiagnosticArray with one OK status 'glider/<actuator>' carrying power_w and
    energy_j."""
    status = DiagnosticStatus(level=DiagnosticStatus.OK, name=f"glider/{actuator}", hardware_id=actuator,
                              message=f"{float(power_w):.3g} W",
                              values=[KeyValue(key="power_w", value=repr(float(power_w))),
                                      KeyValue(key="energy_j", value=repr(float(energy_j)))])
    return DiagnosticArray(header=_header(t), status=[status])


def power_from_status(msg: DiagnosticArray) -> dict[str, tuple[float, float]]:
    """{actuator: (power_w, energy_j)} from the 'glider/<actuator>' statuses of a DiagnosticArray."""
    out = {}
    for s in msg.status:
        if s.name.startswith("glider/"):
            kv = {v.key: v.value for v in s.values}
            if "power_w" in kv and "energy_j" in kv:
                out[s.name[len("glider/"):]] = (float(kv["power_w"]), float(kv["energy_j"]))
    return out


def mission_state(text: str) -> String:
    """std_msgs/String for the mission state topic."""
    return String(data=str(text))
