"""The virtual-mooring mission controller, written as it would run on the vehicle: it sees only
sensor readings and reported actuator positions (an `Observation`) and returns actuator commands.

States (Nakamura 2013 §I, Fig. 1; braking Figs. 36-37):
  IDLE → PRE_DIVE → DIVE → BRAKE → SLEEP → ASCEND → SURFACE → DIVE ... → COMPLETE
  any fault → EMERGENCY_ASCENT (pump to full buoyancy, battery aft, drop weight if not rising);
  the mission is over once it is at the surface, with the reason kept in `reason`.
Each state has an entry handler (run once on entering it) and a tick handler (run every control
step while in it), in the one table MissionController.HANDLERS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from glider_control.config import MissionConfig
from glider_control.guidance import DeadReckoner, FlightModel, course_to
from glider_control.pid import Pid
from glider_sim.engine.frames import latlon_from_local, local_from_latlon, wrap_pi


class State(StrEnum):
    """The mission states; the value is the name logged and published on /glider/mission/state."""
    IDLE = "IDLE"
    PRE_DIVE = "PRE_DIVE"
    DIVE = "DIVE"
    BRAKE = "BRAKE"
    SLEEP = "SLEEP"
    ASCEND = "ASCEND"
    SURFACE = "SURFACE"
    COMPLETE = "COMPLETE"
    EMERGENCY = "EMERGENCY_ASCENT"


FLYING = (State.DIVE, State.BRAKE, State.ASCEND)
RATE_TAU_S = 30.0                  # depth-rate filter time constant
TOUCHDOWN_STILL_S = 120.0          # depth unchanged this long near the charted seabed = landed
LIFTOFF_M = 0.5                  # rise above the landing depth that counts as lift-off
ROLL_AUTHORITY_DEG = 5.0          # roll error with the roll loop pinned that counts as lost authority
RISING_MPS = 0.02                  # an emergency ascent slower than this releases the drop weight
CHANGEABLE = {"circle_lat_deg", "circle_lon_deg", "circle_radius_m", "seabed_depth_m", "max_depth_m",
              "sleep_s", "cycles"}


@dataclass
class Observation:
    """What the vehicle knows at time t; NaN marks a missing reading."""
    t: float
    depth_m: float = math.nan
    pitch_rad: float = math.nan
    roll_rad: float = math.nan
    heading_rad: float = math.nan
    altitude_m: float = math.nan
    fix: tuple[float, float] | None = None      # (lat, lon) deg
    actuators: dict[str, float] = field(default_factory=dict)
    power_w: float = 0.0                       # actuators' electrical power
    leak: bool = False


@dataclass
class ActuatorWatch:
    """Fault detection: a commanded actuator must make progress toward its command."""
    command: float | None = None
    progress_pos: float = math.nan
    progress_t: float = 0.0


class MissionController:
    def __init__(self, cfg: MissionConfig, vehicle, autostart: bool = True):
        """`vehicle`: the glider_sim Vehicle whose actuators, rating and hydrodynamic coefficients
        (for the dead-reckoning flight model) the onboard software knows."""
        self.cfg = cfg
        self.fitted = set(vehicle.actuators)
        self.vehicle_max_depth_m = vehicle.max_depth_m
        hydro = vehicle.hydro
        self.flight = FlightModel(hydro["K_D0"], hydro["K_D"], hydro["K_L"])
        self.state = State.IDLE
        self.reason = ""
        self.done = False
        self.paused = False
        self.start_requested = autostart
        self.cycle = 0                          # completed dive cycles
        self.t = self.t_start = self.state_since = 0.0
        self.events: list[dict] = []            # every transition: t, state, depth, note
        self.energy_j: dict[str, float] = {}
        self.surfacings: list[dict] = []
        self.fixes: list[tuple[float, float, float]] = []      # (t, north, east) about the circle
        self.dr = DeadReckoner()
        self.pending: dict[str, float] = {}
        self.pitch_pid, self.heading_pid = Pid(cfg.pitch), Pid(cfg.heading)
        self.roll_pid = Pid(cfg.roll)
        self.commands: dict[str, float] = {}
        self.outbox: dict[str, float] = {}       # commands not yet handed out
        self.watch = {name: ActuatorWatch() for name in cfg.actuator_timeout_s}
        self.depth = self.depth_rate = math.nan
        self.last_good = {"depth": 0.0, "attitude": 0.0}
        self.heading_sp = math.nan
        self.roll_sp = 0.0
        self.stall_ref = (0.0, math.nan)
        self.landing_depth = math.nan
        self.still_ref = (0.0, math.nan)
        self.first_fix_t: float | None = None
        self.surface_fixes: list[tuple[float, float, float]] = []
        self.have_dive_current = False
        self.drop_released = False
        self.speed_h = 0.0
        self.pinned_since: float | None = None

    # ---- operator interface ---------------------------------------------------------
    # Each returns (ok, message): ok is False when there was nothing to do.
    def start(self) -> tuple[bool, str]:
        if self.state == State.IDLE:
            self.start_requested = True
            return True, "starting"
        if self.paused:
            self.paused = False
            return True, "resuming"
        return False, f"already running ({self.state})"

    def abort(self, reason: str = "abort_requested") -> tuple[bool, str]:
        if self.state in (State.EMERGENCY, State.COMPLETE, State.IDLE):
            return False, f"nothing to abort ({self.state})"
        self._emergency(reason)
        return True, f"aborting: {reason}"

    def pause_at_surface(self) -> tuple[bool, str]:
        self.paused = True
        return True, "will hold at the surface after the current cycle"

    def request_change(self, name: str, value: float) -> None:
        """Queue a mission change; it takes effect when the glider next leaves the surface (the end of
        the surfacing between cycles, or of PRE_DIVE before the first dive)."""
        if name not in CHANGEABLE:
            raise ValueError(f"mission parameter '{name}' cannot be changed "
                             f"(changeable: {', '.join(sorted(CHANGEABLE))})")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"mission parameter '{name}' must be finite, got {value}")
        bad = {"circle_radius_m": value <= 0, "sleep_s": value < 0,
               "cycles": value < 1 or value != int(value),
               "max_depth_m": not 0 < value <= self.vehicle_max_depth_m, "seabed_depth_m": value <= 0,
               "circle_lat_deg": abs(value) >= 89, "circle_lon_deg": abs(value) > 360}[name]
        if bad:
            raise ValueError(f"mission parameter '{name}' = {value} is out of range")
        self.pending[name] = value

    # ---- the control step -------------------------------------------------------------
    def update(self, obs: Observation) -> dict[str, float]:
        """One control step; returns the actuator commands that changed (and 'drop_weight')."""
        dt = obs.t - self.t if self.events else 0.0
        self.t = obs.t
        self._sense(obs, dt)
        self._account(obs, dt)
        if self.state == State.IDLE:
            if self.start_requested:
                self.t_start = obs.t
                self._enter(State.PRE_DIVE)
            return self._flush()
        if self.done:
            return self._flush()
        if self.state != State.EMERGENCY:
            reason = self._fault(obs)
            if reason:
                self._emergency(reason)
        tick = self.HANDLERS[self.state][1]
        if tick is not None:
            tick(self, obs, dt)
        return self._flush()

    def _flush(self) -> dict[str, float]:
        out, self.outbox = self.outbox, {}
        return out

    # ---- sensing and bookkeeping ------------------------------------------------------------
    def _sense(self, obs: Observation, dt: float) -> None:
        if math.isfinite(obs.depth_m):
            if math.isfinite(self.depth) and dt > 0:
                rate = (obs.depth_m - self.depth) / dt
                a = min(1.0, dt / RATE_TAU_S)
                self.depth_rate = (rate if not math.isfinite(self.depth_rate)
                                   else self.depth_rate + a * (rate - self.depth_rate))
            self.depth = obs.depth_m
            self.last_good["depth"] = obs.t
        if math.isfinite(obs.pitch_rad) and math.isfinite(obs.roll_rad) and math.isfinite(obs.heading_rad):
            self.last_good["attitude"] = obs.t
        resting = (self.state in (State.SLEEP, State.IDLE)
                   or (self.state == State.ASCEND and not self._lifted()))
        if self.state in FLYING and math.isfinite(obs.pitch_rad) and math.isfinite(self.depth_rate):
            self.speed_h = self.flight.horizontal_speed(self.depth_rate, obs.pitch_rad)
        elif self.state not in FLYING:
            self.speed_h = 0.0
        if dt > 0 and math.isfinite(obs.heading_rad):
            self.dr.advance(dt, obs.heading_rad, self.speed_h, resting)
        if obs.fix is not None:
            self._on_fix(obs)

    def _account(self, obs: Observation, dt: float) -> None:
        if dt <= 0 or self.state == State.IDLE:
            return
        hotel = self.cfg.sleep_hotel_w if self.state == State.SLEEP else self.cfg.hotel_w
        self.energy_j[self.state] = self.energy_j.get(self.state, 0.0) + (obs.power_w + hotel) * dt

    def _enter(self, state: State, note: str = "") -> None:
        self.state, self.state_since = state, self.t
        self._log(note, transition=True)
        self.stall_ref = (self.t, self.depth)
        entry = self.HANDLERS[state][0]
        if entry is not None:
            entry(self)

    def _log(self, note: str, transition: bool = False) -> None:
        self.events.append({"t": self.t, "state": self.state, "depth_m": self.depth, "cycle": self.cycle,
                            "note": note, "transition": transition})

    def _start_leg(self, leg, roll_gains) -> None:
        self.pitch_pid.reset(leg.battery_mm)
        self.heading_pid.reset()
        self.roll_pid = Pid(roll_gains)
        self.roll_pid.reset(0.0)
        self._set(pump=leg.pump_cc, battery=leg.battery_mm, roll=0.0)

    def _set(self, pump: float | None = None, battery: float | None = None,
             roll: float | None = None) -> None:
        for name, value in (("pump", pump), ("battery", battery), (self.cfg.roll_actuator, roll)):
            if value is None or name not in self.fitted:
                continue
            if self.commands.get(name) != value:
                self.commands[name] = self.outbox[name] = value
                w = self.watch.get(name)
                if w is not None:
                    w.command, w.progress_t, w.progress_pos = value, self.t, math.nan

    # ---- faults -------------------------------------------------------------------------
    def _fault(self, obs: Observation) -> str:
        cfg, t = self.cfg, obs.t
        if obs.leak:
            return "leak"
        if t - self.t_start > cfg.mission_timeout_s:
            return "mission_timeout"
        if self.state == State.SLEEP:                  # sensors and actuators are off while sleeping
            return ""
        if math.isfinite(self.depth) and self.depth > cfg.max_depth_m:
            return "depth_limit"
        for channel, last in self.last_good.items():
            if t - last > cfg.sensor_timeout_s:
                return f"sensor_lost:{channel}"
        for name, w in self.watch.items():
            pos = obs.actuators.get(name, math.nan)
            if w.command is None or not math.isfinite(pos):
                continue
            tol = cfg.actuator_tolerance[name]
            if abs(pos - w.command) <= tol or not abs(pos - w.progress_pos) < tol:
                w.progress_t, w.progress_pos = t, pos      # at the command, or moving toward it
            elif t - w.progress_t > cfg.actuator_timeout_s[name]:
                return f"{name}_fault"
        if (cfg.roll_actuator == "wingtip" and self.pinned_since is not None
                and t - self.pinned_since > cfg.actuator_timeout_s["wingtip"]):
            return "wingtip_fault"
        if self.state in FLYING and self._pump_idle(obs) and (self.state != State.ASCEND or self._lifted()):
            t0, d0 = self.stall_ref
            if not math.isfinite(d0) or abs(self.depth - d0) >= cfg.stall_m:
                self.stall_ref = (t, self.depth)
            elif t - t0 > cfg.stall_s:
                return "no_vertical_progress"
        else:
            self.stall_ref = (t, self.depth)
        return ""

    def _pump_idle(self, obs: Observation) -> bool:
        cmd, pos = self.commands.get("pump"), obs.actuators.get("pump", math.nan)
        return cmd is None or abs(pos - cmd) <= self.cfg.actuator_tolerance.get("pump", 1.0)

    def _emergency(self, reason: str) -> None:
        self.reason = reason
        self._enter(State.EMERGENCY, note=reason)

    def _emergency_ascent(self, obs: Observation, dt: float) -> None:
        rising = math.isfinite(self.depth_rate) and self.depth_rate < -RISING_MPS
        if (not self.drop_released and self.cfg.drop_weight_kg > 0 and not rising
                and self.t - self.state_since > self.cfg.drop_weight_after_s):
            self.drop_released = True
            self.outbox["drop_weight"] = self.cfg.drop_weight_kg
            self._log("drop weight released")
        at_surface = ((math.isfinite(self.depth) and self.depth < self.cfg.surface_depth_m)
                      or obs.fix is not None)
        if at_surface and not self.done:
            self.done = True
            self._log(f"at the surface: {self.reason}")

    # ---- navigation --------------------------------------------------------------------
    def _local(self, lat: float, lon: float) -> tuple[float, float]:
        return local_from_latlon(lat, lon, self.cfg.circle_lat_deg, self.cfg.circle_lon_deg)

    def _on_fix(self, obs: Observation) -> None:
        north, east = self._local(*obs.fix)
        self.fixes.append((obs.t, north, east))
        if self.state not in (State.PRE_DIVE, State.SURFACE):
            return
        first = self.first_fix_t is None
        if first:
            self.first_fix_t = obs.t
            dist = math.hypot(north, east)
            self.surfacings.append({"t": obs.t, "cycle": self.cycle, "north_m": north, "east_m": east,
                                    "distance_m": dist, "inside": dist <= self.cfg.circle_radius_m,
                                    "dr_error_m": math.hypot(north - self.dr.north_m, east - self.dr.east_m)})
        self.surface_fixes.append((obs.t, north, east))
        if not self.cfg.gps_correction:
            if not self.fixes[:-1]:
                self.dr.fix(north, east)          # the deployment position is known; nothing after it
            return
        if first and self.state == State.SURFACE:
            self.dr.correct(north, east, self.cfg.current_gain, min_flight_s=600.0)
            self.have_dive_current = True
        else:
            self.dr.fix(north, east)

    def _guide(self, obs: Observation, dt: float, leg_sign: float) -> None:
        """Pitch through the battery; heading (outer) → roll set point → roll actuator (inner)."""
        cfg = self.cfg
        leg = cfg.dive if leg_sign < 0 else cfg.climb
        if not all(math.isfinite(a) for a in (obs.pitch_rad, obs.roll_rad, obs.heading_rad)):
            return
        # pitch: battery forward pitches the nose down, so the loop runs on the negated error
        self._set(battery=self.pitch_pid.update(-leg.pitch_deg, -math.degrees(obs.pitch_rad), dt,
                                                leg.battery_mm))
        self._steer(obs, dt, cfg.turn_sign_dive if leg_sign < 0 else cfg.turn_sign_climb)

    def _steer(self, obs: Observation, dt: float, turn: float) -> None:
        """Heading (outer loop) → roll set point → roll actuator (inner loop)."""
        cfg = self.cfg
        if not (math.isfinite(obs.roll_rad) and math.isfinite(obs.heading_rad)):
            return
        if math.isfinite(cfg.course_deg):
            self.heading_sp = math.radians(cfg.course_deg)
        elif (math.hypot(self.dr.north_m, self.dr.east_m) > cfg.capture_radius_m
              or not math.isfinite(self.heading_sp)):
            self.heading_sp = course_to(self.dr.north_m, self.dr.east_m, 0.0, 0.0, self.dr.current_north_mps,
                                        self.dr.current_east_mps, self.speed_h)
        error_deg = math.degrees(wrap_pi(self.heading_sp - obs.heading_rad))
        self.roll_sp = turn * self.heading_pid.update(error_deg, 0.0, dt)
        command = self.roll_pid.update(self.roll_sp, math.degrees(obs.roll_rad), dt)
        self._set(roll=command)
        # an open-loop stepper reports its step count, not its deflection: a stuck wingtip shows as
        # the roll loop pinned at its limit while the roll stays away from its set point
        g = self.roll_pid.g
        pinned = command <= g.out_min + g.deadband or command >= g.out_max - g.deadband
        if pinned and abs(self.roll_sp - math.degrees(obs.roll_rad)) > ROLL_AUTHORITY_DEG:
            self.pinned_since = self.t if self.pinned_since is None else self.pinned_since
        else:
            self.pinned_since = None

    # ---- states: entry handlers ---------------------------------------------------------------
    def _enter_surface(self) -> None:
        cfg = self.cfg
        self.first_fix_t, self.surface_fixes = None, []
        self._set(pump=cfg.surface_pump_cc, battery=cfg.surface_battery_mm, roll=0.0)

    def _enter_dive(self) -> None:
        self._start_leg(self.cfg.dive, self.cfg.roll)

    def _enter_brake(self) -> None:
        self._set(pump=self.cfg.brake_pump_cc, battery=self.cfg.brake_battery_mm)
        self.pinned_since = None
        self.still_ref = (self.t, self.depth)

    def _enter_sleep(self) -> None:
        self.landing_depth = self.depth
        self._set(pump=self.cfg.sleep_pump_cc)

    def _enter_ascend(self) -> None:
        self._start_leg(self.cfg.climb, self.cfg.roll_climb)

    def _enter_emergency(self) -> None:
        cfg = self.cfg
        self._set(pump=max(cfg.climb.pump_cc, cfg.surface_pump_cc), battery=cfg.climb.battery_mm, roll=0.0)

    # ---- states: tick handlers ----------------------------------------------------------------
    def _surface(self, obs: Observation, dt: float) -> None:
        cfg = self.cfg
        if self.first_fix_t is None:
            if self.t - self.state_since < cfg.gps_timeout_s:
                return
            self.first_fix_t = self.t
            self._log("no GPS fix: diving on dead reckoning")
        if self.t - self.first_fix_t < cfg.transmit_s:
            return
        if self.state == State.PRE_DIVE and cfg.gps_correction and not self.have_dive_current:
            self._surface_drift()
        self._apply_pending()
        if self.cycle >= cfg.cycles:
            self._enter(State.COMPLETE)
            self.done = True
            return
        if self.paused:
            return
        self.heading_sp = course_to(self.dr.north_m, self.dr.east_m, 0.0, 0.0, self.dr.current_north_mps,
                                    self.dr.current_east_mps, 1.0)
        self._enter(State.DIVE, note=f"course {math.degrees(self.heading_sp):.0f} deg")

    def _surface_drift(self) -> None:
        """Before the first dive: the drift of the surface fixes is the first current estimate."""
        fixes = self.surface_fixes
        if len(fixes) >= 2 and fixes[-1][0] - fixes[0][0] >= 60.0:
            span = fixes[-1][0] - fixes[0][0]
            self.dr.current_north_mps = (fixes[-1][1] - fixes[0][1]) / span
            self.dr.current_east_mps = (fixes[-1][2] - fixes[0][2]) / span

    def _apply_pending(self) -> None:
        centre = self.cfg.circle_lat_deg, self.cfg.circle_lon_deg
        for name, value in self.pending.items():
            setattr(self.cfg, name, int(value) if name == "cycles" else value)
            self._log(f"{name} = {value}")
        self.pending = {}
        if centre != (self.cfg.circle_lat_deg, self.cfg.circle_lon_deg):
            self._recentre(*centre)

    def _recentre(self, old_lat: float, old_lon: float) -> None:
        """The watch circle moved: the positions known about the old centre (dead reckoning, fixes)
        are re-expressed about the new one, so the next course leads to the new circle."""
        def moved(north: float, east: float) -> tuple[float, float]:
            return self._local(*latlon_from_local(north, east, old_lat, old_lon))
        self.dr.north_m, self.dr.east_m = moved(self.dr.north_m, self.dr.east_m)
        self.fixes = [(t, *moved(n, e)) for t, n, e in self.fixes]
        self.surface_fixes = [(t, *moved(n, e)) for t, n, e in self.surface_fixes]

    def _dive(self, obs: Observation, dt: float) -> None:
        cfg = self.cfg
        if math.isfinite(self.depth) and self.depth > cfg.control_depth_m:
            self._guide(obs, dt, -1.0)
        ramp_s = abs(cfg.brake_pump_cc - cfg.dive.pump_cc) / (cfg.brake_pump_rate_cc_min / 60.0)
        rate = self.depth_rate if math.isfinite(self.depth_rate) else 0.0
        # Fig. 36: the ramp to neutral takes ramp_s; at the brake trim the descent rate falls about
        # linearly with the net buoyancy, so the vehicle sinks ½·w_brake·ramp_s before it is neutral
        margin = 0.5 * ramp_s * max(rate, 0.0) * cfg.brake_trim_rate_ratio
        near_bottom = (cfg.brake_altitude_m > 0 and math.isfinite(obs.altitude_m)
                       and obs.altitude_m < cfg.brake_altitude_m)
        if rate > 0 and (self.depth >= cfg.seabed_depth_m - margin or near_bottom):
            self._enter(State.BRAKE, note=f"margin {margin:.0f} m")

    def _brake(self, obs: Observation, dt: float) -> None:
        cfg = self.cfg
        self._steer(obs, dt, cfg.turn_sign_dive)          # the flat braking glide still holds station
        touched = math.isfinite(obs.altitude_m) and obs.altitude_m < cfg.touchdown_altitude_m
        t0, d0 = self.still_ref
        if not math.isfinite(d0) or abs(self.depth - d0) > 0.05:
            self.still_ref = (self.t, self.depth)
        elif self.t - t0 > TOUCHDOWN_STILL_S and self.depth > cfg.seabed_depth_m - 50.0:
            touched = True
        if touched:
            self._enter(State.SLEEP)

    def _sleep(self, obs: Observation, dt: float) -> None:
        if self.t - self.state_since >= self.cfg.sleep_s - 1e-9:
            self._enter(State.ASCEND)

    def _lifted(self) -> bool:
        return not math.isfinite(self.landing_depth) or self.depth < self.landing_depth - LIFTOFF_M

    def _ascend(self, obs: Observation, dt: float) -> None:
        if math.isfinite(self.depth) and self.depth < self.cfg.control_depth_m:
            self._set(roll=0.0)                   # wings level through the surface zone
        elif self._lifted():
            self._guide(obs, dt, 1.0)
        if math.isfinite(self.depth) and self.depth < self.cfg.surface_depth_m:
            self.cycle += 1
            self.landing_depth = math.nan
            self._enter(State.SURFACE)

    # state: (entry handler, tick handler)
    HANDLERS = {
        State.IDLE: (None, None),
        State.PRE_DIVE: (_enter_surface, _surface),
        State.DIVE: (_enter_dive, _dive),
        State.BRAKE: (_enter_brake, _brake),
        State.SLEEP: (_enter_sleep, _sleep),
        State.ASCEND: (_enter_ascend, _ascend),
        State.SURFACE: (_enter_surface, _surface),
        State.COMPLETE: (None, None),
        State.EMERGENCY: (_enter_emergency, _emergency_ascent),
    }

    # ---- for the engine runner ----------------------------------------------------------------
    def wake_time(self) -> float:
        """While sleeping, the next time the controller has something to do."""
        return self.state_since + self.cfg.sleep_s if self.state == State.SLEEP else self.t

    def diagnostics(self) -> dict[str, str]:
        values = {"state": self.state, "cycle": self.cycle, "reason": self.reason, "paused": self.paused,
                  "sensors_powered": self.state != State.SLEEP,
                  "heading_sp_deg": round(math.degrees(self.heading_sp), 2)
                  if math.isfinite(self.heading_sp) else "nan", "roll_sp_deg": round(self.roll_sp, 3),
                  "dr_north_m": round(self.dr.north_m, 1), "dr_east_m": round(self.dr.east_m, 1),
                  "current_north_mps": round(self.dr.current_north_mps, 4),
                  "current_east_mps": round(self.dr.current_east_mps, 4)}
        values.update({f"energy_{k}_wh": round(v / 3600.0, 4) for k, v in self.energy_j.items()})
        return {k: str(v) for k, v in values.items()}
