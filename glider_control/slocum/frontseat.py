"""The layered control as a frontseat fed with sensor readings one at a time (no ROS, no engine): a node or
any other host gives it the glider's sensors in engine units each tick; every u_cycle_time of sim time it
runs one control cycle (glider_control.slocum.control) and returns the actuator commands in engine units
(pump cc, battery mm, rudder deg), converted with the vehicle's `logging:` channels as SlocumRun does."""
from __future__ import annotations

import math

from glider_control.slocum.control import STATE_NAMES, LayeredControl
from glider_control.slocum.reader import Mission
from glider_control.slocum.run import Channel


class Frontseat:
    """`t0`: m_present_time at sim time 0 (epoch s); `lat`, `lon`: the position at the start (deg), the
    origin of the dead reckoning; `vehicle`: the vehicle config (its actuators' limits and channels)."""

    def __init__(self, mission: Mission, vehicle, t0: float, lat: float, lon: float):
        self.t0 = t0
        self.battpos = Channel(vehicle, "battery_mm", ("m_battpos", 1.0, 0.0))
        self.pump = Channel(vehicle, "pump_cc", ("m_ballast_pumped", 1.0, 0.0))
        acts = vehicle.actuators                               # settings: min_/max_ in engine units
        limits = {"c_ballast_pumped": (self.pump.to_dbd(acts["pump"]["min_cc"]),
                                       self.pump.to_dbd(acts["pump"]["max_cc"])),
                  "c_battpos": tuple(sorted(self.battpos.to_dbd(acts["battery"][k])
                                            for k in ("min_mm", "max_mm")))}
        self.has_rudder = "rudder" in acts
        self.ctl = LayeredControl(mission, t0, lat, lon, limits=limits)
        self.next_cycle = 0.0
        self.fix: tuple[float, float] | None = None

    @property
    def cycle_s(self) -> float:
        return self.ctl.cycle_s

    def gps(self, lat: float, lon: float) -> None:
        """A GPS fix (deg); the next control cycle sees it as m_gps_lat/m_gps_lon."""
        self.fix = (lat, lon)

    def step(self, t: float, depth_m: float, altitude_m: float, roll: float, pitch: float, heading: float,
             positions: dict[str, float]) -> dict[str, float] | None:
        """Sim time `t` (s) with the latest readings (attitude in rad, altitude NaN without an echo,
        `positions`: the actuators' reported positions in engine units). None between control cycles;
        at a cycle, the commands {actuator: engine units} of the axes that are commanded."""
        if t < self.next_cycle - 1e-9 or self.ctl.done is not None:
            return None
        self.next_cycle = t + self.ctl.cycle_s
        g = {"m_present_time": self.t0 + t, "m_depth": depth_m, "m_altitude": altitude_m, "m_pitch": pitch,
             "m_roll": roll, "m_heading": heading,
             "m_battpos": self.battpos.to_dbd(positions.get("battery", math.nan)),
             "m_ballast_pumped": self.pump.to_dbd(positions.get("pump", math.nan)),
             "m_fin": math.radians(positions.get("rudder", math.nan)),
             "m_gps_lat": self.fix[0] if self.fix else None, "m_gps_lon": self.fix[1] if self.fix else None}
        self.fix = None
        c = self.ctl.cycle(g)
        out = {}
        if c.c_ballast_pumped is not None:
            out["pump"] = self.pump.to_engine(c.c_ballast_pumped)
        if c.c_battpos is not None:
            out["battery"] = self.battpos.to_engine(c.c_battpos)
        if c.c_fin is not None and self.has_rudder:
            out["rudder"] = math.degrees(c.c_fin)
        return out

    @property
    def done(self) -> str | None:
        return self.ctl.done

    def active(self) -> list[str]:
        """The active behaviours, highest priority first, as `index:name`."""
        return [f"{b.index}:{b.name}" for b in self.ctl.behaviors if STATE_NAMES[b.state] == "active"]

    def state_text(self) -> str:
        """One line for mission/state: the active behaviour stack (or why the mission ended)."""
        stack = ",".join(self.active()) or "idle"
        return f"slocum: {stack}" + (f" (done: {self.done})" if self.done else "")
