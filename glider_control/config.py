"""Mission configuration: the `mission:` block of a mission YAML (config/missions/*.yaml).

A mission file is a scenario file (vehicle, environment, initial, dt_s, duration_s, seed; see
glider_sim.engine.scenario) whose `steps:` list is replaced by a `mission:` block. Every field is checked
and a bad one is refused with the file and the dotted field name.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from glider_control.pid import PidGains
from glider_sim.config import ConfigError, Section, load_yaml
from glider_sim.engine.scenario import Scenario, load_scenario

STATES = ("surface", "dive", "brake", "sleep", "ascend")     # the configurable phases
ACTUATOR_TIMEOUT_DEFAULTS = {"pump": 600.0, "battery": 60.0, "roll_mass": 60.0, "wingtip": 60.0}


@dataclass
class Leg:
    pump_cc: float
    battery_mm: float               # feed-forward battery position for the pitch set point
    pitch_deg: float


@dataclass
class MissionConfig:
    cycles: int
    circle_lat_deg: float
    circle_lon_deg: float
    circle_radius_m: float
    seabed_depth_m: float           # charted depth at the mooring point
    surface_depth_m: float
    transmit_s: float
    gps_timeout_s: float
    surface_pump_cc: float
    surface_battery_mm: float
    dive: Leg
    climb: Leg
    brake_pump_cc: float
    brake_battery_mm: float
    brake_pump_rate_cc_min: float
    brake_trim_rate_ratio: float
    brake_altitude_m: float
    touchdown_altitude_m: float
    sleep_s: float
    sleep_pump_cc: float
    gps_correction: bool
    current_gain: float
    capture_radius_m: float
    course_deg: float               # fixed course (trials); NaN: steer for the watch circle
    control_depth_m: float
    roll_actuator: str
    pitch: PidGains
    roll: PidGains
    roll_climb: PidGains
    heading: PidGains
    turn_sign_dive: float
    turn_sign_climb: float
    max_depth_m: float
    stall_s: float
    stall_m: float
    sensor_timeout_s: float
    mission_timeout_s: float
    actuator_timeout_s: dict[str, float]
    actuator_tolerance: dict[str, float]
    hotel_w: float
    sleep_hotel_w: float
    drop_weight_kg: float
    drop_weight_after_s: float
    source: str = ""
    raw: dict = field(default_factory=dict)


@dataclass
class Mission:
    scenario: Scenario              # vehicle, environment, initial state, time step
    config: MissionConfig


def _leg(sec: Section) -> Leg:
    sec.unknown_keys({"pump_cc", "battery_mm", "pitch_deg"})
    return Leg(sec.number("pump_cc"), sec.number("battery_mm"), sec.number("pitch_deg", min=-80.0, max=80.0))


SECTION_KEYS = {          # every block of `mission:` and the fields it may have
    "watch_circle": {"lat_deg", "lon_deg", "radius_m"},
    "states.surface": {"depth_m", "transmit_s", "gps_timeout_s", "pump_cc", "battery_mm"},
    "states.brake": {"pump_cc", "battery_mm", "pump_rate_cc_per_min", "trim_rate_ratio", "altitude_m",
                     "touchdown_altitude_m"},
    "states.sleep": {"duration_s", "pump_cc"},
    "guidance": {"gps_correction", "current_gain", "capture_radius_m", "course_deg"},
    "control": {"start_depth_m", "roll_actuator", "pitch", "roll", "roll_climb", "heading", "turn_sign_dive",
                "turn_sign_climb"},
    "limits": {"max_depth_m", "stall_s", "stall_m", "sensor_timeout_s", "mission_timeout_s",
               "actuator_timeout_s", "actuator_tolerance"},
    "energy": {"hotel_w", "sleep_hotel_w"},
    "drop_weight": {"mass_kg", "after_s"},
}
OPTIONAL = {"energy", "drop_weight"}


def _sections(sec: Section) -> dict[str, Section]:
    """The blocks of a `mission:` mapping by dotted name, their unknown fields refused."""
    sec.unknown_keys({"cycles", "seabed_depth_m", "states"} | {k.split(".")[0] for k in SECTION_KEYS})
    states = sec.section("states")
    for key in states.data:
        if key not in STATES:
            raise states.error(str(key), f"is not a mission state (known: {', '.join(STATES)})")
    out = {"states": states}
    for name, keys in SECTION_KEYS.items():
        parent, _, child = name.rpartition(".")
        block = (out[parent] if parent else sec).section(child, required=name not in OPTIONAL)
        block.unknown_keys(keys)
        out[name] = block
    return out


def _phases(s: dict[str, Section]) -> dict:
    surface, brake, sleep = s["states.surface"], s["states.brake"], s["states.sleep"]
    return dict(
        surface_depth_m=surface.number("depth_m", 2.0, positive=True),
        transmit_s=surface.number("transmit_s", min=0.0),
        gps_timeout_s=surface.number("gps_timeout_s", 1800.0, positive=True),
        surface_pump_cc=surface.number("pump_cc"), surface_battery_mm=surface.number("battery_mm"),
        dive=_leg(s["states"].section("dive")), climb=_leg(s["states"].section("ascend")),
        brake_pump_cc=brake.number("pump_cc"), brake_battery_mm=brake.number("battery_mm"),
        brake_pump_rate_cc_min=brake.number("pump_rate_cc_per_min", positive=True),
        brake_trim_rate_ratio=brake.number("trim_rate_ratio", positive=True, max=1.0),
        brake_altitude_m=brake.number("altitude_m", 0.0, min=0.0),
        touchdown_altitude_m=brake.number("touchdown_altitude_m", 1.0, positive=True),
        sleep_s=sleep.number("duration_s", min=0.0), sleep_pump_cc=sleep.number("pump_cc"))


def _guidance_and_control(s: dict[str, Section], vehicle) -> dict:
    guidance, control = s["guidance"], s["control"]
    roll_actuator = control.string("roll_actuator", choices=("roll_mass", "wingtip"))
    if roll_actuator not in vehicle.actuators:
        raise control.error("roll_actuator", f"'{roll_actuator}' is not fitted to vehicle {vehicle.name}")
    turn = {k: control.number(k) for k in ("turn_sign_dive", "turn_sign_climb")}
    for key, value in turn.items():
        if value not in (-1.0, 1.0):
            raise control.error(key, f"must be +1 or -1, got {value}")
    roll_climb = "roll_climb" if control.has("roll_climb") else "roll"
    return dict(
        gps_correction=guidance.boolean("gps_correction", True),
        current_gain=guidance.number("current_gain", 1.0, min=0.0, max=1.0),
        capture_radius_m=guidance.number("capture_radius_m", 0.0, min=0.0),
        course_deg=guidance.number("course_deg", math.nan) if guidance.has("course_deg") else math.nan,
        control_depth_m=control.number("start_depth_m", 10.0, min=0.0),
        roll_actuator=roll_actuator,
        pitch=PidGains.from_config(control.section("pitch")),
        roll=PidGains.from_config(control.section("roll")),
        roll_climb=PidGains.from_config(control.section(roll_climb)),
        heading=PidGains.from_config(control.section("heading")), **turn)


def _limits(s: dict[str, Section], vehicle) -> dict:
    limits, energy, drop = s["limits"], s["energy"], s["drop_weight"]
    max_depth = limits.number("max_depth_m", positive=True)
    if max_depth > vehicle.max_depth_m:
        raise limits.error("max_depth_m", f"{max_depth} m is beyond the vehicle rating of "
                           f"{vehicle.max_depth_m} m ({vehicle.name})")
    timeouts = limits.section("actuator_timeout_s", required=False)
    timeouts.unknown_keys(set(ACTUATOR_TIMEOUT_DEFAULTS))
    tolerance = limits.section("actuator_tolerance", required=False)
    tolerance.unknown_keys(set(ACTUATOR_TIMEOUT_DEFAULTS))
    fitted = [k for k in ACTUATOR_TIMEOUT_DEFAULTS if k in vehicle.actuators]
    return dict(
        max_depth_m=max_depth,
        stall_s=limits.number("stall_s", positive=True), stall_m=limits.number("stall_m", positive=True),
        sensor_timeout_s=limits.number("sensor_timeout_s", positive=True),
        mission_timeout_s=limits.number("mission_timeout_s", positive=True),
        actuator_timeout_s={k: timeouts.number(k, ACTUATOR_TIMEOUT_DEFAULTS[k],
                                               positive=True) for k in fitted},
        actuator_tolerance={k: tolerance.number(k, 1.0, positive=True) for k in fitted},
        hotel_w=energy.number("hotel_w", 0.0, min=0.0),
        sleep_hotel_w=energy.number("sleep_hotel_w", 0.0, min=0.0),
        drop_weight_kg=drop.number("mass_kg", 0.0, min=0.0),
        drop_weight_after_s=drop.number("after_s", 300.0, positive=True))


def parse_mission(sec: Section, scenario: Scenario) -> MissionConfig:
    """Validate a `mission:` block against the vehicle it flies."""
    vehicle = scenario.vehicle
    s = _sections(sec)
    circle = s["watch_circle"]
    cfg = MissionConfig(
        cycles=int(sec.number("cycles", min=1)),
        circle_lat_deg=circle.number("lat_deg", min=-89.0, max=89.0),
        circle_lon_deg=circle.number("lon_deg", min=-180.0, max=360.0),
        circle_radius_m=circle.number("radius_m", positive=True),
        seabed_depth_m=sec.number("seabed_depth_m", positive=True),
        **_phases(s), **_guidance_and_control(s, vehicle), **_limits(s, vehicle),
        source=sec.source, raw=dict(sec.data))
    if cfg.seabed_depth_m > cfg.max_depth_m + vehicle.length_m:
        raise sec.error("seabed_depth_m", f"{cfg.seabed_depth_m} m: landing there passes "
                        f"limits.max_depth_m = {cfg.max_depth_m} m")
    if cfg.dive.pump_cc >= 0 or cfg.climb.pump_cc <= 0:
        raise s["states"].error("dive.pump_cc", "the dive volume must be < 0 and the ascend volume > 0")
    for name, gains in (("pitch", cfg.pitch), ("roll", cfg.roll), ("heading", cfg.heading)):
        if gains.rate_limit * scenario.dt_s <= gains.deadband:
            raise s["control"].section(name).error(
                "deadband", f"must be below rate_limit * dt_s ({gains.rate_limit * scenario.dt_s}) "
                "or the command never moves")
    return cfg


def load_mission(path: str | Path) -> Mission:
    """A mission file: the scenario part (vehicle, environment, initial...) and the `mission:` block."""
    data = load_yaml(path)
    root = Section(data, path)
    if not root.has("mission"):
        raise root.error("mission", "is missing (a mission file has a mission: block)")
    scenario = load_scenario(path)
    return Mission(scenario, parse_mission(root.section("mission"), scenario))


def is_mission_file(path: str | Path) -> bool:
    try:
        return "mission" in load_yaml(path)
    except ConfigError:
        return False


__all__ = ["Mission", "MissionConfig", "Leg", "load_mission", "parse_mission", "STATES", "is_mission_file"]
