"""Frames and angles, in one place for the engine, the controller, the gap workflow and the ROS converters.

- Earth NED (north, east, down) and body FRD (forward, starboard, down), body origin at the centre of
  buoyancy; ZYX Euler angles: roll φ + starboard down, pitch θ + nose up, heading ψ clockwise from
  north (Zhou 2012 §2.2, Eq. 2.5).
- ROS: world `map` ENU, body `base_link` FLU (REP-103). With R_ENU←NED = Rz(90°)Rx(180°) and
  R_FRD→FLU = Rx(180°), the engine's (φ, θ, ψ) are the ZYX angles (φ, −θ, 90° − ψ) of base_link in map.
- The local map frame: an equirectangular tangent plane about an origin, with one Earth radius.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

R_EARTH = 6371000.0          # m, mean Earth radius of the local map frame
TWO_PI = 2.0 * math.pi


@njit(cache=True)
def rotation(phi, theta, psi):
    """R_EB body-to-NED rotation, ZYX Euler angles (Zhou 2012 Eq. 2.5)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0] = cp * ct
    R[0, 1] = -sp * cf + cp * st * sf
    R[0, 2] = sp * sf + cp * cf * st
    R[1, 0] = sp * ct
    R[1, 1] = cp * cf + sp * st * sf
    R[1, 2] = -cp * sf + sp * st * cf
    R[2, 0] = -st
    R[2, 1] = ct * sf
    R[2, 2] = ct * cf
    return R


# ---- angle wraps ---------------------------------------------------------------------------

def wrap_pi(angle):
    """Angle in [−π, π] (scalar): atan2 of its sine and cosine."""
    return math.atan2(math.sin(angle), math.cos(angle))


def wrap_2pi(angle):
    """Angle in [0, 2π) (scalar; the modulo can round up to 2π itself)."""
    a = angle % TWO_PI
    return a if a < TWO_PI else 0.0


def wrap_180(deg):
    """Degrees in [−180, 180) (scalars or arrays)."""
    return (deg + 180.0) % 360.0 - 180.0


def wrap_360(deg):
    """Degrees in [0, 360) (scalars or arrays)."""
    return deg % 360.0


# ---- the local map frame -------------------------------------------------------------------

def local_from_latlon(lat_deg, lon_deg, lat0_deg: float, lon0_deg: float):
    """(north, east) m of (lat, lon) about (lat0, lon0): equirectangular projection (scalars or arrays)."""
    return (R_EARTH * np.radians(lat_deg - lat0_deg),
            R_EARTH * np.radians(wrap_180(lon_deg - lon0_deg)) * math.cos(math.radians(lat0_deg)))


def latlon_from_local(north_m: float, east_m: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """(lat, lon) deg of a local point about (lat0, lon0): the inverse equirectangular projection."""
    lat = lat0_deg + math.degrees(north_m / R_EARTH)
    lon = lon0_deg + math.degrees(east_m / (R_EARTH * math.cos(math.radians(lat0_deg))))
    return lat, wrap_180(lon)


# ---- quaternions (ROS) ---------------------------------------------------------------------
# Closed forms on scalars: they run three times per lockstep tick in the ROS graph, where a call of
# scipy's Rotation costs about ten times more; test_frames checks both against Rotation.

def quaternion_from_euler(roll: float, pitch: float, heading: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of base_link (FLU) in map (ENU) for engine ZYX angles: the ZYX rotation
    (yaw = π/2 − ψ, pitch = −θ, roll = φ)."""
    hr, hp, hy = 0.5 * roll, -0.5 * pitch, 0.5 * (0.5 * math.pi - heading)
    cr, sr, cp, sp = math.cos(hr), math.sin(hr), math.cos(hp), math.sin(hp)
    cy, sy = math.cos(hy), math.sin(hy)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Engine (roll, pitch, heading) rad of a map(ENU)→base_link(FLU) quaternion, heading in [0, 2π)
    (inverse of quaternion_from_euler; q need not be normalised)."""
    s = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / s, y / s, z / s, w / s
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch_flu = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, -pitch_flu, wrap_2pi(0.5 * math.pi - yaw)
