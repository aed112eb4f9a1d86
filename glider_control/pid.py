"""PID loop for actuator set points: anti-windup, output and rate limits, and an output deadband.

The output is an actuator target (battery mm, roll mass mm, wingtip deg) about a feed-forward value.
- Derivative on the measurement, so a set-point step gives no derivative kick.
- Anti-windup by conditional integration: the integrator is frozen while the output is saturated
  and the error would drive it further into the limit (Åström & Hägglund, PID Controllers, §3.5).
- The rate limit matches the actuator's speed: the command never runs ahead of what it can follow.
- The deadband holds the last command until the new one differs by more than `deadband`, so the
  motors are not driven to wear by noise (a held command also holds the integrator's effect).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from glider_sim.config import Section


@dataclass
class PidGains:
    kp: float
    ki: float = 0.0
    kd: float = 0.0
    out_min: float = -math.inf      # limits of feed-forward + correction, actuator units
    out_max: float = math.inf
    rate_limit: float = math.inf    # actuator units per second
    deadband: float = 0.0           # minimum command change, actuator units
    derivative_filter_s: float = 0.0  # first-order low-pass on the measured rate (noise)

    @classmethod
    def from_config(cls, sec: Section) -> "PidGains":
        sec.unknown_keys({"kp", "ki", "kd", "out_min", "out_max", "rate_limit", "deadband",
                          "derivative_filter_s"})
        g = cls(sec.number("kp", min=0.0), sec.number("ki", 0.0, min=0.0), sec.number("kd", 0.0, min=0.0),
                sec.number("out_min", -math.inf), sec.number("out_max", math.inf),
                sec.number("rate_limit", math.inf, positive=True), sec.number("deadband", 0.0, min=0.0),
                sec.number("derivative_filter_s", 0.0, min=0.0))
        if g.out_min >= g.out_max:
            raise sec.error("out_min", f"must be below out_max ({g.out_max}), got {g.out_min}")
        return g


class Pid:
    """u = ff + kp·e + ki·∫e dt − kd·dy/dt, with e = set point − measurement."""

    def __init__(self, gains: PidGains):
        self.g = gains
        self.reset()

    def reset(self, command: float | None = None) -> None:
        self.integral = 0.0
        self.last_measurement: float | None = None
        self.rate = 0.0
        self.command = command          # last command sent (None: nothing sent yet)

    def update(self, setpoint: float, measurement: float, dt: float, feed_forward: float = 0.0) -> float:
        g = self.g
        error = setpoint - measurement
        if self.last_measurement is not None and dt > 0:
            raw = (measurement - self.last_measurement) / dt
            self.rate += (raw - self.rate) * dt / (g.derivative_filter_s + dt)
        rate = self.rate
        self.last_measurement = measurement
        unclamped = feed_forward + g.kp * error + g.ki * (self.integral + error * dt) - g.kd * rate
        saturated_high, saturated_low = unclamped > g.out_max, unclamped < g.out_min
        if not ((saturated_high and error > 0) or (saturated_low and error < 0)):
            self.integral += error * dt
        target = min(max(feed_forward + g.kp * error + g.ki * self.integral - g.kd * rate, g.out_min),
                     g.out_max)
        if self.command is not None:
            step = g.rate_limit * dt
            target = min(max(target, self.command - step), self.command + step)
            if abs(target - self.command) <= g.deadband:
                return self.command
        self.command = target
        return target
