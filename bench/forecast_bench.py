"""Forecast figures for `make bench` (also runnable alone: `python bench/forecast_bench.py`).

- forecast_members_per_s for 1 and 2 LocalCluster workers: members of the default mission (3 cycles,
  24 h) in the shipped sample field, after a warm-up task per worker (numba cache, imports, files);
- forecast_100x24h_s: 100 such members on 2 workers, submit to last result (its rate is the 2-worker
  figure);
- the environment-sampling cost: one OceanField re-sample (RegularGridInterpolator + depth tables) in
  microseconds, against the engine's real-time factor with and without the field, for the 24 h
  scenario (engine only) and the default mission (controller in the loop), same run;
- the error of holding the sampled profile for refresh_s: first-surfacing position against a 60 s refresh.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from glider_sim.config import Section, load_yaml  # noqa: E402
from glider_sim.forecast.member import ForecastSetup, load_base, run_member, setup_paths  # noqa: E402
from glider_sim.ocean.parse import attach_ocean  # noqa: E402

OCEAN = ROOT / "config/ocean/izu_sample.yaml"
MISSION = ROOT / "config/missions/virtual_mooring.yaml"
SETUP = ForecastSetup(str(MISSION), 34.0, 139.5, 24.0, ocean_path=str(OCEAN), cycles=3, seed=0)


def members_per_s(workers: int, members: int) -> tuple[float, float, int]:
    """(members/s, wall s, failed) on a LocalCluster of `workers` after one warm-up task per worker."""
    from glider_sim.forecast.ensemble import dask_client, run_ensemble

    warm = dataclasses.replace(SETUP, hours=0.2)
    with dask_client(workers=workers) as client:
        run_ensemble(warm, workers, client, progress=False, first_member=10_000)
        start = time.perf_counter()
        results = run_ensemble(SETUP, members, client, progress=False)
        wall = time.perf_counter() - start
    return members / wall, wall, sum(r["status"] != "ok" for r in results)


def sampling_cost(n: int = 2000) -> float:
    """Microseconds per OceanField.fill_profile at random points and times of the sample."""
    from glider_sim.engine.simulator import kernel_profile

    base = load_base(setup_paths(SETUP))
    field = base.env.field
    prof, dz = kernel_profile(base.env, 3800.0)
    static = prof.copy()
    rng = np.random.default_rng(0)
    pts = rng.uniform([-10e3, -10e3, 0.0], [10e3, 10e3, 48 * 3600.0], size=(n, 3))
    start = time.perf_counter()
    for north, east, t in pts:
        field.fill_profile(prof, static, dz, north, east, t)
    return (time.perf_counter() - start) / n * 1e6


def engine_rtf(with_field: bool, mission: bool, repeats: int = 2) -> float:
    """Real-time factor of the 24 h scenario (engine only) or the default mission (controller in the
    loop), in the mission's uniform current or in the sample field; best of `repeats`."""
    import copy

    from glider_control.config import load_mission
    from glider_control.runner import MissionRunner
    from glider_sim.engine.scenario import ScenarioRunner, load_scenario
    from glider_sim.engine.vehicle import config_path

    if mission:
        m = load_mission(MISSION)
        sc = m.scenario
    else:
        sc = load_scenario(config_path("scenarios/virtual_mooring_24h.yaml"))
    if with_field:
        env = copy.copy(sc.environment)
        attach_ocean(env, Section(load_yaml(OCEAN)["ocean"], OCEAN, "ocean"))
        sc = dataclasses.replace(sc, environment=env)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        if mission:
            runner = MissionRunner(dataclasses.replace(m, scenario=sc)).run()
        else:
            runner = ScenarioRunner(sc).run()
        best = min(best, time.perf_counter() - start)
    return runner.sim.t / best


def refresh_error_m(refresh_s: float, reference: dict) -> float:
    """First-surfacing displacement of member 0 with the profile held for refresh_s, against 60 s."""
    out = run_member(_with_refresh(refresh_s), 0)
    a, b = out["surfacings"][0], reference["surfacings"][0]
    return math.hypot(a["north_m"] - b["north_m"], a["east_m"] - b["east_m"])


def _with_refresh(refresh_s: float) -> ForecastSetup:
    path = ROOT / f"bench/.ocean_refresh_{int(refresh_s)}.yaml"
    data = load_yaml(OCEAN)
    data["ocean"]["refresh_s"] = refresh_s
    for key in ("currents", "bathymetry"):
        data["ocean"][key]["file"] = str(OCEAN.parent / data["ocean"][key]["file"])
    import yaml

    path.write_text(yaml.safe_dump(data))
    return setup_paths(dataclasses.replace(SETUP, ocean_path=str(path), hours=10.0))


