"""Sensors that read the true VehicleState: pressure/depth, IMU, compass, altimeter and GPS.

Noise and quantisation are off unless configured. Each sensor draws from its own
numpy Generator spawned from `seed`, so enabling one sensor's noise leaves the others' alone.
Fault effects set `pressure.depth_offset_m`, `imu.pitch_bias_rad` and `compass.heading_bias_rad`.
"""
from __future__ import annotations

import math

import numpy as np

from glider_sim.config import Section
from glider_sim.engine.environment import Environment
from glider_sim.engine.frames import wrap_2pi
from glider_sim.engine.state import VehicleState


class Channel:
    """Additive Gaussian noise (std `noise_std`) then rounding to a multiple of `quantum`."""

    def __init__(self, rng: np.random.Generator, noise_std: float = 0.0, quantum: float = 0.0):
        self.rng, self.noise_std, self.quantum = rng, noise_std, quantum

    @classmethod
    def from_config(cls, sec: Section, rng, prefix: str = "") -> "Channel":
        return cls(rng, sec.number(prefix + "noise_std", 0.0, min=0.0),
                   sec.number(prefix + "quantum", 0.0, min=0.0))

    @property
    def ideal(self) -> bool:
        return self.noise_std == 0.0 and self.quantum == 0.0

    def __call__(self, x: float) -> float:
        if self.noise_std > 0.0:
            x += self.noise_std * self.rng.standard_normal()
        if self.quantum > 0.0:
            x = self.quantum * round(x / self.quantum)
        return float(x)

    def vector(self, x: np.ndarray) -> np.ndarray:
        x = np.array(x, dtype=float)
        if self.noise_std > 0.0:
            x += self.noise_std * self.rng.standard_normal(x.shape)
        if self.quantum > 0.0:
            x = self.quantum * np.round(x / self.quantum)
        return x


class PressureSensor:
    """Pressure transducer; `depth_offset_m` (pressure_sensor_offset): reads as if at true depth + offset."""

    def __init__(self, sec: Section, rng, env: Environment):
        sec.unknown_keys({"noise_std", "quantum"})
        self.env, self.depth_offset_m = env, 0.0
        self.channel = Channel.from_config(sec, rng)      # in dbar

    def read(self, state: VehicleState) -> tuple[float, float]:
        """(depth_m, pressure_dbar): dbar = hydrostatic Pa / 1e4; depth read back through the profile's
        inverse."""
        depth = state.depth_m + self.depth_offset_m
        true_dbar = self.env.pressure_pa(depth) / 1e4
        if self.channel.ideal:
            return depth, true_dbar
        dbar = self.channel(true_dbar)
        return self.env.depth_from_pressure(dbar * 1e4), dbar


class Imu:
    """Attitude (roll, pitch), body rates and specific force; `pitch_bias_rad` (pitch_sensor_bias)."""

    def __init__(self, sec: Section, rng):
        sec.unknown_keys({"noise_std", "quantum", "rate_noise_std", "rate_quantum", "accel_noise_std",
                          "accel_quantum"})
        self.attitude = Channel.from_config(sec, rng)           # rad
        self.rates = Channel.from_config(sec, rng, "rate_")     # rad/s
        self.accel = Channel.from_config(sec, rng, "accel_")    # m/s^2
        self.pitch_bias_rad = 0.0


class Compass:
    """Heading in [0, 2π); `heading_bias_rad` (compass_bias): reading = true + bias."""

    def __init__(self, sec: Section, rng):
        sec.unknown_keys({"noise_std", "quantum"})
        self.channel, self.heading_bias_rad = Channel.from_config(sec, rng), 0.0   # rad

    def read(self, state: VehicleState) -> float:
        return wrap_2pi(self.channel(state.heading_rad + self.heading_bias_rad))


