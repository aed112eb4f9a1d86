"""One ensemble member: the mission flown on the engine with the controller in the loop, in the
forecast field plus its own current error, with flight parameters drawn from the posterior.

A member runs where Dask puts it: it gets only a small ForecastSetup (paths and numbers) and opens
the mission, vehicle and NetCDF files by path itself; what it returns is small (its surfacings, a
track decimated to `track_period_s`, its draws and its status).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from glider_control.config import Mission, load_mission
from glider_control.runner import MissionRunner
from glider_sim.config import ConfigError, Section, load_yaml
from glider_sim.engine.environment import Environment
from glider_sim.engine.vehicle import parse_vehicle
from glider_sim.forecast.posterior import draw_vehicle_raw, read_posterior
from glider_sim.ocean.error import CurrentErrorModel, std_from_dives
from glider_sim.ocean.field import OceanField, OceanSpec
from glider_sim.ocean.netcdf import OceanFieldError, parse_time
from glider_sim.ocean.parse import attach_ocean
from glider_sim.ocean.readers import Region

FORECAST_STREAM, TRUTH_STREAM = 0, 1


@dataclass(frozen=True)
class ForecastSetup:
    """Everything a member needs, as paths and numbers (small enough for every Dask task)."""

    mission_path: str
    start_lat: float
    start_lon: float
    hours: float
    ocean_path: str | None = None  # a YAML with an `ocean:` block (else the mission's own)
    vehicle_path: str | None = None  # a calibrated vehicle (vehicle_updated.yaml), else the mission's
    start_time: str | None = None  # ISO 8601 UTC; else the ocean block's, else the file's first time
    cycles: int | None = None  # override the mission's cycle count
    dive_currents: str | None = None  # CSV of the last dives' depth-averaged currents: the error size
    current_std_mps: float | None = None  # the error size, directly
    seed: int = 0
    track_period_s: float = 600.0
    truth_error_scale: float = 1.0  # the truth check's error relative to the model's


@dataclass
class Base:
    """What every member of one setup shares, loaded once per worker process."""

    mission: object
    env: Environment
    error: CurrentErrorModel | None
    vehicle_raw: dict
    vehicle_source: str
    posterior: dict
    start_time: np.datetime64
    circle_frame: Environment


def _abs(path: str | None) -> str | None:
    return None if path is None else str(Path(path).expanduser().resolve())


def setup_paths(setup: ForecastSetup) -> ForecastSetup:
    """The setup with absolute paths, as the workers need them."""
    return dataclasses.replace(
        setup,
        mission_path=_abs(setup.mission_path),
        ocean_path=_abs(setup.ocean_path),
        vehicle_path=_abs(setup.vehicle_path),
        dive_currents=_abs(setup.dive_currents),
    )


@functools.lru_cache(maxsize=4)
def load_base(setup: ForecastSetup) -> Base:
    """Mission, environment with its ocean fields, error model and posterior; ConfigError on bad input."""

    mission = load_mission(setup.mission_path)
    if setup.cycles is not None:
        if setup.cycles < 1:
            raise ConfigError("--cycles", "cycles", f"must be >= 1, got {setup.cycles}")
        mission.config.cycles = int(setup.cycles)
    env = copy.copy(mission.scenario.environment)
    if setup.ocean_path is not None:
        data = load_yaml(setup.ocean_path)
        root = Section(data, setup.ocean_path)
        root.unknown_keys({"ocean", "description"})
        attach_ocean(env, root.section("ocean"))
    elif env.field is None:  # no NetCDF: the mission's own profiles, perturbed
        env.field = OceanField(_bare_spec(mission.scenario.source, env), env)
    field = env.field
    if setup.start_time is not None:
        field.start_time = parse_time(setup.start_time, "--start-time", "start_time")
    field.check_window(setup.hours)
    error = field.spec.error
    if setup.dive_currents is not None or setup.current_std_mps is not None:
        std_n, std_e = (
            std_from_dives(setup.dive_currents)
            if setup.dive_currents is not None
            else (setup.current_std_mps, setup.current_std_mps)
        )
        error = CurrentErrorModel(
            std_n,
            std_e,
            error.length_m if error else 25e3,
            error.time_s if error else 12 * 3600.0,
            error.modes if error else 64,
        )
    vehicle_path = setup.vehicle_path or mission.scenario.vehicle.source
    raw = load_yaml(vehicle_path)
    posterior = read_posterior(vehicle_path) if setup.vehicle_path else {}
    clean = dict(raw)
    clean.pop("posterior", None)
    parse_vehicle(clean, vehicle_path)  # a bad vehicle fails here, not in every member
    cfg = mission.config
    circle = Environment.from_config(
        Section(
            {"origin_lat_deg": cfg.circle_lat_deg, "origin_lon_deg": cfg.circle_lon_deg},
            "<watch circle>",
            "frame",
        )
    )
    return Base(mission, env, error, clean, vehicle_path, posterior, field.start_time, circle)


def _bare_spec(source: str, env: Environment):

    return OceanSpec(
        None, None, None, Region(env.origin_lat_deg, env.origin_lon_deg, 1.0), None, 300.0, None, source
    )


def member_seed(setup: ForecastSetup, member: int, truth: bool) -> np.random.Generator:
    return np.random.default_rng([setup.seed, TRUTH_STREAM if truth else FORECAST_STREAM, member])


def build_member(setup: ForecastSetup, member: int, truth: bool = False):
    """(mission for this member, the simulated vehicle, drawn parameters)."""

    base = load_base(setup)
    rng = member_seed(setup, member, truth)
    raw, drawn = draw_vehicle_raw(base.vehicle_raw, base.posterior, rng)
    sim_vehicle = parse_vehicle(raw, base.vehicle_source)
    known_vehicle = parse_vehicle(base.vehicle_raw, base.vehicle_source)  # what the onboard software knows
    env = copy.copy(base.env)
    error = None
    if base.error is not None:
        model = base.error
        if truth and setup.truth_error_scale != 1.0:
            model = dataclasses.replace(
                model,
                std_north_mps=model.std_north_mps * setup.truth_error_scale,
                std_east_mps=model.std_east_mps * setup.truth_error_scale,
            )
        error = model.realise(rng)
    env.field = base.env.field.with_error(error, env)
    sc = base.mission.scenario
    north, east = env.to_local(setup.start_lat, setup.start_lon)
    initial = dict(sc.initial, north_m=north, east_m=east)
    scenario = dataclasses.replace(
        sc, vehicle=known_vehicle, environment=env, initial=initial, seed=int(rng.integers(0, 2**31 - 1))
    )
    mission = Mission(scenario, copy.deepcopy(base.mission.config))
    return mission, sim_vehicle, drawn


def member_result(member: int, truth: bool = False, **fields) -> dict:
    """One member's result record (what a task returns), with `fields` set."""
    return {"member": member, "truth": truth, "status": "ok", "end": "", "reason": "", "surfacings": [],
            "track": [], "params": {}, "sim_s": 0.0, "wall_s": 0.0, "refreshes": 0, **fields}


