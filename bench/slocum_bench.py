"""Speed of a Slocum mission file flown on the engine: the real-time factor of comet's nsb3.mi (12 h of
yos in 42 m of water, 4 s control cycle, the dbd-named table recorded), best of 3, beside the engine
alone on the same vehicle and steps (a depth-switched yo, no layered control) measured in the same run.
Each is given on wall time and on the process's CPU time (`_cpu`): the machine is shared, and the CPU
time is what the run itself costs. Goal: slocum_mission_rtf >= 20,000. With --forecast also the wall
time of a 50-member 12 h forecast.

    .venv/bin/python bench/slocum_bench.py [--data DIR/comet2019] [--forecast]
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from gap_bench import _shared

from glider_control.slocum.reader import read_mission
from glider_control.slocum.run import SlocumRun, Start, environment
from glider_sim.engine.simulator import Simulator
from glider_sim.engine.vehicle import config_path, load_vehicle

START = Start(t0=1566395646.0, lat=54.3161, lon=7.4098, current=(-0.11, 0.16), water_v=(-0.11, 0.16),
              water_depth_m=42.0)


def slocum_mission_rtf(data: str | None = None, hours: float = 12.0,
                       repeats: int = 3) -> dict:
    data = data or str(_shared() / "data" / "slocum" / "comet2019")
    mission = read_mission(Path(data) / "nsb3" / "missions" / "nsb3.mi")
    vehicle = load_vehicle(config_path("vehicles/slocum_g2_shallow.yaml"))
    SlocumRun(mission, vehicle, START).run(0.2)                 # warm-up: numba compile / cache load
    best, best_cpu, run = float("inf"), float("inf"), None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        run = SlocumRun(mission, vehicle, START).run(hours)
        best, best_cpu = min(best, time.perf_counter() - t0), min(best_cpu, time.process_time() - c0)
    peer, peer_cpu = engine_alone_rtf(vehicle, hours, run.ctl.cycle_s)
    return {"slocum_mission_rtf": round(run.sim.t / best),
            "slocum_mission_rtf_cpu": round(run.sim.t / best_cpu),
            "slocum_mission_simulated_s": run.sim.t, "slocum_mission_cycles": len(run.rows),
            "slocum_cycle_s": run.ctl.cycle_s, "engine_rtf_same_steps": round(peer),
            "engine_rtf_same_steps_cpu": round(peer_cpu)}


def engine_alone_rtf(vehicle, hours: float, step_s: float, repeats: int = 3) -> tuple[float, float]:
    """The peer: the same vehicle, sea and step length, switching pump and battery at 3 m and 38 m;
    (wall, CPU) real-time factors, each the best of `repeats`."""
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeats):
        sim = Simulator(vehicle, environment(vehicle, START))
        sim.reset(actuators={"pump": 233.0})
        down = True
        t0, c0 = time.perf_counter(), time.process_time()
        while sim.t < hours * 3600.0:
            sim.sample_sensors()
            z = sim.x[2]
            if down and z > 38.0 or not down and z < 3.0:
                down = not down
            sim.command("pump", -233.0 if down else 233.0)
            sim.step(step_s)
        best, best_cpu = min(best, time.perf_counter() - t0), min(best_cpu, time.process_time() - c0)
    return hours * 3600.0 / best, hours * 3600.0 / best_cpu


def slocum_forecast_seconds(data: str | None = None, members: int = 50,
                            hours: float = 12.0, workers: int | None = None) -> dict:
    """Wall time of `glider-sim forecast --slocum` from comet's last surfacing in 222-02-154: `members`
    members of `hours` on a Dask LocalCluster (start-up included)."""
    from glider_sim.forecast.slocum import Spec, run_ensemble, start_from_dbd
    data = data or str(_shared() / "data" / "slocum" / "comet2019")
    mi = str(Path(data) / "nsb3" / "missions" / "nsb3.mi")
    start = start_from_dbd(mi, str(Path(data) / "dbd" / "comet-2019-222-02-154.[de]bd"))
    spec = Spec(mi, str(config_path("vehicles/slocum_g2_shallow.yaml")), start, hours)
    t0 = time.perf_counter()
    results = run_ensemble(spec, members, workers=workers)
    if len(results) != members:
        raise RuntimeError(f"slocum forecast: {len(results)} of {members} members came back")
    return {f"slocum_forecast_{members}x{hours:g}h_s": round(time.perf_counter() - t0, 1),
            "slocum_forecast_members": len(results), "slocum_forecast_workers": workers or os.cpu_count()}


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--data", default=None, help="the comet2019 folder (default: ../shared beside the repo)")
    p.add_argument("--forecast", action="store_true", help="also time the 50-member 12 h forecast")
    a = p.parse_args()
    out = slocum_mission_rtf(a.data)
    if a.forecast:
        out.update(slocum_forecast_seconds(a.data))
    print(json.dumps(out, indent=1))
