"""Scenarios: a timed or event-triggered actuator schedule run on the engine, recorded as a table.

YAML:
  vehicle: tsukuyomi.yaml          # a path, or a file name under config/vehicles/
  environment: {...}               # glider_sim.environment keys; density defaults to the vehicle's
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

from .config import ConfigError, Section, load_yaml
from .environment import Environment
from .simulator import REST_STRIDE_S, Simulator
from .vehicle import Vehicle, config_path, load_vehicle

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
                       "cycles", "steps", "end", "seed", "description"})
    if vehicle is None:
        name = root.string("vehicle")
        candidate = Path(path).parent / name
        vehicle = load_vehicle(candidate if candidate.exists() else config_path(f"vehicles/{Path(name).name}"))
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
    if not isinstance(raw_steps, list) or not raw_steps:
        raise root.error("steps", "must be a non-empty list")
    steps = []
    for i, item in enumerate(raw_steps):
        sec = Section(item, path, f"steps[{i}]")
        sec.unknown_keys({"name", "when", "set"})
        settings = sec.section("set")
        for key in settings.data:
            if key not in ("pump", "battery", "roll_mass", "wingtip"):
                raise settings.error(str(key), "is not an actuator (pump, battery, roll_mass, wingtip)")
        steps.append(Step(sec.string("name", f"step{i}"), _condition(sec.section("when")),
                          {k: settings.number(k) for k in settings.data}))
    end = _condition(root.section("end")) if root.has("end") else {}
    return Scenario(vehicle, env, initial, steps, cycles=int(root.number("cycles", 1, min=1)),
                    dt_s=root.number("dt_s", 1.0, positive=True),
                    output_period_s=root.number("output_period_s", 10.0, positive=True),
                    duration_s=root.number("duration_s", 86400.0, positive=True), end=end,
                    seed=int(root.number("seed", 0)), source=str(path))


class ScenarioRunner:
    """Runs a scenario on the engine and keeps the measured-data table rows and the event log."""

    def __init__(self, scenario: Scenario, record: bool = True):
        self.scenario = scenario
        self.sim = Simulator(scenario.vehicle, scenario.environment, seed=scenario.seed)
        init = dict(scenario.initial)
        self.sim.reset(actuators=init.pop("actuators", {}), **init)
        self.record = record
        self.rows: list[dict] = []
        self.events: list[tuple[float, str, float]] = []    # (time, step name, depth)
        self._last_fire = 0.0
        self._seabed_since: float | None = None
        self._surface_since: float | None = None
        self._next_row = 0.0

    def _held(self, since: float | None) -> float:
        return -1.0 if since is None else self.sim.t - since

    def _met(self, when: dict[str, float]) -> bool:
        sim, depth = self.sim, self.sim.x[2]
        checks = {"t_s": lambda v: sim.t >= v - 1e-9,
                  "after_s": lambda v: sim.t - self._last_fire >= v - 1e-9,
                  "depth_gt_m": lambda v: depth >= v,
                  "depth_lt_m": lambda v: depth <= v,
                  "on_seabed_for_s": lambda v: self._held(self._seabed_since) >= v - 1e-9,
                  "at_surface_for_s": lambda v: self._held(self._surface_since) >= v - 1e-9}
        return all(checks[k](v) for k, v in when.items())

    def _stride(self, when: dict[str, float]) -> float:
        """Step length: long strides on the seabed with idle actuators, never past a timed condition."""
        sim = self.sim
        if not (sim.on_seabed and sim.actuators_idle):
            return self.scenario.dt_s
        stride = REST_STRIDE_S
        for key, value in when.items():
            if key == "t_s":
                stride = min(stride, value - sim.t)
            elif key == "after_s":
                stride = min(stride, self._last_fire + value - sim.t)
            elif key == "on_seabed_for_s" and self._seabed_since is not None:
                stride = min(stride, self._seabed_since + value - sim.t)
        return max(stride, self.scenario.dt_s)

    def _advance(self, stride: float) -> None:
        sim = self.sim
        sim.step(stride)
        if sim.on_seabed:
            self._seabed_since = sim.t if self._seabed_since is None else self._seabed_since
        else:
            self._seabed_since = None
        if self.record and sim.t >= self._next_row - 1e-9:
            self.rows.append(self.row())
            self._next_row = sim.t + self.scenario.output_period_s
        antenna_out = sim.x[2] < sim.vehicle.length_m and sim.state().antenna_depth_m < 0.0
        if antenna_out:
            self._surface_since = sim.t if self._surface_since is None else self._surface_since
        else:
            self._surface_since = None

    def run(self) -> "ScenarioRunner":
        sc, sim = self.scenario, self.sim
        if self.record:
            self.rows.append(self.row())
            self._next_row = sc.output_period_s
        queue = [step for _ in range(sc.cycles) for step in sc.steps]
        for step in queue + [None]:
            when = step.when if step else sc.end
            if step is None and not when:
                break
            while not self._met(when):
                if sim.t >= sc.duration_s - 1e-9:
                    return self
                self._advance(min(self._stride(when), sc.duration_s - sim.t))
            self._last_fire = sim.t
            if step is not None:
                for name, value in step.set.items():
                    sim.command(name, value)
                self.events.append((sim.t, step.name, float(sim.x[2])))
        return self

    def row(self) -> dict:
        sim = self.sim
        reading = sim.sample_sensors()
        st = sim.state()
        pos = sim.actuator_positions()
        depth = max(st.depth_m, 0.0)
        row = {"time_s": sim.t, "depth_m": reading["depth_m"], "pressure_dbar": reading["pressure_dbar"],
               "pitch_deg": math.degrees(reading["pitch_rad"]), "roll_deg": math.degrees(reading["roll_rad"]),
               "heading_deg": math.degrees(reading["heading_rad"]), "pump_cc": pos.get("pump"),
               "battery_mm": pos.get("battery"), "wingtip_deg": pos.get("wingtip"),
               "roll_mass_mm": pos.get("roll_mass"), "east_m": st.east_m, "north_m": st.north_m,
               "density_kgm3": sim.env.density(depth), "temperature_c": sim.env.temperature(depth),
               "salinity_psu": sim.env.salinity(depth), "speed_mps": st.speed_through_water_mps,
               "altitude_m": reading["altitude_m"]}
        if reading["gps"] is not None:
            row["lat_deg"], row["lon_deg"] = reading["gps"]["lat_deg"], reading["gps"]["lon_deg"]
        return row
