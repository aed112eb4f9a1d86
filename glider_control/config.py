"""Mission configuration: the `mission:` block of a mission YAML (config/missions/*.yaml).

A mission file is a scenario file (vehicle, environment, initial, dt_s, duration_s, seed; see
glider_sim.scenario) whose `steps:` list is replaced by a `mission:` block. Every field is checked
and a bad one is refused with the file and the dotted field name.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from glider_sim.config import ConfigError, Section, load_yaml
from glider_sim.scenario import Scenario, load_scenario

from .pid import PidGains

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


def parse_mission(sec: Section, scenario: Scenario) -> MissionConfig:
    """Validate a `mission:` block against the vehicle it flies."""
    vehicle = scenario.vehicle
    sec.unknown_keys({"cycles", "watch_circle", "seabed_depth_m", "states", "guidance", "control",
                      "limits", "energy", "drop_weight"})
    circle = sec.section("watch_circle")
    circle.unknown_keys({"lat_deg", "lon_deg", "radius_m"})
    states = sec.section("states")
    for key in states.data:
        if key not in STATES:
            raise states.error(str(key), f"is not a mission state (known: {', '.join(STATES)})")
    surface, brake, sleep = (states.section(k) for k in ("surface", "brake", "sleep"))
    surface.unknown_keys({"depth_m", "transmit_s", "gps_timeout_s", "pump_cc", "battery_mm"})
    brake.unknown_keys({"pump_cc", "battery_mm", "pump_rate_cc_per_min", "trim_rate_ratio", "altitude_m",
                        "touchdown_altitude_m"})
    sleep.unknown_keys({"duration_s", "pump_cc"})
    guidance = sec.section("guidance")
    guidance.unknown_keys({"gps_correction", "current_gain", "capture_radius_m", "course_deg"})
    control = sec.section("control")
    control.unknown_keys({"start_depth_m", "roll_actuator", "pitch", "roll", "roll_climb", "heading",
                          "turn_sign_dive", "turn_sign_climb"})
    limits = sec.section("limits")
    limits.unknown_keys({"max_depth_m", "stall_s", "stall_m", "sensor_timeout_s", "mission_timeout_s",
                         "actuator_timeout_s", "actuator_tolerance"})
    energy = sec.section("energy", required=False)
    energy.unknown_keys({"hotel_w", "sleep_hotel_w"})
    drop = sec.section("drop_weight", required=False)
    drop.unknown_keys({"mass_kg", "after_s"})
    fitted = set(vehicle.actuators)
    roll_actuator = control.string("roll_actuator", choices=("roll_mass", "wingtip"))
    if roll_actuator not in fitted:
        raise control.error("roll_actuator", f"'{roll_actuator}' is not fitted to vehicle {vehicle.name}")
    max_depth = limits.number("max_depth_m", positive=True)
    if max_depth > vehicle.max_depth_m:
        raise limits.error("max_depth_m", f"{max_depth} m is beyond the vehicle rating of {vehicle.max_depth_m} m "
                           f"({vehicle.name})")
    seabed = sec.number("seabed_depth_m", positive=True)
    timeouts = limits.section("actuator_timeout_s", required=False)
    timeouts.unknown_keys(set(ACTUATOR_TIMEOUT_DEFAULTS))
    tolerance = limits.section("actuator_tolerance", required=False)
    tolerance.unknown_keys(set(ACTUATOR_TIMEOUT_DEFAULTS))
    turn = {k: control.number(k) for k in ("turn_sign_dive", "turn_sign_climb")}
    for key, value in turn.items():
        if value not in (-1.0, 1.0):
            raise control.error(key, f"must be +1 or -1, got {value}")
    cfg = MissionConfig(
        cycles=int(sec.number("cycles", min=1)),
        circle_lat_deg=circle.number("lat_deg", min=-89.0, max=89.0),
        circle_lon_deg=circle.number("lon_deg", min=-180.0, max=360.0),
        circle_radius_m=circle.number("radius_m", positive=True),
        seabed_depth_m=seabed,
        surface_depth_m=surface.number("depth_m", 2.0, positive=True),
        transmit_s=surface.number("transmit_s", min=0.0),
        gps_timeout_s=surface.number("gps_timeout_s", 1800.0, positive=True),
        surface_pump_cc=surface.number("pump_cc"), surface_battery_mm=surface.number("battery_mm"),
        dive=_leg(states.section("dive")), climb=_leg(states.section("ascend")),
        brake_pump_cc=brake.number("pump_cc"), brake_battery_mm=brake.number("battery_mm"),
        brake_pump_rate_cc_min=brake.number("pump_rate_cc_per_min", positive=True),
        brake_trim_rate_ratio=brake.number("trim_rate_ratio", positive=True, max=1.0),
        brake_altitude_m=brake.number("altitude_m", 0.0, min=0.0),
        touchdown_altitude_m=brake.number("touchdown_altitude_m", 1.0, positive=True),
        sleep_s=sleep.number("duration_s", min=0.0), sleep_pump_cc=sleep.number("pump_cc"),
        gps_correction=guidance.boolean("gps_correction", True),
        current_gain=guidance.number("current_gain", 1.0, min=0.0, max=1.0),
        capture_radius_m=guidance.number("capture_radius_m", 0.0, min=0.0),
        course_deg=guidance.number("course_deg", math.nan) if guidance.has("course_deg") else math.nan,
        control_depth_m=control.number("start_depth_m", 10.0, min=0.0),
        roll_actuator=roll_actuator,
        pitch=PidGains.from_config(control.section("pitch")),
        roll=PidGains.from_config(control.section("roll")),
        roll_climb=PidGains.from_config(control.section("roll_climb") if control.has("roll_climb")
                                        else control.section("roll")),
        heading=PidGains.from_config(control.section("heading")),
        turn_sign_dive=turn["turn_sign_dive"], turn_sign_climb=turn["turn_sign_climb"],
        max_depth_m=max_depth,
        stall_s=limits.number("stall_s", positive=True), stall_m=limits.number("stall_m", positive=True),
        sensor_timeout_s=limits.number("sensor_timeout_s", positive=True),
        mission_timeout_s=limits.number("mission_timeout_s", positive=True),
        actuator_timeout_s={k: timeouts.number(k, v, positive=True) for k, v in ACTUATOR_TIMEOUT_DEFAULTS.items()
                            if k in fitted},
        actuator_tolerance={k: tolerance.number(k, 1.0, positive=True) for k in ACTUATOR_TIMEOUT_DEFAULTS
                            if k in fitted},
        hotel_w=energy.number("hotel_w", 0.0, min=0.0), sleep_hotel_w=energy.number("sleep_hotel_w", 0.0, min=0.0),
        drop_weight_kg=drop.number("mass_kg", 0.0, min=0.0), drop_weight_after_s=drop.number("after_s", 300.0, positive=True),
        source=sec.source, raw=dict(sec.data))
    if cfg.seabed_depth_m > cfg.max_depth_m + vehicle.length_m:
        raise sec.error("seabed_depth_m", f"{seabed} m: landing there passes limits.max_depth_m = {max_depth} m")
    if cfg.dive.pump_cc >= 0 or cfg.climb.pump_cc <= 0:
        raise states.error("dive.pump_cc", "the dive volume must be < 0 and the ascend volume > 0")
    for name, gains in (("pitch", cfg.pitch), ("roll", cfg.roll), ("heading", cfg.heading)):
        if gains.rate_limit * scenario.dt_s <= gains.deadband:
            raise control.section(name).error("deadband", f"must be below rate_limit * dt_s "
                                              f"({gains.rate_limit * scenario.dt_s}) or the command never moves")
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