class Altimeter:
    """Down-looking echo sounder fixed along body +z, with range limit `max_range_m`."""

    def __init__(self, sec: Section, rng, env: Environment):
        sec.unknown_keys({"noise_std", "quantum", "max_range_m"})
        self.env, self.channel = env, Channel.from_config(sec, rng)   # m
        self.max_range_m = sec.number("max_range_m", 100.0, positive=True)

    def read(self, state: VehicleState) -> float:
        """Slant range to a level seabed: (z_bed - z) / (cos φ cos θ); NaN beyond range or with no seabed."""
        seabed = self.env.seabed_depth(state.north_m, state.east_m)
        tilt = math.cos(state.roll_rad) * math.cos(state.pitch_rad)
        if not math.isfinite(seabed) or tilt <= 0.0:
            return math.nan
        rng = max(self.channel(max(seabed - state.depth_m, 0.0) / tilt), 0.0)
        return rng if rng <= self.max_range_m else math.nan


class Gps:
    """Fixes every `period_s` once the antenna has been out of the water for `acquisition_s`."""

    def __init__(self, sec: Section, rng, env: Environment):
        sec.unknown_keys({"acquisition_s", "period_s", "noise_m"})
        self.env, self.rng = env, rng
        self.acquisition_s = sec.number("acquisition_s", 30.0, min=0.0)
        self.period_s = sec.number("period_s", 1.0, positive=True)
        self.noise_m = sec.number("noise_m", 0.0, min=0.0)   # std of each horizontal axis, m
        self.exposed_s = 0.0                      # continuous time the antenna has been in air
        self._next_fix_s = self.acquisition_s     # exposure time at which the next fix is due

    def read(self, state: VehicleState, dt: float) -> dict | None:
        """Antenna in air ⇔ antenna_depth_m < 0; going under restarts acquisition."""
        if state.antenna_depth_m >= 0.0:
            self.exposed_s, self._next_fix_s = 0.0, self.acquisition_s
            return None
        self.exposed_s += dt
        if self.exposed_s < self._next_fix_s - 1e-9:
            return None
        while self._next_fix_s <= self.exposed_s + 1e-9:
            self._next_fix_s += self.period_s
        north, east = state.north_m, state.east_m
        if self.noise_m > 0.0:
            dn, de = self.noise_m * self.rng.standard_normal(2)
            north, east = north + float(dn), east + float(de)
        lat, lon = self.env.to_latlon(north, east)
        return {"lat_deg": lat, "lon_deg": lon, "north_m": north, "east_m": east, "t": state.t}


class SensorSuite:
    """All the glider's sensors; `sample(state, dt)` returns one dict of readings per engine step."""

    NAMES = ("pressure", "imu", "compass", "altimeter", "gps")

    def __init__(self, section: Section, env: Environment, seed: int = 0):
        section.unknown_keys(set(self.NAMES))
        sec = {name: section.section(name, required=False) for name in self.NAMES}
        rng = {name: np.random.default_rng(s)
               for name, s in zip(self.NAMES, np.random.SeedSequence(seed).spawn(len(self.NAMES)))}
        self.env = env
        self.pressure = PressureSensor(sec["pressure"], rng["pressure"], env)
        self.imu = Imu(sec["imu"], rng["imu"])
        self.compass = Compass(sec["compass"], rng["compass"])
        self.altimeter = Altimeter(sec["altimeter"], rng["altimeter"], env)
        self.gps = Gps(sec["gps"], rng["gps"], env)

    @classmethod
    def from_config(cls, section: Section, env: Environment, seed: int = 0) -> "SensorSuite":
        return cls(section, env, seed)

    def sample(self, state: VehicleState, dt: float) -> dict:
        """Read every sensor once; `dt` is the time since the previous call (drives the GPS)."""
        depth, pressure_dbar = self.pressure.read(state)
        imu = self.imu
        return {
            "depth_m": depth,
            "pressure_dbar": pressure_dbar,
            "roll_rad": imu.attitude(state.roll_rad),
            "pitch_rad": imu.attitude(state.pitch_rad + imu.pitch_bias_rad),
            "heading_rad": self.compass.read(state),
            "p_radps": imu.rates(state.p_radps),
            "q_radps": imu.rates(state.q_radps),
            "r_radps": imu.rates(state.r_radps),
            "specific_force": imu.accel.vector(state.specific_force_body),
            "altitude_m": self.altimeter.read(state),
            "gps": self.gps.read(state, dt),
        }

