"""The layered control of the Slocum flight software, run on a mission read by glider_control.slocum.reader.

Slocum Glider Operators Manual, "Layered control": the behaviours form a stack in file order, an earlier
one has the higher priority. Every control cycle (u_cycle_time) each behaviour updates its state
(uninited -> waiting for activation -> active -> complete) and, when active, may command the three axes:
heading (c_heading, c_fin or a waypoint), pitch (c_battpos or c_pitch, the servo on pitch) and buoyancy
(c_ballast_pumped). Per axis the highest-priority command wins. "Stack idle" and "pitch idle" look at the
axes commanded by the behaviours below (as glidersim, Merckelbach, evaluates the stack from the bottom).

The controller sees only the glider's variables (a dict of m_* sensor values, like the glider's own
software); it keeps its own dead reckoning (m_x_lmc/m_y_lmc, m_lat/m_lon), its depth-averaged current
estimate m_water_vx/vy from the surfacing fixes, and returns the c_* commands of the cycle.
"""
from __future__ import annotations

import calendar
import math
import time
from dataclasses import dataclass

from glider_control.slocum import reader as R
from glider_control.slocum.reader import Behavior, Mission
from glider_sim.engine.frames import latlon_from_local, local_from_latlon, wrap_pi

UNINITED, WAITING, ACTIVE, COMPLETE = 1, 2, 3, 4          # behaviour states as the glider logs them
STATE_NAMES = {UNINITED: "uninited", WAITING: "waiting for activation", ACTIVE: "active",
               COMPLETE: "complete"}
SURFACE_DEPTH_M = 0.5       # at the surface below this m_depth (glidersim ends its climb on m_depth near 0)
MIN_FLIGHT_DEPTH_M = 1.0    # dead reckoning counts through-water speed below this depth only
ALPHA_RAD = 0.04            # [estimate] a Slocum's attack angle at its usual pitch (Merckelbach 2019)
HOVER_RATE_MPS = 0.025      # [estimate] |m_depth_rate| below this is hovering (stop_when_hover_for)
STALL_SPEED_MPS = 0.05      # [estimate] m_speed below this, while flying, counts as stalled
SAMEDEPTH_M = 0.5           # [estimate] abend samedepth_for: depth change below this is "the same depth"
FIN_KP, FIN_KI = 0.8, 0.001  # [gs] glidersim Slocum shallow heading PID (rad fin per rad, per rad s)
FIN_MAX_RAD = 0.23          # [data] comet's heading autopilot limits c_fin to +-0.23 rad (docs/slocum_g2)
PITCH_GAIN = 0.4            # [gs] glidersim's pitch PID: inches of battpos per unit of tan(pitch) error
PITCH_DEADBAND_RAD = 0.0524  # [estimate] 3 deg: the servo on pitch holds the battery inside this error
FORWARD = math.inf          # battery fully forward / pump fully out: clipped to the glider's limits
AVG_SPEED_ALPHA = 0.001     # [estimate] m_avg_speed: a running mean of m_speed over hours of cycles
DEFAULTS = {"u_cycle_time": 4.0, "u_use_current_correction": 0.0,     # Slocum masterdata defaults
            "u_alt_reqd_good_in_a_row": 3.0}


@dataclass
class Commands:
    """One cycle's outputs; None = the axis is not commanded (the actuator holds)."""
    c_heading: float | None = None
    c_fin: float | None = None
    c_battpos: float | None = None
    c_pitch: float | None = None
    c_ballast_pumped: float | None = None


NO_COMMANDS: dict = {}      # an inactive behaviour's commands (shared; never written to)


