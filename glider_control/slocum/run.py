"""Flies a Slocum mission on the engine (no ROS): every u_cycle_time the layered control gets the glider's
variables from the simulated sensors and its c_* commands go to the simulated actuators. The run's table
uses the names of a Slocum dbd file (m_present_time in epoch seconds, positions in DDMM.mmm)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from datetime import datetime, timezone

import numpy as np

from glider_control.slocum.control import SURFACE_DEPTH_M, LayeredControl
from glider_control.slocum.reader import Mission, deg_to_ddmm
from glider_sim.config import Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.environment import NO_SEABED_M, Environment
from glider_sim.engine.frames import R_EARTH, wrap_180
from glider_sim.engine.simulator import Simulator


def epoch_seconds(iso: str) -> float:
    """Epoch seconds of an ISO 8601 time (UTC when it carries no zone), as m_present_time counts."""
    t = datetime.fromisoformat(iso.replace("Z", "+00:00"))
    if t.tzinfo is None:
        t = t.replace(tzinfo=timezone.utc)
    return t.timestamp()


GLIDER_COLUMNS = ("m_present_time", "m_depth", "m_pitch", "m_roll", "m_heading", "m_battpos",
                  "m_ballast_pumped", "m_fin", "m_altitude")       # the row's columns as the glider read them
COLUMNS = ("m_present_time", "m_depth", "m_pitch", "m_roll", "m_heading", "c_heading", "m_ballast_pumped",
           "c_ballast_pumped", "m_battpos", "c_battpos", "m_fin", "c_fin", "c_pitch", "m_lat", "m_lon",
           "m_gps_lat", "m_gps_lon", "m_water_vx", "m_water_vy", "m_altitude", "m_x_lmc", "m_y_lmc",
           "m_speed", "m_avg_speed", "m_dist_to_wpt", "c_wpt_lat", "c_wpt_lon", "m_water_depth",
           "x_true_lat", "x_true_lon")


def write_flight(path, rows: list[dict], columns, metadata: dict) -> None:
    """The flight table as CSV with `# key: value` metadata lines; 10 significant digits keep DDMM.mmm
    positions to the centimetre and epoch times to the millisecond; None is written as nan."""
    with open(path, "w") as fh:
        for k, v in metadata.items():
            fh.write(f"# {k}: {v}\n")
        fh.write(",".join(columns) + "\n")
        for r in rows:
            fh.write(",".join("nan" if r.get(c) is None else f"{float(r[c]):.10g}" for c in columns) + "\n")


@dataclass
class Start:
    """Where and when the mission starts; `current`: the true depth-averaged current (east, north) m/s of
    the simulated sea; `water_v`: the glider's own estimate (m_water_vx, m_water_vy) at the start;
    `water_depth_m`: a level seabed (None: no seabed); `actuators`: engine positions at the start."""
    t0: float
    lat: float
    lon: float
    current: tuple[float, float] = (0.0, 0.0)
    water_v: tuple[float, float] = (0.0, 0.0)
    water_depth_m: float | None = None
    initial_wpt: int | None = None
    cycle_start: float | None = None
    heading_deg: float = 0.0
    avg_speed: float = 0.25
    density: tuple[list, list] | None = None          # (depth_m, density_kgm3) table; None: the vehicle's
    seabed_grid: tuple[list, list, list] | None = None   # (north_m, east_m, depth_m[n][e]) about the start;
                                                         # overrides water_depth_m
    actuators: dict = field(default_factory=dict)


def ddmm_array(deg: np.ndarray) -> np.ndarray:
    """reader.deg_to_ddmm on an array."""
    a = np.abs(deg)
    d = np.floor(a)
    return np.copysign(100.0 * d + (a - d) * 60.0, deg)


class Channel:
    """A dbd channel of an engine actuator column: channel = column / scale + offset (vehicle `logging:`)."""

    def __init__(self, vehicle, column: str, default: tuple[str, float, float]):
        self.name, self.scale, self.offset = vehicle.logging.get(column, default)

    def to_dbd(self, v: float) -> float:
        return v / self.scale + self.offset

    def to_engine(self, v: float) -> float:
        return self.scale * (v - self.offset)


def environment(vehicle, start: Start) -> Environment:
    data = {"origin_lat_deg": start.lat, "origin_lon_deg": start.lon,
            "density": {"kind": "constant", "value_kgm3": vehicle.reference_density},
            "current": {"kind": "uniform", "north_mps": start.current[1], "east_mps": start.current[0]}}
    if start.density is not None:
        data["density"] = {"kind": "table", "depth_m": list(start.density[0]),
                           "density_kgm3": list(start.density[1])}
    if start.seabed_grid is not None:
        north, east, depth = start.seabed_grid
        data["seabed"] = {"kind": "grid", "north_m": list(north), "east_m": list(east),
                          "depth_m": [list(r) for r in depth]}
    elif start.water_depth_m is not None:
        data["seabed"] = {"kind": "constant", "depth_m": float(start.water_depth_m)}
    return Environment.from_config(Section(data, "<slocum start>", "environment"))


class SlocumRun:
    """The engine with the layered control in the loop; `rows` holds one dbd-named row per control cycle."""

    def __init__(self, mission: Mission, vehicle, start: Start, seed: int = 0):
        self.mission, self.vehicle, self.start = mission, vehicle, start
        self.env = environment(vehicle, start)
        self.sim = Simulator(vehicle, self.env, seed=seed)
        self.battpos = Channel(vehicle, "battery_mm", ("m_battpos", 1.0, 0.0))
        self.pump = Channel(vehicle, "pump_cc", ("m_ballast_pumped", 1.0, 0.0))
        self.fin = Channel(vehicle, "rudder_deg", ("m_fin", 1.0, 0.0))
        acts = self.sim.actuators
        limits = {"c_ballast_pumped": (acts["pump"].lo, acts["pump"].hi),
                  "c_battpos": tuple(sorted(self.battpos.to_dbd(v) for v in (acts["battery"].lo,
                                                                           acts["battery"].hi)))}
        init = {"pump": acts["pump"].hi, "battery": acts["battery"].hi}   # surface attitude, full buoyancy
        init.update(start.actuators)
        self.sim.reset(heading_deg=start.heading_deg, actuators=init)
        self.ctl = LayeredControl(mission, start.t0, start.lat, start.lon, start.water_v, start.initial_wpt,
                                  start.cycle_start, limits, start.avg_speed)
        self.rows: list[dict] = []
        self._wpt, self._wpt_ddmm = None, (math.nan, math.nan)

    def glider_vars(self, reading: dict) -> dict:
        """The glider's view: sensor readings and reported actuator positions, under their dbd names."""
        pos = self.sim.actuator_positions()
        gps = reading["gps"]
        return {"m_present_time": self.start.t0 + self.sim.t, "m_depth": reading["depth_m"],
                "m_altitude": reading["altitude_m"], "m_pitch": reading["pitch_rad"],
                "m_roll": reading["roll_rad"], "m_heading": reading["heading_rad"],
                "m_battpos": self.battpos.to_dbd(pos["battery"]),
                "m_ballast_pumped": self.pump.to_dbd(pos["pump"]),
                "m_fin": math.radians(pos["rudder"]) if "rudder" in pos else math.nan,
                "m_gps_lat": gps["lat_deg"] if gps else None, "m_gps_lon": gps["lon_deg"] if gps else None}

    def run(self, hours: float, until_fix_hours: float = 0.0) -> "SlocumRun":
        """Fly `hours`; with `until_fix_hours` > 0 keep flying (up to that much longer) until the glider has
        a GPS fix at a surfacing that started after `hours`."""
        sim, ctl = self.sim, self.ctl
        dt = ctl.cycle_s
        t_end = (hours + until_fix_hours) * 3600.0
        t_soft = hours * 3600.0
        rudder = "rudder" in sim.actuators
        first, true_ne = len(self.rows), []
        try:
            while sim.t < t_end - 1e-9 and ctl.done is None:
                if sim.t >= t_soft - 1e-9 and (until_fix_hours <= 0 or self.surfaced_with_fix()):
                    break
                g = self.glider_vars(sim.sample_sensors())
                c = ctl.cycle(g)
                if c.c_ballast_pumped is not None:
                    sim.command("pump", self.pump.to_engine(c.c_ballast_pumped))
                if c.c_battpos is not None:
                    sim.command("battery", self.battpos.to_engine(c.c_battpos))
                if c.c_fin is not None and rudder:
                    sim.command("rudder", math.degrees(c.c_fin))
                self.rows.append(self.row(g, c))
                true_ne.append((sim.x[0], sim.x[1]))
                sim.step(min(dt, t_end - sim.t))
        finally:
            self.positions(self.rows[first:], true_ne)
        return self

    def row(self, g: dict, c) -> dict:
        """One cycle's row; the positions in DDMM.mmm are added for all rows at once by `positions`."""
        ctl, sim = self.ctl, self.sim
        north, east = sim.x[0], sim.x[1]                              # the true position (not the glider's)
        seabed = float(dyn.seabed_at(sim.sb_n, sim.sb_e, sim.sb_d, north, east))
        acts = sim.actuators
        r = {k: g[k] for k in GLIDER_COLUMNS}
        gps_lat, gps_lon = g["m_gps_lat"], g["m_gps_lon"]
        if ctl.c_wpt is not self._wpt:                                # the waypoint in DDMM.mmm, once per leg
            self._wpt = ctl.c_wpt
            self._wpt_ddmm = tuple(map(deg_to_ddmm, ctl.c_wpt)) if ctl.c_wpt else (math.nan, math.nan)
        r.update({"c_heading": c.c_heading, "c_fin": c.c_fin, "c_pitch": c.c_pitch,
                  "c_battpos": self.battpos.to_dbd(acts["battery"].target),
                  "c_ballast_pumped": self.pump.to_dbd(acts["pump"].target),
                  "m_gps_lat": deg_to_ddmm(gps_lat) if gps_lat is not None else math.nan,
                  "m_gps_lon": deg_to_ddmm(gps_lon) if gps_lon is not None else math.nan,
                  "m_water_vx": ctl.water_vx, "m_water_vy": ctl.water_vy, "m_x_lmc": ctl.x_lmc,
                  "m_y_lmc": ctl.y_lmc, "m_speed": ctl.speed, "m_avg_speed": ctl.avg,
                  "m_dist_to_wpt": ctl.dist_to_wpt if math.isfinite(ctl.dist_to_wpt) else math.nan,
                  "c_wpt_lat": self._wpt_ddmm[0], "c_wpt_lon": self._wpt_ddmm[1],
                  "m_water_depth": seabed if seabed < NO_SEABED_M else math.nan})
        r.update(ctl.states())
        return r

    def positions(self, rows: list[dict], true_ne: list[tuple[float, float]]) -> None:
        """m_lat/m_lon (the dead reckoning m_x_lmc/m_y_lmc about the LMC origin) and x_true_lat/lon (the
        engine's north, east about the start) in DDMM.mmm for `rows`, as arrays: the inverse equirectangular
        projection of engine.frames.latlon_from_local and reader.deg_to_ddmm, element by element."""
        if not rows:
            return
        ctl, start = self.ctl, self.start
        dr = np.array([(r["m_y_lmc"], r["m_x_lmc"]) for r in rows])
        tru = np.array(true_ne[:len(rows)], dtype=float).reshape(-1, 2)
        columns = {}
        frames = ((("m_lat", "m_lon"), dr, (ctl.lat0, ctl.lon0)),
                  (("x_true_lat", "x_true_lon"), tru, (start.lat, start.lon)))
        for (lat_key, lon_key), ne, (lat0, lon0) in frames:
            lat = lat0 + np.degrees(ne[:, 0] / R_EARTH)
            lon = wrap_180(lon0 + np.degrees(ne[:, 1] / (R_EARTH * math.cos(math.radians(lat0)))))
            columns[lat_key], columns[lon_key] = ddmm_array(lat), ddmm_array(lon)
        values = {k: v.tolist() for k, v in columns.items()}
        for i, r in enumerate(rows):
            for k, v in values.items():
                r[k] = v[i]

    @property
    def columns(self) -> tuple[str, ...]:
        return COLUMNS + tuple(self.ctl.states())

    def surfaced_with_fix(self) -> bool:
        """At the surface with a GPS fix since it came up."""
        ctl = self.ctl
        return self.sim.x[2] < SURFACE_DEPTH_M and math.isfinite(ctl.last_surfaced_t) and \
            ctl.last_fix_t >= ctl.last_surfaced_t
