"""Station keeping of the default mission in the shipped sample field, with and without GPS
correction of the current estimate (docs/forecast.md):

    .venv/bin/python docs/forecast/station_keeping.py [--cycles 5]

The mission flies unperturbed (no forecast error) from the watch-circle centre at the field's start
time; the summary lists each surfacing's distance from the centre and the controller's depth-averaged
current estimate against the field's depth-averaged current under the vehicle. Writes
station_keeping.json.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from glider_control.config import load_mission  # noqa: E402
from glider_control.runner import MissionRunner  # noqa: E402
from glider_sim.config import Section, load_yaml  # noqa: E402
from glider_sim.ocean.parse import attach_ocean  # noqa: E402

OCEAN = ROOT / "config/ocean/izu_sample.yaml"


def depth_mean_current(env, north_m: float, east_m: float, t_s: float, depth_m: float) -> tuple[float, float]:
    """The field's current averaged over 0..depth_m at a point and time (north, east), m/s."""
    levels, north, east = env.field.currents.sample(env.field.time_at(t_s), *env.to_latlon(north_m, east_m))
    z = np.linspace(0.0, depth_m, 301)
    return float(np.interp(z, levels, north).mean()), float(np.interp(z, levels, east).mean())


def fly(gps_correction: bool, cycles: int) -> dict:
    mission = load_mission(ROOT / "config/missions/virtual_mooring.yaml")
    mission.config.cycles = cycles
    mission.config.gps_correction = gps_correction
    env = copy.copy(mission.scenario.environment)
    attach_ocean(env, Section(load_yaml(OCEAN)["ocean"], OCEAN, "ocean"))
    mission = dataclasses.replace(mission, scenario=dataclasses.replace(mission.scenario, environment=env))
    start = time.perf_counter()
    runner = MissionRunner(mission).run()
    ctl = runner.controller
    rows = []
    for s in ctl.surfacings:
        if s["cycle"] < 1:
            continue
        rows.append(
            {
                "cycle": s["cycle"],
                "t_h": round(s["t"] / 3600, 2),
                "distance_m": round(s["distance_m"]),
                "inside": s["inside"],
            }
        )
    cn, ce = depth_mean_current(env, 0.0, 0.0, runner.sim.t, 2990.0)
    return {
        "gps_correction": gps_correction,
        "surfacings": rows,
        "reason": ctl.reason,
        "end_state": ctl.state,
        "sim_h": round(runner.sim.t / 3600, 2),
        "wall_s": round(time.perf_counter() - start, 1),
        "estimate_north_east_mps": [round(ctl.dr.current_north_mps, 3), round(ctl.dr.current_east_mps, 3)],
        "field_depth_mean_at_centre_mps": [round(cn, 3), round(ce, 3)],
        "estimate_error_mps": round(
            math.hypot(ctl.dr.current_north_mps - cn, ctl.dr.current_east_mps - ce), 3
        ),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=5)
    args = ap.parse_args()
    out = [fly(True, args.cycles), fly(False, args.cycles)]
    Path(__file__).with_name("station_keeping.json").write_text(json.dumps(out, indent=1))
    for r in out:
        print(
            f"gps_correction {r['gps_correction']}: "
            + ", ".join(
                f"{s['distance_m'] / 1e3:.2f} km" + ("" if s["inside"] else " (out)") for s in r["surfacings"]
            )
            + f"; ended {r['end_state']} {r['reason']}; "
            f"current estimate {r['estimate_north_east_mps']} vs field "
            f"{r['field_depth_mean_at_centre_mps']} m/s (N, E)"
        )


if __name__ == "__main__":
    main()