class Beh:
    """A behaviour: its arguments, state and start condition; subclasses give `act` (the commands) and
    `finished` (the stop condition)."""

    def __init__(self, spec: Behavior, ctl: "LayeredControl", index: int):
        self.spec, self.ctl, self.index = spec, ctl, index
        self.name = spec.name
        self.args = {k: a.value for k, a in spec.args.items()}     # read once: the arguments never change
        self.state = UNINITED
        self.start_when = int(spec.get("start_when", R.IMMEDIATELY))
        self.when_secs = spec.get("when_secs", 0.0)
        self.t_active = math.nan
        self.t_ref = ctl.t0                      # every-when_secs timer start

    def arg(self, name: str, default: float) -> float:
        return self.args.get(name, default)

    def can_start(self, g: dict, busy: set[str]) -> bool:
        """start_when (reader.START_WHEN), `busy`: the axes commanded by the behaviours below."""
        sw, t = self.start_when, g["m_present_time"]
        if sw == R.IMMEDIATELY:
            return True
        if sw == R.STACK_IDLE:
            return not ({"pitch", "bpump"} & busy)
        if sw == R.PITCH_IDLE:
            return "pitch" not in busy
        if sw == R.WHEN_SECS:
            return t - self.ctl.t0 > self.when_secs
        if sw == R.EVERY_SECS:
            return t - self.t_ref > self.when_secs
        if sw == R.NOCOMM_SECS:
            return t - self.ctl.last_comms > self.when_secs
        if sw == R.WHEN_WPT_DIST:
            return self.ctl.dist_to_wpt < self.arg("when_wpt_dist", 0.0)
        if sw == R.UTC_TIME:
            return utc_due(self.spec, t)
        raise AssertionError(sw)                 # the reader refuses every other value

    def update(self, g: dict, busy: set[str]) -> dict:
        """Advance the state machine; returns the commands {axis: (name, value)} when active."""
        if self.state != ACTIVE:
            if self.state == UNINITED:
                self.state = WAITING
            if self.state != WAITING or not self.can_start(g, busy):
                return NO_COMMANDS
            self.state, self.t_active, self.t_ref = ACTIVE, g["m_present_time"], g["m_present_time"]
            self.activate(g)
        out = self.act(g)
        if self.finished(g):
            self.complete(g)
        return out

    def activate(self, g: dict) -> None:
        pass

    def act(self, g: dict) -> dict:
        return NO_COMMANDS

    def finished(self, g: dict) -> bool:
        return False

    def complete(self, g: dict) -> None:
        self.state = COMPLETE


def utc_due(spec: Behavior, t: float) -> bool:
    """start_when 13: the minute when_utc_min/hour/day/month (-1 = any) has come, within a minute."""
    now = time.gmtime(t)
    keys = ("when_utc_min", "when_utc_hour", "when_utc_day", "when_utc_month")
    parts = [int(spec.get(k, -1)) for k in keys]
    minute, hour, day, month = (p if p >= 0 else d for p, d in
                                zip(parts, (now.tm_min, now.tm_hour, now.tm_mday, now.tm_mon)))
    due = calendar.timegm((now.tm_year, month, day, hour, minute, 0, 0, 0, 0))
    return due <= t < due + 60.0


def pitch_command(use_pitch: float, value: float) -> tuple[str, float]:
    """d_/c_use_pitch: 1 battery position (in), 2 pitch set once, 3 servo on pitch (rad); 2 is flown as 3."""
    return ("c_battpos", value) if int(use_pitch) == 1 else ("c_pitch", value)


class UpDown:
    """One dive_to or climb_to leg (Slocum yo / dive_to / climb_to arguments with prefix d_ or c_)."""

    def __init__(self, beh: Beh, prefix: str, diving: bool):
        a = lambda k, d: beh.arg(prefix + k, d)          # noqa: E731
        self.diving = diving
        self.depth, self.altitude = a("target_depth", 10.0), a("target_altitude", -1.0)
        self.bpump = a("bpump_value", -233.0 if diving else 233.0)
        self.pitch = pitch_command(a("use_pitch", 3), a("pitch_value", -0.4363 if diving else 0.4363))
        self.hover_for, self.stalled_for = a("stop_when_hover_for", 180.0), a("stop_when_stalled_for", 240.0)
        self._commands = {"pitch": self.pitch, "bpump": ("c_ballast_pumped", self.bpump)}

    def commands(self) -> dict:
        """The leg's commands (one dict, built once: the caller only reads it)."""
        return self._commands

    def done(self, g: dict, ctl: "LayeredControl") -> bool:
        z, alt = g["m_depth"], g["m_altitude"]
        if self.diving:
            if z >= self.depth or (self.altitude > 0 and math.isfinite(alt) and 0 < alt <= self.altitude):
                return True
        elif z <= self.depth or (self.altitude > 0 and math.isfinite(alt) and alt >= self.altitude):
            return True
        return (0 <= self.hover_for < ctl.hover_s) or (0 <= self.stalled_for < ctl.stalled_s)


