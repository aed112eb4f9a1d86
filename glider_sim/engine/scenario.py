"""Scenarios: a timed or event-triggered actuator schedule run on the engine, recorded as a table.

YAML:
  vehicle: tsukuyomi.yaml          # a path, or a file name under config/vehicles/
  environment: {...}               # glider_sim.engine.environment keys; density defaults to the vehicle's
                                   # reference density (the one at which it is ballasted neutral)
  initial: {depth_m, heading_deg, pitch_deg, speed_mps, actuators: {pump: cc, ...}}
  dt_s: 1.0                        # engine step
  output_period_s: 10.0            # table row interval
  duration_s: 86400                # hard stop
  cycles: 1                        # the steps list is run this many times
  steps:                           # each waits for its `when`, then applies `set`
    - {name: dive, when: {after_s: 0}, set: {pump: -1000, battery: 12}}
    - {name: brake, when: {depth_gt_m: 2677}, set: {battery: 0, pump: 0}}
  end: {after_s: 600}              # optional, once all cycles are done
Conditions: t_s, after_s (since the previous step), depth_gt_m, depth_lt_m, on_seabed_for_s, at_surface_for_s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from glider_sim.config import ConfigError, Section, load_yaml
from glider_sim.engine.actuators import ACTUATOR_COLUMNS, ACTUATOR_TYPES
from glider_sim.engine.environment import Environment
from glider_sim.engine.simulator import REST_STRIDE_S, Simulator
from glider_sim.engine.vehicle import Vehicle, config_path, load_vehicle

CONDITIONS = ("t_s", "after_s", "depth_gt_m", "depth_lt_m", "on_seabed_for_s", "at_surface_for_s")


@dataclass
class Step:
    name: str
    when: dict[str, float]
    set: dict[str, float]


@dataclass
class Scenario:
    vehicle: Vehicle
    environment: Environment
    initial: dict
    steps: list[Step]
    cycles: int = 1
    dt_s: float = 1.0
    output_period_s: float = 10.0
    duration_s: float = 86400.0
    end: dict[str, float] = field(default_factory=dict)
    seed: int = 0
    source: str = ""


def _condition(sec: Section) -> dict[str, float]:
    sec.unknown_keys(set(CONDITIONS))
    if not sec.data:
        raise ConfigError(sec.source, sec.path, "needs one of " + ", ".join(CONDITIONS))
    return {k: sec.number(k, min=0.0) for k in sec.data}


def load_scenario(path: str | Path, vehicle: Vehicle | None = None) -> Scenario:
    data = load_yaml(path)
    root = Section(data, path)
    root.unknown_keys({"vehicle", "environment", "initial", "dt_s", "output_period_s", "duration_s",
                       "cycles", "steps", "end", "seed", "description", "mission", "mission_file"})
    if vehicle is None:
        name = root.string("vehicle")
        candidate = Path(path).parent / name
        shipped = f"vehicles/{Path(name).name}"
        vehicle = load_vehicle(candidate if candidate.exists() else config_path(shipped))
    env_data = dict(data.get("environment") or {})
    env_data.setdefault("density", {"kind": "constant", "value_kgm3": vehicle.reference_density})
    env = Environment.from_config(Section(env_data, path, "environment"))
    init = root.section("initial", required=False)
    init.unknown_keys({"north_m", "east_m", "depth_m", "heading_deg", "pitch_deg", "roll_deg", "speed_mps",
                       "actuators"})
    initial = {k: init.number(k) for k in init.data if k != "actuators"}
    acts = init.section("actuators", required=False)
    initial["actuators"] = {k: acts.number(k) for k in acts.data}
    raw_steps = data.get("steps", [])
    # a Slocum mission file (mission_node's mission_file) flies the vehicle instead of a schedule
    if not isinstance(raw_steps, list) or not (raw_steps or root.has("mission") or root.has("mission_file")):
        raise root.error("steps", "must be a non-empty list (or give a mission: block, see glider_control, "
                                  "or a Slocum mission_file:)")
    steps = []
    for i, item in enumerate(raw_steps):
        sec = Section(item, path, f"steps[{i}]")
        sec.unknown_keys({"name", "when", "set"})
        settings = sec.section("set")
        for key in settings.data:
            if key not in ACTUATOR_TYPES:
                raise settings.error(str(key), f"is not an actuator ({', '.join(ACTUATOR_TYPES)})")
            if key not in vehicle.actuators:
                raise settings.error(str(key), f"vehicle {vehicle.name} has no {key} "
                                               f"(it has {', '.join(vehicle.actuators)})")
        steps.append(Step(sec.string("name", f"step{i}"), _condition(sec.section("when")),
                          {k: settings.number(k) for k in settings.data}))
    end = _condition(root.section("end")) if root.has("end") else {}
    return Scenario(vehicle, env, initial, steps, cycles=int(root.number("cycles", 1, min=1)),
                    dt_s=root.number("dt_s", 1.0, positive=True),
                    output_period_s=root.number("output_period_s", 10.0, positive=True),
                    duration_s=root.number("duration_s", 86400.0, positive=True), end=end,
                    seed=int(root.number("seed", 0)), source=str(path))


class Schedule:
    """The scenario's step logic, independent of how the vehicle is run (engine or ROS graph).

    Feed it the vehicle's situation after every step with `update`; it returns the steps that fire.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.queue = [step for _ in range(scenario.cycles) for step in scenario.steps]
        self.index = 0
        self.last_fire = 0.0
        self.seabed_since: float | None = None
        self.surface_since: float | None = None
        self.finished = False

    def _held(self, since: float | None, t: float) -> float:
        return -1.0 if since is None else t - since

    def _met(self, when: dict[str, float], t: float, depth: float) -> bool:
        checks = {"t_s": lambda v: t >= v - 1e-9,
                  "after_s": lambda v: t - self.last_fire >= v - 1e-9,
                  "depth_gt_m": lambda v: depth >= v,
                  "depth_lt_m": lambda v: depth <= v,
                  "on_seabed_for_s": lambda v: self._held(self.seabed_since, t) >= v - 1e-9,
                  "at_surface_for_s": lambda v: self._held(self.surface_since, t) >= v - 1e-9}
        return all(checks[k](v) for k, v in when.items())

    @property
    def waiting_for(self) -> dict[str, float]:
        return self.queue[self.index].when if self.index < len(self.queue) else self.scenario.end

    def update(self, t: float, depth: float, on_seabed: bool, antenna_out: bool) -> list[Step]:
        """Advance the hold timers and return the steps whose conditions are met now."""
        self.seabed_since = (self.seabed_since if self.seabed_since is not None else t) if on_seabed else None
        self.surface_since = ((self.surface_since if self.surface_since is not None else t)
                              if antenna_out else None)
        fired = []
        while not self.finished and self._met(self.waiting_for, t, depth):
            if self.index == len(self.queue):
                self.finished = True                    # the end condition is met
                break
            fired.append(self.queue[self.index])
            self.index += 1
            self.last_fire = t
            if self.index == len(self.queue) and not self.scenario.end:
                self.finished = True
        if t >= self.scenario.duration_s - 1e-9:
            self.finished = True
        return fired

    def stride(self, t: float, resting_idle: bool, dt: float) -> float:
        """Step length: long strides on the seabed with idle actuators, never past a timed condition."""
        if not resting_idle:
            return dt
        stride = REST_STRIDE_S
        for key, value in self.waiting_for.items():
            if key == "t_s":
                stride = min(stride, value - t)
            elif key == "after_s":
                stride = min(stride, self.last_fire + value - t)
            elif key == "on_seabed_for_s" and self.seabed_since is not None:
                stride = min(stride, self.seabed_since + value - t)
        return max(stride, dt)


