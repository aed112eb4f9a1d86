"""The true vehicle state that the engine hands to sensors, loggers and adapters.

Frames: earth NED (north, east, down), body FRD (forward, starboard, down).
Euler angles ZYX: roll + starboard down, pitch + nose up, heading clockwise from north.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from glider_sim.engine.frames import rotation


@dataclass
class VehicleState:
    t: float = 0.0
    north_m: float = 0.0
    east_m: float = 0.0
    depth_m: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    heading_rad: float = 0.0
    # body-frame (FRD) velocity relative to the water, m/s
    u_mps: float = 0.0
    v_mps: float = 0.0
    w_mps: float = 0.0
    # body angular rates, rad/s
    p_radps: float = 0.0
    q_radps: float = 0.0
    r_radps: float = 0.0
    # earth-frame (NED) velocity over ground, m/s
    vel_north_mps: float = 0.0
    vel_east_mps: float = 0.0
    vel_down_mps: float = 0.0
    # specific force in the body frame (what an accelerometer reads), m/s^2
    specific_force_body: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    on_seabed: bool = False
    antenna_depth_m: float = 1.0   # depth of the GPS antenna tip; < 0 means out of the water
    seabed_depth_m: float = float("inf")  # seabed depth below the vehicle

    @property
    def speed_through_water_mps(self) -> float:
        return float(np.sqrt(self.u_mps ** 2 + self.v_mps ** 2 + self.w_mps ** 2))

    def rotation_body_to_ned(self) -> np.ndarray:
        """R_EB (Zhou 2012 Eq. 2.5): maps body FRD vectors to earth NED."""
        return rotation(self.roll_rad, self.pitch_rad, self.heading_rad)