class Yo(Beh):
    """yo: dives and climbs between the d_ and c_ targets, num_half_cycles_to_do of them (-1: forever)."""

    def activate(self, g):
        self.legs = (UpDown(self, "d_", True), UpDown(self, "c_", False))
        self.leg = 0
        self.half_cycles = 0
        self.ctl.reset_stall()

    def act(self, g):
        leg = self.legs[self.leg]
        if leg.done(g, self.ctl):
            self.half_cycles += 1
            self.ctl.inflections.append((g["m_present_time"], g["m_depth"]))
            self.leg = 1 - self.leg
            self.ctl.reset_stall()
            # the finished leg holds its commands for this cycle and the next leg commands from the next
            # one: a Slocum yo completes its dive_to/climb_to sub-behaviour in one cycle and starts the
            # other in the following cycle, so the pump reverses one u_cycle_time after the target is seen
            # (every turn of the comet dbd files: c_ballast_pumped flips one record after m_depth <= target)
            return leg.commands() if not self.finished(g) else {}
        return self.legs[self.leg].commands() if not self.finished(g) else {}

    def finished(self, g):
        n = int(self.arg("num_half_cycles_to_do", 2))
        return 0 <= n <= self.half_cycles

    def complete(self, g):
        # end_action 2 (resume) starts over when next activated; 0 (quit) stays complete
        self.state = WAITING if int(self.arg("end_action", 0)) == 2 else COMPLETE


class DiveClimbTo(Beh):
    """dive_to / climb_to: one leg to the target depth or altitude."""

    def activate(self, g):
        self.legs = UpDown(self, "", self.name == "dive_to")
        self.ctl.reset_stall()

    def act(self, g):
        return self.legs.commands()

    def finished(self, g):
        return self.legs.done(g, self.ctl)


class Surface(Beh):
    """surface: climb (c_use_bpump/c_bpump_value, c_use_pitch/c_pitch_value); at the surface hold full
    buoyancy and the battery forward (antenna out), wait gps_wait_time for a fix; end_action 0 quits the
    mission, 1 waits keystroke_wait_time (no pilot: then resumes), 2 resumes."""

    def activate(self, g):
        self.t_surfaced = math.nan
        self.fixed = False
        self.ctl.events.append((g["m_present_time"], f"surface {self.index} active"))

    def act(self, g):
        t = g["m_present_time"]
        if math.isnan(self.t_surfaced):
            if g["m_depth"] > SURFACE_DEPTH_M:
                return {"pitch": pitch_command(self.arg("c_use_pitch", 3), self.arg("c_pitch_value", 0.4363)),
                        "bpump": ("c_ballast_pumped", self.arg("c_bpump_value", 1000.0))}
            self.t_surfaced = t
            self.ctl.surfaced(g)
        if not self.fixed and g.get("m_gps_lat") is not None:
            self.fixed = True
            self.ctl.surface_fix(g)
        return {"pitch": ("c_battpos", FORWARD), "bpump": ("c_ballast_pumped", FORWARD)}

    def finished(self, g):
        if math.isnan(self.t_surfaced):
            return False
        waited = g["m_present_time"] - self.t_surfaced
        if not self.fixed and waited < self.arg("gps_wait_time", 300.0):
            return False
        end = int(self.arg("end_action", 1))
        return end in (0, 2) or waited >= self.arg("keystroke_wait_time", 300.0)

    def complete(self, g):
        self.ctl.last_comms = g["m_present_time"]
        if int(self.arg("end_action", 1)) == 0:
            self.state = COMPLETE
            self.ctl.done = "mission complete (surface end_action quit)"
        else:
            self.state = WAITING