def antenna_out(sim: Simulator) -> bool:
    """GPS/Iridium antenna tip above the water."""
    return sim.x[2] < sim.vehicle.length_m and sim.state().antenna_depth_m < 0.0


class ScenarioRunner:
    """Runs a scenario on the engine and keeps the measured-data table rows and the event log."""

    def __init__(self, scenario: Scenario, record: bool = True):
        if not scenario.steps:
            raise ConfigError(scenario.source, "mission", "a mission file has no actuator schedule (steps:) "
                              "to run: fly it with the mission controller, `glider-sim mission --config "
                              f"{scenario.source} [--table FILE.csv]`")
        self.scenario = scenario
        self.sim = Simulator(scenario.vehicle, scenario.environment, seed=scenario.seed)
        init = dict(scenario.initial)
        self.sim.reset(actuators=init.pop("actuators", {}), **init)
        self.schedule = Schedule(scenario)
        self.record = record
        self.rows: list[dict] = []
        self.events: list[tuple[float, str, float]] = []    # (time, step name, depth)

    def _fire(self) -> None:
        sim = self.sim
        for step in self.schedule.update(sim.t, float(sim.x[2]), sim.on_seabed, antenna_out(sim)):
            for name, value in step.set.items():
                sim.command(name, value)
            self.events.append((sim.t, step.name, float(sim.x[2])))

    def run(self) -> "ScenarioRunner":
        sc, sim, schedule = self.scenario, self.sim, self.schedule
        next_row = 0.0
        self._fire()
        while not schedule.finished:
            if self.record and sim.t >= next_row - 1e-9:
                self.rows.append(self.row())
                next_row = sim.t + sc.output_period_s
            stride = schedule.stride(sim.t, sim.on_seabed and sim.actuators_idle, sc.dt_s)
            sim.step(min(stride, sc.duration_s - sim.t))
            self._fire()
        if self.record:
            self.rows.append(self.row())
        return self

    def row(self) -> dict:
        return measured_row(self.sim, self.sim.sample_sensors())


def measured_row(sim: Simulator, reading: dict) -> dict:
    """One row of the measured-data table (glider_sim.gap.measured) from the sensor `reading` taken now: the
    sensors as read, the actuators as reported, the water properties here, and the simulated truth
    east_m, north_m and speed_mps; GPS columns only on a fix."""
    st = sim.state()
    depth = max(st.depth_m, 0.0)
    row = {"time_s": sim.t, "depth_m": reading["depth_m"], "pressure_dbar": reading["pressure_dbar"],
           "pitch_deg": math.degrees(reading["pitch_rad"]), "roll_deg": math.degrees(reading["roll_rad"]),
           "heading_deg": math.degrees(reading["heading_rad"]), "east_m": st.east_m, "north_m": st.north_m,
           "density_kgm3": sim.env.density(depth), "temperature_c": sim.env.temperature(depth),
           "salinity_psu": sim.env.salinity(depth), "speed_mps": st.speed_through_water_mps,
           "altitude_m": reading["altitude_m"]}
    for name, position in sim.actuator_positions().items():
        row[ACTUATOR_COLUMNS[name]] = position
    if reading["gps"] is not None:
        row["lat_deg"], row["lon_deg"] = reading["gps"]["lat_deg"], reading["gps"]["lon_deg"]
    return row
