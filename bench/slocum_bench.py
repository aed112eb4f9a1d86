"""Speed of a Slocum mission file flown on the engine: the real-time factor of comet's nsb3.mi (12 h of
yos in 42 m of water, 4 s control cycle, the dbd-named table recorded), best of 3, beside the engine
alone on the same vehicle and steps (a depth-switched yo, no layered control) measured in the same run.
Goal: slocum_mission_rtf >= 20,000.

    .venv/bin/python bench/slocum_bench.py [--data /work/shared/data/slocum/comet2019]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from glider_control.slocum.reader import read_mission
from glider_control.slocum.run import SlocumRun, Start, environment
from glider_sim.simulator import Simulator
from glider_sim.vehicle import config_path, load_vehicle

START = Start(t0=1566395646.0, lat=54.3161, lon=7.4098, current=(-0.11, 0.16), water_v=(-0.11, 0.16),
              water_depth_m=42.0)


def slocum_mission_rtf(data: str = "/work/shared/data/slocum/comet2019", hours: float = 12.0,
                       repeats: int = 3) -> dict:
    mission = read_mission(Path(data) / "nsb3" / "missions" / "nsb3.mi")
    vehicle = load_vehicle(config_path("vehicles/slocum_g2_shallow.yaml"))
    SlocumRun(mission, vehicle, START).run(0.2)                 # warm-up: numba compile / cache load
    best, run = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        run = SlocumRun(mission, vehicle, START).run(hours)
        best = min(best, time.perf_counter() - t0)
    return {"slocum_mission_rtf": round(run.sim.t / best), "slocum_mission_simulated_s": run.sim.t,
            "slocum_mission_cycles": len(run.rows), "slocum_cycle_s": run.ctl.cycle_s,
            "engine_rtf_same_steps": round(engine_alone_rtf(vehicle, hours, run.ctl.cycle_s))}


def engine_alone_rtf(vehicle, hours: float, step_s: float, repeats: int = 3) -> float:
    """The peer: the same vehicle, sea and step length, switching pump and battery at 3 m and 38 m."""
    best = float("inf")
    for _ in range(repeats):
        sim = Simulator(vehicle, environment(vehicle, START))
        sim.reset(actuators={"pump": 233.0})
        down = True
        t0 = time.perf_counter()
        while sim.t < hours * 3600.0:
            sim.sample_sensors()
            z = sim.x[2]
            if down and z > 38.0 or not down and z < 3.0:
                down = not down
            sim.command("pump", -233.0 if down else 233.0)
            sim.step(step_s)
        best = min(best, time.perf_counter() - t0)
    return hours * 3600.0 / best


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--data", default="/work/shared/data/slocum/comet2019")
    print(json.dumps(slocum_mission_rtf(p.parse_args().data), indent=1))