class GotoList(Beh):
    """goto_list: steers to its waypoints in turn; a waypoint is achieved within list_when_wpt_dist
    (list_stop_when 7); num_legs_to_run -1 loops for ever, -2 runs the list once, N runs N legs."""

    def activate(self, g):
        n = len(self.spec.waypoints)
        first = int(self.arg("initial_wpt", -1))
        if self.ctl.initial_wpt is not None:
            first = self.ctl.initial_wpt                     # the glider's own state at a replay
        if first == -2:
            first = min(range(n), key=lambda i: self.ctl.distance_to(self.spec.waypoints[i]))
        self.wpt = max(first, 0) % n
        self.legs = 0

    def act(self, g):
        wpts = self.spec.waypoints
        self.ctl.dist_to_wpt = self.ctl.distance_to(wpts[self.wpt])
        stop = int(self.arg("list_stop_when", R.WHEN_WPT_DIST))
        if stop == R.WHEN_WPT_DIST and self.ctl.dist_to_wpt < self.arg("list_when_wpt_dist", 10.0):
            self.ctl.events.append((g["m_present_time"], f"waypoint {self.wpt} achieved"))
            self.wpt = (self.wpt + 1) % len(wpts)
            self.legs += 1
            self.ctl.dist_to_wpt = self.ctl.distance_to(wpts[self.wpt])
        self.ctl.c_wpt = wpts[self.wpt]
        return {"heading": ("c_wpt", wpts[self.wpt])}

    def finished(self, g):
        n = int(self.arg("num_legs_to_run", -1))
        limit = len(self.spec.waypoints) if n == -2 else n
        return limit >= 0 and self.legs >= limit


class SetHeading(Beh):
    """set_heading: use_heading 1 holds c_heading = heading_value (rad), 4 holds c_fin = heading_value."""

    def act(self, g):
        name = "c_heading" if int(self.arg("use_heading", 1)) == 1 else "c_fin"
        return {"heading": (name, self.arg("heading_value", 0.0))}


class PrepareToDive(Beh):
    """prepare_to_dive: holds the surface attitude until a GPS fix (or wait_time), then completes."""

    def activate(self, g):
        self.fixed = False

    def act(self, g):
        self.fixed |= g.get("m_gps_lat") is not None
        return {"pitch": ("c_battpos", FORWARD), "bpump": ("c_ballast_pumped", FORWARD)}

    def finished(self, g):
        return self.fixed or g["m_present_time"] - self.t_active >= self.arg("wait_time", 720.0)

    def complete(self, g):
        self.state = COMPLETE
        if g.get("m_gps_lat") is not None:
            self.ctl.surface_fix(g)


class Abend(Beh):
    """abend: aborts the mission (overtime, samedepth_for, max_wpt_distance, stalled_for; < 0 disables):
    the glider then climbs with full buoyancy and the mission ends at the surface."""

    def activate(self, g):
        self.abort_limits = tuple(self.arg(k, -1.0) for k in
                                  ("overtime", "samedepth_for", "max_wpt_distance", "stalled_for"))
        self.same_ref = (g["m_present_time"], g["m_depth"])
        self.next_sample = g["m_present_time"]

    def act(self, g):
        ctl, t = self.ctl, g["m_present_time"]
        if ctl.aborted is None:
            reason = None
            overtime, same, far, stall = self.abort_limits
            if 0 <= overtime < t - ctl.t0:
                reason = "overtime"
            if t >= self.next_sample:
                self.next_sample = t + self.arg("samedepth_for_sample_time", 30.0)
                if abs(g["m_depth"] - self.same_ref[1]) > SAMEDEPTH_M or g["m_depth"] < MIN_FLIGHT_DEPTH_M:
                    self.same_ref = (t, g["m_depth"])
                elif 0 <= same < t - self.same_ref[0]:
                    reason = "samedepth_for"
            if 0 <= far < ctl.dist_to_wpt < math.inf:
                reason = "max_wpt_distance"
            if 0 <= stall < ctl.stalled_s:
                reason = "stalled_for"
            if reason:
                ctl.aborted = reason
                ctl.events.append((t, f"abort: {reason}"))
        if ctl.aborted is None:
            return {}
        if g["m_depth"] < SURFACE_DEPTH_M:
            ctl.done = f"aborted: {ctl.aborted}"
        return {"pitch": ("c_battpos", FORWARD), "bpump": ("c_ballast_pumped", FORWARD),
                "heading": ("c_fin", 0.0)}


