"""The true vehicle state that the engine hands to sensors, loggers and adapters.

Frames: earth NED (north, east, down), body FRD (forward, starboard, down).
Euler angles ZYX: roll + starboard down, pitch + nose up, heading clockwise from north.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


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
        """R_EB (Zhou 2012 eq. 2.5): maps body FRD vectors to earth NED."""
        cf, sf = np.cos(self.roll_rad), np.sin(self.roll_rad)
        ct, st = np.cos(self.pitch_rad), np.sin(self.pitch_rad)
        cp, sp = np.cos(self.heading_rad), np.sin(self.heading_rad)
        return np.array([
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf],
            [-st, ct * sf, ct * cf],
        ])
