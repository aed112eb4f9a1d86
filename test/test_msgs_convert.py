"""glider_sim.ros.convert: NED/FRD engine values <-> REP-103/105 (map ENU, base_link FLU) messages."""
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState, NavSatFix, NavSatStatus, Range

from glider_sim.engine.state import VehicleState
from glider_sim.ros import convert as cv

D = math.radians
T_ENU_NED = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])
F_FLU_FRD = np.diag([1.0, -1, -1])


def rot(q):
    """Rotation matrix of a unit quaternion (x, y, z, w) (independent of the code under test)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def axes(roll, pitch, heading):
    """base_link forward, left, up axes expressed in map."""
    r = rot(cv.quaternion_from_ned_euler(roll, pitch, heading))
    return r[:, 0], r[:, 1], r[:, 2]


def roundtrip(msg):
    """Serialize and deserialize, as a bag would."""
    return deserialize_message(serialize_message(msg), type(msg))


# --- time ---------------------------------------------------------------------------------------

def test_stamps_exact_to_the_nanosecond():
    s = cv.to_stamp(12.345678901)
    assert (s.sec, s.nanosec) == (12, 345678901)
    assert (cv.to_stamp(0.0).sec, cv.to_stamp(0.0).nanosec) == (0, 0)
    s = cv.to_stamp(2.9999999999)      # rounds up across the second
    assert (s.sec, s.nanosec) == (3, 0)
    rng = np.random.default_rng(1)
    for sec, ns in zip(rng.integers(0, 10 ** 6, 500), rng.integers(0, 10 ** 9, 500)):
        back = cv.to_stamp(cv.from_stamp(Time(sec=int(sec), nanosec=int(ns))))
        assert (back.sec, back.nanosec) == (sec, ns)
    assert cv.from_stamp(Time(sec=5, nanosec=250_000_000)) == 5.25
    c = cv.clock(7.5)
    assert (c.clock.sec, c.clock.nanosec) == (7, 500_000_000)


# --- frames -------------------------------------------------------------------------------------

def test_vector_frame_swaps():
    assert cv.ned_to_enu(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert cv.frd_to_flu(1.0, 2.0, 3.0) == (1.0, -2.0, -3.0)
    assert cv.frd_to_flu(*np.array([0.0, 0.0, -9.81])) == (0.0, 0.0, 9.81)


def test_heading_east_level_points_forward_along_map_x():
    fwd, left, up = axes(0.0, 0.0, D(90))
    np.testing.assert_allclose(fwd, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(left, [0, 1, 0], atol=1e-12)    # port of an east-going vehicle is north
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)


def test_heading_north_is_map_y_and_heading_increases_clockwise():
    np.testing.assert_allclose(axes(0.0, 0.0, 0.0)[0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(axes(0.0, 0.0, D(180))[0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(axes(0.0, 0.0, D(270))[0], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(axes(0.0, 0.0, D(45))[0], [math.sqrt(0.5), math.sqrt(0.5), 0], atol=1e-12)


def test_nose_down_pitch_points_forward_below_horizon():
    fwd, _, _ = axes(0.0, D(-30), 0.0)
    np.testing.assert_allclose(fwd, [0, math.cos(D(30)), -math.sin(D(30))], atol=1e-12)


def test_starboard_down_roll_lifts_the_left_axis():
    _, left, up = axes(D(10), 0.0, 0.0)
    np.testing.assert_allclose(left, [-math.cos(D(10)), 0, math.sin(D(10))], atol=1e-12)
    assert up[0] > 0          # top of the vehicle leans to starboard (east, when heading north)


def test_quaternion_matches_engine_rotation_matrix():
    rng = np.random.default_rng(2)
    for _ in range(200):
        st = VehicleState(roll_rad=rng.uniform(-math.pi, math.pi), pitch_rad=rng.uniform(-1.5, 1.5),
                          heading_rad=rng.uniform(0, 2 * math.pi))
        q = cv.quaternion_from_ned_euler(st.roll_rad, st.pitch_rad, st.heading_rad)
        assert math.isclose(np.linalg.norm(q), 1.0, rel_tol=1e-12)
        np.testing.assert_allclose(rot(q), T_ENU_NED @ st.rotation_body_to_ned() @ F_FLU_FRD, atol=1e-12)


def test_euler_quaternion_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(1000):
        roll, pitch = rng.uniform(-math.pi, math.pi), rng.uniform(-D(89), D(89))
        heading = rng.uniform(0, 2 * math.pi)
        r, p, h = cv.ned_euler_from_quaternion(cv.quaternion_from_ned_euler(roll, pitch, heading))
        assert 0.0 <= h < 2 * math.pi
        assert math.isclose(r, roll, abs_tol=1e-9) and math.isclose(p, pitch, abs_tol=1e-9)
        assert math.isclose(math.remainder(h - heading, 2 * math.pi), 0.0, abs_tol=1e-9)
    # -q is the same orientation; a message Quaternion is accepted too
    q = cv.quaternion_from_ned_euler(D(5), D(-20), D(300))
    np.testing.assert_allclose(cv.ned_euler_from_quaternion([-c for c in q]), (D(5), D(-20), D(300)),
                               atol=1e-12)
    np.testing.assert_allclose(cv.ned_euler_from_quaternion(cv._quat_msg(D(5), D(-20), D(300))),
                               (D(5), D(-20), D(300)), atol=1e-12)
    for heading, want in ((0.0, 0.0), (-0.1, 2 * math.pi - 0.1), (2 * math.pi + 0.1, 0.1)):
        h = cv.ned_euler_from_quaternion(cv.quaternion_from_ned_euler(0.0, 0.0, heading))[2]
        assert 0.0 <= h < 2 * math.pi and math.isclose(math.remainder(h - want, 2 * math.pi), 0.0,
                                                       abs_tol=1e-12)


# --- odometry -----------------------------------------------------------------------------------

def test_odometry_pose_in_map_enu():
    st = VehicleState(t=42.125, north_m=120.0, east_m=-40.0, depth_m=300.0,
                      roll_rad=D(3), pitch_rad=D(-25), heading_rad=D(200))
    msg = cv.odometry(st)
    assert (msg.header.frame_id, msg.child_frame_id) == ("map", "base_link")
    assert cv.from_stamp(msg.header.stamp) == 42.125
    p = msg.pose.pose.position
    assert (p.x, p.y, p.z) == (-40.0, 120.0, -300.0)
    back = cv.state_from_odometry(roundtrip(msg))
    for k in ("north_m", "east_m", "depth_m", "roll_rad", "pitch_rad", "heading_rad"):
        assert math.isclose(back[k], getattr(st, k), abs_tol=1e-12), k


def test_odometry_twist_level_north_descending():
    st = VehicleState(heading_rad=0.0, vel_north_mps=0.5, vel_down_mps=0.0)
    lin = cv.odometry(st).twist.twist.linear
    np.testing.assert_allclose((lin.x, lin.y, lin.z), (0.5, 0, 0), atol=1e-12)
    st.vel_down_mps = 0.2
    lin = cv.odometry(st).twist.twist.linear
    np.testing.assert_allclose((lin.x, lin.y, lin.z), (0.5, 0, -0.2), atol=1e-12)


def test_odometry_twist_is_in_body_frame():
    # heading east, moving north over ground: that is to the vehicle's left (+y FLU)
    lin = cv.odometry(VehicleState(heading_rad=D(90), vel_north_mps=1.0)).twist.twist.linear
    np.testing.assert_allclose((lin.x, lin.y, lin.z), (0, 1, 0), atol=1e-12)
    # gliding down along the nose at 30° nose down: pure forward in the body
    st = VehicleState(pitch_rad=D(-30), heading_rad=D(45))
    st.vel_north_mps, st.vel_east_mps = (math.cos(D(30)) * math.sqrt(0.5),) * 2
    st.vel_down_mps = math.sin(D(30))
    lin = cv.odometry(st).twist.twist.linear
    np.testing.assert_allclose((lin.x, lin.y, lin.z), (1, 0, 0), atol=1e-12)
    # general case: rotating the body twist back with the pose orientation gives the ENU velocity
    st = VehicleState(roll_rad=0.3, pitch_rad=-0.4, heading_rad=2.0,
                      vel_north_mps=0.3, vel_east_mps=-0.2, vel_down_mps=0.1)
    msg = cv.odometry(st)
    o, lin = msg.pose.pose.orientation, msg.twist.twist.linear
    np.testing.assert_allclose(rot((o.x, o.y, o.z, o.w)) @ [lin.x, lin.y, lin.z], (-0.2, 0.3, -0.1),
                               atol=1e-12)


def test_odometry_angular_rates_frd_to_flu():
    ang = cv.odometry(VehicleState(p_radps=0.01, q_radps=-0.02, r_radps=0.03)).twist.twist.angular
    assert (ang.x, ang.y, ang.z) == (0.01, 0.02, -0.03)


# --- sensors ------------------------------------------------------------------------------------

READING = {"depth_m": 300.0, "pressure_dbar": 302.5, "roll_rad": D(4), "pitch_rad": D(-26),
           "heading_rad": D(135), "p_radps": 0.01, "q_radps": -0.02, "r_radps": 0.03,
           "specific_force": np.array([0.5, -0.1, -9.7]), "altitude_m": 12.0, "gps": None}


def test_imu():
    msg = roundtrip(cv.imu(READING, 10.0))
    assert msg.header.frame_id == "base_link" and cv.from_stamp(msg.header.stamp) == 10.0
    np.testing.assert_allclose(cv.attitude_from_imu(msg), (D(4), D(-26), D(135)), atol=1e-12)
    w, a = msg.angular_velocity, msg.linear_acceleration
    assert (w.x, w.y, w.z) == (0.01, 0.02, -0.03)
    assert (a.x, a.y, a.z) == (0.5, 0.1, 9.7)     # at rest an FLU accelerometer reads +g up
    for cov in (msg.orientation_covariance, msg.angular_velocity_covariance,
                msg.linear_acceleration_covariance):
        assert list(cov) == [0.0] * 9


def test_pressure_absolute_and_depth():
    msg = roundtrip(cv.fluid_pressure(READING, 1.0))
    assert msg.header.frame_id == "pressure_sensor"
    assert math.isclose(msg.fluid_pressure, 302.5e4 + 101325.0)
    assert math.isclose(cv.sea_pressure_dbar(msg), 302.5, rel_tol=1e-14)
    assert math.isclose(cv.sea_pressure_dbar(cv.fluid_pressure({"pressure_dbar": 0.0}, 0.0)), 0.0, abs_tol=0)
    assert cv.depth(READING).data == 300.0


def test_altimeter_range():
    msg = roundtrip(cv.altimeter(12.0, 3.0, 100.0))
    assert (msg.header.frame_id, msg.radiation_type) == ("altimeter", Range.ULTRASOUND)
    assert math.isclose(msg.range, 12.0) and math.isclose(msg.max_range, 100.0)
    assert math.isclose(msg.min_range, 0.3, rel_tol=1e-6) and math.isclose(msg.field_of_view, 0.26,
                                                                           rel_tol=1e-6)
    none = roundtrip(cv.altimeter(math.nan, 3.0, 100.0))
    assert none.range == math.inf


def test_navsatfix():
    gps = {"lat_deg": 45.001, "lon_deg": -60.002, "north_m": 111.0, "east_m": -157.0, "t": 5.0}
    msg = roundtrip(cv.navsatfix(gps, 5.0))
    assert msg.header.frame_id == "gps" and cv.from_stamp(msg.header.stamp) == 5.0
    assert (msg.status.status, msg.status.service) == (NavSatStatus.STATUS_FIX, NavSatStatus.SERVICE_GPS)
    assert (msg.latitude, msg.longitude, msg.altitude) == (45.001, -60.002, 0.0)
    assert msg.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN
    known = roundtrip(cv.navsatfix(gps, 5.0, horizontal_std_m=5.0))
    assert known.position_covariance_type == NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    assert list(known.position_covariance) == [25.0, 0, 0, 0, 25.0, 0, 0, 0, 25.0]


# --- actuators, power, mission --------------------------------------------------------------------

def test_joint_state_round_trip():
    names = ["pump_cc", "battery_mm", "wingtip_deg", "roll_mass_mm"]
    msg = roundtrip(cv.joint_state(names, [250.0, -12.5, 3.0, 0.0], np.array([1.0, 0.0, 0.5, 0.0]),
                                   [4.2, 1.0, 0.1, 0.0], 9.0))
    assert isinstance(msg, JointState) and cv.from_stamp(msg.header.stamp) == 9.0
    assert cv.joints_from_joint_state(msg) == {"pump_cc": (250.0, 1.0, 4.2), "battery_mm": (-12.5, 0.0, 1.0),
                                               "wingtip_deg": (3.0, 0.5, 0.1),
                                               "roll_mass_mm": (0.0, 0.0, 0.0)}
    partial = cv.joints_from_joint_state(JointState(name=["a"], position=[1.0]))
    assert partial["a"][0] == 1.0 and math.isnan(partial["a"][1]) and math.isnan(partial["a"][2])


def test_actuator_positions_split_reported_and_actual():
    """The wingtip publishes its step count and, as wingtip_actual_deg, its true deflection."""
    assert cv.actual_joint("wingtip_deg") == "wingtip_actual_deg"
    msg = cv.joint_state(["pump_cc", "wingtip_deg", cv.actual_joint("wingtip_deg"), "roll_mass_mm"],
                         [250.0, 3.0, 2.7, math.nan], [0.0] * 4, [0.0] * 4, 1.0)
    reported, actual = cv.actuator_positions(msg)
    assert reported == {"pump": 250.0, "wingtip": 3.0, "roll_mass": pytest.approx(math.nan, nan_ok=True)}
    assert actual == {"wingtip": 2.7}


def test_power_status_round_trip():
    msg = roundtrip(cv.power_status("pump", 12.345678901234567, 98765.4321, 2.0))
    assert isinstance(msg, DiagnosticArray) and len(msg.status) == 1
    s = msg.status[0]
    assert (s.name, s.level) == ("glider/pump", DiagnosticStatus.OK)
    assert {v.key for v in s.values} == {"power_w", "energy_j"}
    assert cv.power_from_status(msg) == {"pump": (12.345678901234567, 98765.4321)}
    both = DiagnosticArray(status=list(msg.status) + list(cv.power_status("battery", 0.5, 1.0, 2.0).status))
    assert cv.power_from_status(both) == {"pump": (12.345678901234567, 98765.4321), "battery": (0.5, 1.0)}


def test_mission_state():
    assert cv.mission_state("dive").data == "dive"