class Inert(Beh):
    """sample, sensors_in: switch science sensors and set sampling intervals (power only, not emulated);
    they command no axis."""


CLASSES = {"abend": Abend, "surface": Surface, "goto_list": GotoList, "yo": Yo, "dive_to": DiveClimbTo,
           "climb_to": DiveClimbTo, "prepare_to_dive": PrepareToDive, "sample": Inert, "sensors_in": Inert,
           "set_heading": SetHeading}


class LayeredControl:
    """The Slocum layered control on a Mission. `cycle(g)` is called every u_cycle_time with the glider's
    variables g (m_present_time s, m_depth m, m_altitude m or NaN, m_pitch/m_roll/m_heading rad,
    m_battpos in, m_ballast_pumped cc, m_gps_lat/m_gps_lon deg or None when no fix this cycle).

    `water_v`: the glider's depth-averaged current estimate (m_water_vx, m_water_vy) at the start;
    `initial_wpt`: the goto_list waypoint index to start from (a replay continues the glider's list);
    `cycle_start`: the start of the surface behaviours' every-when_secs timer (default t0);
    `limits`: {"c_battpos": (lo, hi) in, "c_ballast_pumped": (lo, hi) cc}, the glider's hardware limits;
    `avg_speed`: m_avg_speed (m/s, horizontal) before the dives have measured it ([estimate] a
    Slocum's usual 0.25 m/s)."""

    def __init__(self, mission: Mission, t0: float, lat: float, lon: float, water_v=(0.0, 0.0),
                 initial_wpt: int | None = None, cycle_start: float | None = None,
                 limits: dict[str, tuple[float, float]] | None = None, avg_speed: float = 0.25):
        self.mission = mission
        self.u = dict(DEFAULTS)
        self.u.update({k: a.value for k, a in mission.sensors.items()})
        self.cycle_s = self.u["u_cycle_time"]
        self.t0 = t0
        self.lat0, self.lon0 = lat, lon                      # LMC origin: the mission's first position
        self._local: dict[tuple[float, float], tuple[float, float]] = {}
        self.x_lmc = self.y_lmc = 0.0                        # dead-reckoned east, north (m)
        self.water_vx, self.water_vy = water_v
        self.initial_wpt = initial_wpt
        self.last_comms = t0
        self.dist_to_wpt = math.inf
        self.c_wpt: tuple[float, float] | None = None
        self.aborted: str | None = None
        self.done: str | None = None
        self.events: list[tuple[float, str]] = []
        self.inflections: list[tuple[float, float]] = []
        self.hover_s = self.stalled_s = 0.0
        self.speed = 0.0
        self.avg = avg_speed
        self.limits = limits or {}
        self.t_dive = t0
        self.dr_surf: tuple[float, float] | None = None
        self.last_surfaced_t = self.last_fix_t = -math.inf
        self.fin_i = 0.0
        self.c_battpos = math.nan
        self.last_t = t0
        self.last_depth = math.nan
        self.depth_rate = 0.0
        self.alt_raw: list[float] = []
        self.behaviors = [CLASSES[b.name](b, self, i) for i, b in enumerate(mission.behaviors)]
        self.state_keys = tuple(f"b_{b.index}_{b.name}_state" for b in self.behaviors)
        for b in self.behaviors:
            if cycle_start is not None:
                b.t_ref = cycle_start

    # ---- navigation --------------------------------------------------------------------------
    def local(self, wpt: tuple[float, float]) -> tuple[float, float]:
        """(north, east) m of a waypoint about the LMC origin (computed once per waypoint)."""
        ne = self._local.get(wpt)
        if ne is None:
            ne = self._local[wpt] = local_from_latlon(wpt[0], wpt[1], self.lat0, self.lon0)
        return ne

    def distance_to(self, wpt: tuple[float, float]) -> float:
        n, e = self.local(wpt)
        return math.hypot(e - self.x_lmc, n - self.y_lmc)

    def position(self) -> tuple[float, float]:
        """The dead-reckoned m_lat, m_lon (deg)."""
        return latlon_from_local(self.y_lmc, self.x_lmc, self.lat0, self.lon0)

    def dead_reckon(self, g: dict, dt: float) -> None:
        """m_speed, the horizontal speed through the water, from the depth rate and the glide angle
        |pitch| + attack angle (the path is steeper than the hull: Merckelbach et al. 2019 §2; Slocum's
        estimate when no speed sensor is fitted); the position moves with it along m_heading plus the
        current estimate, below MIN_FLIGHT_DEPTH_M only (at the surface the next fix resets it)."""
        z = g["m_depth"]
        if math.isfinite(self.last_depth) and dt > 0:
            self.depth_rate = (z - self.last_depth) / dt
        self.last_depth = z
        if z < MIN_FLIGHT_DEPTH_M:
            self.speed = 0.0
            self.reset_stall()
            return
        glide = max(abs(g["m_pitch"]) + ALPHA_RAD, math.radians(5.0))
        self.speed = u_h = abs(self.depth_rate) / math.tan(glide)
        psi = g["m_heading"]
        self.x_lmc += (u_h * math.sin(psi) + self.water_vx) * dt
        self.y_lmc += (u_h * math.cos(psi) + self.water_vy) * dt
        self.avg = (1 - AVG_SPEED_ALPHA) * self.avg + AVG_SPEED_ALPHA * self.speed     # m_avg_speed
        self.hover_s = self.hover_s + dt if abs(self.depth_rate) < HOVER_RATE_MPS else 0.0
        self.stalled_s = self.stalled_s + dt if self.speed < STALL_SPEED_MPS else 0.0

    def reset_stall(self) -> None:
        self.hover_s = self.stalled_s = 0.0

    def surfaced(self, g: dict) -> None:
        self.dr_surf = (self.x_lmc, self.y_lmc)
        self.last_surfaced_t = g["m_present_time"]
        self.events.append((g["m_present_time"], "at surface"))

    def surface_fix(self, g: dict) -> None:
        """A GPS fix at the surface: the depth-averaged current is the gap between the fix and the dead
        reckoning at the surfacing over the time underwater corrects the estimate the DR used (Slocum
        m_water_vx/vy); the DR restarts at the fix."""
        n, e = local_from_latlon(g["m_gps_lat"], g["m_gps_lon"], self.lat0, self.lon0)
        t = g["m_present_time"]
        under = t - self.t_dive
        if self.dr_surf is not None and under > 0:
            dx, dy = e - self.dr_surf[0], n - self.dr_surf[1]
            self.water_vx, self.water_vy = self.water_vx + dx / under, self.water_vy + dy / under
            self.events.append((t, f"m_water_vx {self.water_vx:.3f} m_water_vy {self.water_vy:.3f}"))
        self.x_lmc, self.y_lmc = e, n
        self.dr_surf = None
        self.last_fix_t = t
        self.t_dive = t
        self.last_comms = t

    def heading_to(self, wpt: tuple[float, float]) -> float:
        """Course to the waypoint; with u_use_current_correction 1 to the point upstream of it by the current
        estimate times the time to get there at m_avg_speed (Slocum Operators Manual, current correction;
        glidersim LayeredControl.resolveWpt), recomputed every cycle."""
        n, e = self.local(wpt)
        dx, dy = e - self.x_lmc, n - self.y_lmc
        if self.u["u_use_current_correction"]:
            t_go = math.hypot(dx, dy) / max(self.avg, 0.1)
            dx, dy = dx - self.water_vx * t_go, dy - self.water_vy * t_go
        return math.atan2(dx, dy) % (2 * math.pi)

    # ---- the cycle ---------------------------------------------------------------------------
    def altitude(self, raw: float) -> float:
        """m_altitude: the mean of the last u_alt_reqd_good_in_a_row good raw readings when that many came
        in a row, else NaN (Slocum Operators Manual, altimeter)."""
        n = max(int(self.u["u_alt_reqd_good_in_a_row"]), 1)
        self.alt_raw = (self.alt_raw + [raw])[-n:] if math.isfinite(raw) and raw > 0 else []
        return sum(self.alt_raw) / n if len(self.alt_raw) == n else math.nan

    def cycle(self, g: dict) -> Commands:
        g = dict(g, m_altitude=self.altitude(g["m_altitude"]))
        t = g["m_present_time"]
        self.dead_reckon(g, t - self.last_t)
        self.last_t = t
        busy: set[str] = set()
        won: dict[str, tuple] = {}
        for b in reversed(self.behaviors):                   # bottom of the stack first
            out = b.update(g, busy)
            for axis, cmd in out.items():
                if cmd is not None:
                    busy.add(axis)
                    won[axis] = cmd                          # later (higher priority) overwrite
                else:
                    won.pop(axis, None)                      # an explicit None: the axis is released
        return self.resolve(g, won)

    def resolve(self, g: dict, won: dict) -> Commands:
        """Turn the winning commands into actuator commands: waypoint -> c_heading -> c_fin (PI autopilot),
        c_pitch -> c_battpos (servo on pitch)."""
        c = Commands()
        name, value = won.get("bpump", (None, None))
        c.c_ballast_pumped = self.clip("c_ballast_pumped", value)
        pitch = won.get("pitch")
        if pitch is not None:
            if pitch[0] == "c_battpos":
                self.c_battpos = pitch[1]
            else:
                c.c_pitch = pitch[1]
                if not math.isfinite(self.c_battpos):
                    self.c_battpos = g["m_battpos"]
                err = g["m_pitch"] - pitch[1]             # too nose-up -> battery forward (+)
                if abs(err) > PITCH_DEADBAND_RAD:
                    self.c_battpos += PITCH_GAIN * (math.tan(g["m_pitch"]) - math.tan(pitch[1]))
            self.c_battpos = c.c_battpos = self.clip("c_battpos", self.c_battpos)
        heading = won.get("heading")
        if heading is not None and g["m_depth"] > SURFACE_DEPTH_M:
            if heading[0] == "c_fin":
                c.c_fin = heading[1]
            else:
                c.c_heading = (self.heading_to(heading[1]) if heading[0] == "c_wpt"
                               else heading[1] % (2 * math.pi))
                err = wrap_pi(c.c_heading - g["m_heading"])
                self.fin_i = max(-FIN_MAX_RAD, min(FIN_MAX_RAD, self.fin_i + FIN_KI * err * self.cycle_s))
                c.c_fin = max(-FIN_MAX_RAD, min(FIN_MAX_RAD, FIN_KP * err + self.fin_i))
        else:
            self.fin_i = 0.0
            c.c_fin = 0.0 if g["m_depth"] <= SURFACE_DEPTH_M else None
        return c

    def clip(self, name: str, value: float | None) -> float | None:
        if value is None or name not in self.limits:
            return value
        lo, hi = self.limits[name]
        return min(max(value, lo), hi)

    def states(self) -> dict[str, int]:
        """Every behaviour's state, keyed as the table logs it: b_<index>_<name>_state."""
        return dict(zip(self.state_keys, [b.state for b in self.behaviors]))