def run_member(setup: ForecastSetup, member: int, truth: bool = False) -> dict:
    """Fly one member; never raises for a failure of the run itself (it is reported in the result)."""

    start = time.perf_counter()
    out = member_result(member, truth)
    runner = None
    try:
        mission, sim_vehicle, drawn = build_member(setup, member, truth)
        out["params"] = drawn
        runner = MissionRunner(mission, output_period_s=setup.track_period_s, vehicle=sim_vehicle)
        runner.run(max_duration_s=setup.hours * 3600.0)
        ctl = runner.controller
        if ctl.reason:
            out.update(status="failed", end="EMERGENCY_ASCENT", reason=f"emergency ascent: {ctl.reason}")
        else:
            out["end"] = ctl.state if ctl.done else "time limit"
    except OceanFieldError as exc:
        out.update(status="failed", end="error", reason=f"ocean field: {exc}")
    except (FloatingPointError, ZeroDivisionError) as exc:  # the kernel blew up (e.g. capsized at lift-off)
        where = "" if " at t = " in str(exc) else f" at t = {runner.sim.t if runner else 0.0:.0f} s"
        out.update(status="failed", end="error", reason=f"diverged: {type(exc).__name__}: {exc}{where}")
    except ConfigError as exc:  # checked on the client first: a worker-only problem
        out.update(status="failed", end="error", reason=f"configuration on the worker: {exc}")
    except Exception as exc:  # report any other failure with its cause
        out.update(
            status="failed",
            end="error",
            reason=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(limit=4),
        )
    if runner is not None:
        _collect(out, runner, load_base(setup))
    out["wall_s"] = time.perf_counter() - start
    return out


def _collect(out: dict, runner, base: Base) -> None:
    sim, ctl = runner.sim, runner.controller
    out["sim_s"] = float(sim.t)
    out["refreshes"] = getattr(sim.field, "refreshes", 0)
    for s in ctl.surfacings:
        if s["cycle"] < 1:  # the launch fix is the start position
            continue
        lat, lon = base.circle_frame.to_latlon(s["north_m"], s["east_m"])
        when = base.start_time + np.timedelta64(int(round(s["t"] * 1e9)), "ns")
        out["surfacings"].append(
            {
                "k": int(s["cycle"]),
                "t_s": float(s["t"]),
                "time_utc": np.datetime_as_string(when, "s") + "Z",
                "lat": lat,
                "lon": lon,
                "north_m": float(s["north_m"]),
                "east_m": float(s["east_m"]),
                "distance_m": float(s["distance_m"]),
                "inside": bool(s["inside"]),
            }
        )
    cn, ce = sim.env.to_local(ctl.cfg.circle_lat_deg, ctl.cfg.circle_lon_deg)
    out["track"] = [
        [round(r["time_s"], 1), round(r["north_m"] - cn, 1), round(r["east_m"] - ce, 1)]
        for r in runner.rows
        if math.isfinite(r["north_m"])
    ]
