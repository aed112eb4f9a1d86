"""Synthetic measured data for the hidden-effect tests and the bench: a scenario flown with hidden
effects and realistic sensor noise; only what a real glider measures is kept."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

from glider_control.config import load_mission
from glider_control.runner import MissionRunner
from glider_sim.config import Section, load_yaml
from glider_sim.engine.effects import REGISTRY
from glider_sim.engine.environment import Environment
from glider_sim.engine.scenario import ScenarioRunner, load_scenario
from glider_sim.engine.vehicle import Vehicle, parse_vehicle

# Realistic noise (Slocum-class): pressure 0.02 dbar rms with 0.01 dbar resolution (~2 cm); attitude
# 0.1 deg rms; compass 0.5 deg rms; GPS 5 m rms per axis, a fix every 10 s after 30 s acquisition.
SENSOR_NOISE = {"pressure": {"noise_std": 0.02, "quantum": 0.01},
                "imu": {"noise_std": math.radians(0.1)},
                "compass": {"noise_std": math.radians(0.5)},
                "gps": {"acquisition_s": 30.0, "period_s": 10.0, "noise_m": 5.0}}
TRUTH_ONLY = ("east_m", "north_m", "speed_mps")     # simulated truth a real glider does not measure


def readings(rows: list[dict]) -> list[dict]:
    """The rows without the simulated truth (TRUTH_ONLY): what a glider logs."""
    return [{k: v for k, v in row.items() if k not in TRUTH_ONLY} for row in rows]


def noisy_vehicle(vehicle: Vehicle, effects: dict, noise: bool = True) -> Vehicle:
    raw = copy.deepcopy(vehicle.raw)
    raw["effects"] = copy.deepcopy(effects)
    if noise:
        raw["sensors"] = copy.deepcopy(SENSOR_NOISE)
    return parse_vehicle(raw, vehicle.source)


def generate(scenario_path: str | Path, vehicle: Vehicle, effects: dict, seed: int = 0, noise: bool = True,
             internal_wave: tuple | None = None, keep_truth: bool = False) -> tuple[list[dict], dict]:
    """Rows of the measured-data table for `scenario_path` flown by `vehicle` with hidden `effects`.

    internal_wave=(amplitude_m, period_s): an effect outside the library, a sinusoidal internal-wave
    vertical current w = (2π a/T)·cos(2π t/T), uniform over the vehicle: with an irrotational current
    the water-relative motion is unchanged (Fossen 2011 §10.3), so it adds the water displacement
    a·sin(2π t/T) to the true depth, and the pressure sensor reads that."""
    sc = load_scenario(scenario_path, vehicle=noisy_vehicle(vehicle, effects, noise))
    sc.seed = seed
    runner = ScenarioRunner(sc).run()
    rows = runner.rows
    phase = np.random.default_rng(seed).uniform(0, 2 * math.pi)
    for row in rows:
        if not keep_truth:
            for k in TRUTH_ONLY:
                row.pop(k, None)
        if internal_wave is not None:
            a, period = internal_wave
            dz = a * math.sin(2 * math.pi * row["time_s"] / period + phase)
            row["depth_m"] += dz
            row["pressure_dbar"] += dz * sc.environment.density(max(row["depth_m"], 0.0)) * 9.81 / 1e4
    meta = {"vehicle": vehicle.name, "source": f"synthetic: {Path(scenario_path).name}, seed {seed}",
            "origin_lat_deg": sc.environment.origin_lat_deg, "origin_lon_deg": sc.environment.origin_lon_deg}
    return rows, meta


def generate_mission(mission_path: str | Path, effects: dict, seed: int = 0, cycles: int | None = None,
                     period_s: float = 10.0, current: bool = True, noise: bool = True,
                     keep_truth: bool = False) -> tuple[list[dict], dict]:
    """The measured-data table of a closed-loop mission (glider_control.runner.MissionRunner) flown with
    hidden `effects` on its vehicle and SENSOR_NOISE: the readings the controller received every period_s
    and at every GPS fix. The controller knows the mission's own vehicle, not the effects. `cycles`
    overrides the mission's; `current=False` removes the environment's current (a clean water column)."""
    mission = load_mission(mission_path)
    sc = mission.scenario
    truth = noisy_vehicle(sc.vehicle, effects, noise)
    sc.seed = seed
    if cycles is not None:
        mission.config.cycles = int(cycles)
    if not current:
        env = dict(load_yaml(mission_path).get("environment") or {})
        env.pop("current", None)
        env.setdefault("density", {"kind": "constant", "value_kgm3": sc.vehicle.reference_density})
        sc.environment = Environment.from_config(Section(env, mission_path, "environment"))
    runner = MissionRunner(mission, table_period_s=period_s, vehicle=truth).run()
    rows = runner.table if keep_truth else readings(runner.table)
    meta = {"vehicle": sc.vehicle.name, "source": f"synthetic: {Path(mission_path).name} (closed loop), "
            f"{mission.config.cycles} cycles, {period_s:g} s rows, seed {seed}",
            "origin_lat_deg": sc.environment.origin_lat_deg, "origin_lon_deg": sc.environment.origin_lon_deg}
    return rows, meta


# Detectability thresholds on the hidden-effect test mission (test/data/gap_yo_mission.yaml: Zhou's
# Slocum, 1.5 h of 0-120 m yos, 5 s rows, SENSOR_NOISE), declared with each effect in engine.effects.
# Above these the workflow names the effect, recovers its parameters within 20 % and closes >= 80 % of the
# gap (test_gap_hidden.py); magnitudes are drawn between 1x and 3x the threshold.
DETECTABLE = {name: spec.detectable for name, spec in REGISTRY.items()}
POSITIVE_ONLY = {name for name, spec in REGISTRY.items() if spec.positive}


def draw_hidden(name: str, rng: np.random.Generator, factor: float | None = None) -> dict:
    """A hidden effect `name` with a random magnitude between 1x and 3x its detectability threshold
    (or exactly `factor` x) and a random sign where both signs are physical."""
    (key, threshold), = DETECTABLE[name].items()
    f = rng.uniform(1.0, 3.0) if factor is None else factor
    sign = 1.0 if name in POSITIVE_ONLY else rng.choice([-1.0, 1.0])
    if name == "ocean_current":
        direction = rng.uniform(0, 2 * math.pi)
        speed = f * threshold
        return {name: {"east_mps": speed * math.sin(direction), "north_mps": speed * math.cos(direction)}}
    if name == "thermal_expansion":
        return {name: {"alpha_per_k": sign * f * threshold, "t_ref_c": float(rng.uniform(12.0, 18.0))}}
    return {name: {key: sign * f * threshold}}


def parameter_error(name: str, true: dict, fitted: dict) -> float:
    """Relative error of a fitted effect: the current as a vector, else its worst parameter."""
    if name == "ocean_current":
        return math.hypot(fitted["east_mps"] - true["east_mps"], fitted["north_mps"] - true["north_mps"]) / \
            math.hypot(true["east_mps"], true["north_mps"])
    return max(abs(fitted[k] / true[k] - 1.0) for k in true)