def measure_forecast(
    members_1: int = 8,
    members_2: int = 100,
    parts: tuple = ("sampling", "engine", "hold", "refresh", "ensemble"),
) -> dict:
    out = {}
    if "sampling" not in parts:
        return _rest(out, members_1, members_2, parts)
    us = sampling_cost()
    out["ocean_sample_us"] = round(us, 1)
    out["ocean_refresh_s"] = load_yaml(OCEAN)["ocean"]["refresh_s"]
    out["ocean_sampling_rtf"] = round(out["ocean_refresh_s"] / (us * 1e-6))  # sim s per wall s of sampling
    return _rest(out, members_1, members_2, parts)


def _rest(out: dict, members_1: int, members_2: int, parts: tuple) -> dict:
    if "engine" not in parts:
        return _refresh(out, members_1, members_2, parts)
    for key, mission in (("scenario_24h", False), ("mission", True)):
        engine_rtf(False, mission, repeats=1)  # warm-up (numba cache)
        uniform, field = engine_rtf(False, mission), engine_rtf(True, mission)
        out[f"engine_rtf_{key}_uniform_current"] = round(uniform)
        out[f"engine_rtf_{key}_in_field"] = round(field)
        out[f"ocean_field_overhead_fraction_{key}"] = round(1.0 - field / uniform, 3)
    return _refresh(out, members_1, members_2, parts)


def hold_error_mps(refresh_values: tuple) -> dict:
    """RMS and max difference, along a 10 h track of the default mission in the sample field, between the
    current at the vehicle (its depth, position and time) and the current of the profile sampled at the
    last refresh (position and time then): the interpolation error of holding the profile."""
    import copy

    from glider_control.config import load_mission
    from glider_control.runner import MissionRunner

    m = load_mission(MISSION)
    env = copy.copy(m.scenario.environment)
    attach_ocean(env, Section(load_yaml(OCEAN)["ocean"], OCEAN, "ocean"))
    runner = MissionRunner(
        dataclasses.replace(m, scenario=dataclasses.replace(m.scenario, environment=env)),
        output_period_s=10.0,
    )
    runner.run(max_duration_s=10 * 3600.0)
    rows = [(r["time_s"], max(r["depth_m"], 0.0), r["north_m"], r["east_m"]) for r in runner.rows]
    field = env.field

    def current(t, z, n, e):
        levels, north, east = field.currents.sample(field.time_at(t), *env.to_latlon(n, e))
        return np.array([np.interp(z, levels, north), np.interp(z, levels, east)])

    out = {}
    for refresh in refresh_values:
        diffs, last = [], None
        for t, z, n, e in rows:
            if last is None or t >= last[0] + refresh - 1e-9:
                last = (t, n, e)
            diffs.append(np.hypot(*(current(t, z, n, e) - current(last[0], z, last[1], last[2]))))
        d = np.array(diffs)
        out[f"ocean_hold_error_{int(refresh)}s_rms_mps"] = float(f"{np.sqrt(np.mean(d**2)):.2g}")
        out[f"ocean_hold_error_{int(refresh)}s_max_mps"] = float(f"{d.max():.2g}")
    return out


def _refresh(out: dict, members_1: int, members_2: int, parts: tuple) -> dict:
    if "hold" in parts:
        out.update(hold_error_mps((60.0, 300.0, 900.0)))
    if "refresh" not in parts:
        return _ensemble(out, members_1, members_2, parts)
    reference = run_member(_with_refresh(60.0), 0)
    for refresh in (300.0, 900.0):
        out[f"ocean_refresh_{int(refresh)}s_first_surfacing_error_m"] = round(
            refresh_error_m(refresh, reference), 1
        )
    for p in ROOT.glob("bench/.ocean_refresh_*.yaml"):
        p.unlink()
    return _ensemble(out, members_1, members_2, parts)


def _ensemble(out: dict, members_1: int, members_2: int, parts: tuple) -> dict:
    if "ensemble" not in parts:
        return out
    rate1, wall1, failed1 = members_per_s(1, members_1)
    out["forecast_members_per_s_1_worker"] = round(rate1, 4)
    rate2, wall2, failed2 = members_per_s(2, members_2)
    out["forecast_members_per_s_2_workers"] = round(rate2, 4)
    out["forecast_scaling_2_vs_1_worker"] = round(rate2 / rate1, 2)
    out[f"forecast_{members_2}x24h_s"] = round(wall2, 1)
    out["forecast_failed_members"] = {
        f"1_worker_of_{members_1}": failed1,
        f"2_workers_of_{members_2}": failed2,
    }
    out["forecast_bench_setup"] = "default mission, 3 cycles, 24 h per member, config/ocean/izu_sample.yaml"
    return out


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--members-1", type=int, default=8, help="members timed on 1 worker")
    ap.add_argument("--members-2", type=int, default=100, help="members timed on 2 workers (100 x 24 h)")
    ap.add_argument("--parts", default="sampling,engine,hold,refresh,ensemble")
    a = ap.parse_args()
    print(json.dumps(measure_forecast(a.members_1, a.members_2, tuple(a.parts.split(","))), indent=2))
