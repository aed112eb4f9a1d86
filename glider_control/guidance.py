"""Navigation and guidance for the virtual mooring: dead reckoning, the depth-averaged current from
GPS fixes, and the heading that brings the vehicle back over the mooring point.

Nakamura 2013 §I: at the surface the vehicle checks its position by GPS and, if currents carried it
out of the mooring area, steers back during the next dive. The paper gives no guidance law; this is
the usual glider practice (Slocum/Seaglider style): the dead-reckoning error between two fixes is
the depth-averaged current, and the course is crabbed into that current.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from glider_sim.engine.frames import wrap_2pi


class FlightModel:
    """Steady-flight angle of attack from the pitch, as gliderflight does for dead reckoning
    (Merckelbach et al. 2010): the path angle is γ = |θ| + α (Zhou 2012 Table 2.5 glides) and in
    steady flight tan γ = D/L = (K_D0 + K_D α²) / (K_L α) (Zhou 2012 Eqs. 2.30-2.31, stream frame).
    The relation is tabulated once over |θ| in [2°, 85°]."""

    def __init__(self, k_d0: float, k_d: float, k_l: float):
        self.pitch = np.radians(np.linspace(2.0, 85.0, 167))

        def residual(a, th):
            return math.tan(th + a) * k_l * a - (k_d0 + k_d * a * a)
        self.aoa = np.array([brentq(residual, 1e-6, math.pi / 2 - th - 1e-6, args=(th,))
                             for th in self.pitch])

    def path_angle(self, pitch_rad: float) -> float:
        th = abs(pitch_rad)
        return th + float(np.interp(th, self.pitch, self.aoa))

    def horizontal_speed(self, depth_rate_mps: float, pitch_rad: float) -> float:
        """Speed over the horizontal through the water from the depth rate: u_h = |ż| / tan γ."""
        if abs(pitch_rad) < self.pitch[0]:      # near level: the depth rate says nothing about speed
            return 0.0
        return abs(depth_rate_mps) / math.tan(self.path_angle(pitch_rad))


@dataclass
class DeadReckoner:
    """Position estimate from heading, pitch and depth rate plus the estimated current."""
    north_m: float = 0.0
    east_m: float = 0.0
    current_north_mps: float = 0.0
    current_east_mps: float = 0.0
    flight_s: float = 0.0           # time in the water column since the last fix (not on the seabed)

    def fix(self, north_m: float, east_m: float) -> None:
        self.north_m, self.east_m, self.flight_s = north_m, east_m, 0.0

    def advance(self, dt: float, heading_rad: float, speed_h_mps: float, resting: bool) -> None:
        if resting:                          # on the seabed the vehicle does not move
            return
        self.north_m += (speed_h_mps * math.cos(heading_rad) + self.current_north_mps) * dt
        self.east_m += (speed_h_mps * math.sin(heading_rad) + self.current_east_mps) * dt
        self.flight_s += dt

    def correct(self, north_m: float, east_m: float, gain: float, min_flight_s: float) -> tuple[float, float]:
        """At the first fix after a dive: the position error over the flight time is the part of the
        depth-averaged current the estimate missed; blend it in with `gain` and reset to the fix."""
        if self.flight_s >= min_flight_s:
            self.current_north_mps += gain * (north_m - self.north_m) / self.flight_s
            self.current_east_mps += gain * (east_m - self.east_m) / self.flight_s
        error = math.hypot(north_m - self.north_m, east_m - self.east_m)
        self.fix(north_m, east_m)
        return error


def course_to(north_m: float, east_m: float, target_n: float, target_e: float,
              current_n: float, current_e: float, speed_h_mps: float) -> float:
    """Heading through the water whose ground track points at the target: the water-relative
    velocity V·(cos ψ, sin ψ) plus the current c must be parallel to the bearing b. With c split
    into along (c_a) and cross (c_x) components of b: sin(ψ − b) = −c_x / V (crab angle)."""
    bearing = math.atan2(target_e - east_m, target_n - north_m)
    cross = -current_n * math.sin(bearing) + current_e * math.cos(bearing)
    if speed_h_mps <= 0.0:
        return bearing
    ratio = max(-1.0, min(1.0, -cross / speed_h_mps))
    return wrap_2pi(bearing + math.asin(ratio))

