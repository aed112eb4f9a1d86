"""`make bench`: speed figures measured in one run on this machine, printed as one JSON object.

Graph figures: the same 2-cycle virtual mooring through the ROS 2 graph (processes started, run
to the end of the schedule, stopped), with and without the recorder, and recorded once more while
two CPU-bound processes hold both cores (`*_loaded`).
Engine figures are real-time factors (simulated seconds / wall seconds, best of 3) of the scenario
runner including the measured-data table it records; the peer is gliderflight's 2-DOF
DynamicGliderModel.solve over 4 h of Slocum yos, measured in the same run.
"""
from __future__ import annotations

import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from glider_sim.scenario import ScenarioRunner, load_scenario  # noqa: E402
from glider_sim.vehicle import config_path  # noqa: E402


def engine_rtf(scenario_file: str, repeats: int = 3) -> tuple[float, float]:
    scenario = load_scenario(config_path(f"scenarios/{scenario_file}"))
    ScenarioRunner(scenario).run()                 # warm-up: numba compile / cache load
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        runner = ScenarioRunner(scenario).run()
        best = min(best, time.perf_counter() - start)
    return runner.sim.t / best, runner.sim.t


def main() -> None:
    from gliderflight_peer import measure_gliderflight_rtf
    mission_rtf, mission_t = engine_rtf("virtual_mooring_24h.yaml")
    glide_rtf, glide_t = engine_rtf("glide_4h.yaml")
    peer = measure_gliderflight_rtf(duration_s=glide_t)
    from graph_bench import graph_rtf
    runs = {"multi": [], "multi_no_recorder": [], "single": []}
    missing = []                                   # messages the recorded bags lack (should be none)
    stop_s = {k: [] for k in runs}
    for i in range(3):                             # interleaved, best of three: this machine is noisy
        for key, single, record, domain in (("multi", False, True, 51),
                                            ("multi_no_recorder", False, False, 52),
                                            ("single", True, True, 53)):
            rtf, _, stop, lost = graph_rtf(single, record, domain + 3 * i)
            runs[key].append(rtf)
            stop_s[key].append(round(stop, 1))
            if lost:
                missing.append({"run": f"{key} {i}", **lost})
    best = {k: max(v) for k, v in runs.items()}
    # the same recorded run with two CPU-bound processes holding both cores: slower, never lossy
    loaded_rtf, _, loaded_stop, loaded_lost = graph_rtf(False, True, 60, busy=2)
    out = {
        "engine_rtf_mission_24h": round(mission_rtf),
        "engine_mission_simulated_s": mission_t,
        "engine_rtf_glide_4h": round(glide_rtf),
        "engine_glide_simulated_s": glide_t,
        "gliderflight_rtf_glide_4h": round(peer["gliderflight_rtf_glide_4h"]),
        "gliderflight_version": peer["gliderflight_version"],
        "ratio_engine_glide_vs_gliderflight": round(glide_rtf / peer["gliderflight_rtf_glide_4h"], 2),
        "target_engine_rtf": 20000,
        "graph_rtf_multi_process": round(best["multi"]),
        "graph_rtf_single_process": round(best["single"]),
        "graph_rtf_multi_process_no_recorder": round(best["multi_no_recorder"]),
        "recording_overhead_fraction": round(1.0 - best["multi"] / best["multi_no_recorder"], 3),
        "graph_runs_rtf": {k: [round(x) for x in v] for k, v in runs.items()},
        "graph_runs_stop_s": stop_s,               # schedule end -> every node exited, bag closed
        "graph_recorded_bags_complete": not missing,
        "graph_recorded_messages_missing": missing,
        "graph_rtf_multi_process_loaded": round(loaded_rtf),
        "graph_stop_s_loaded": round(loaded_stop, 1),
        "graph_recorded_bags_complete_loaded": not loaded_lost,
        "graph_recorded_messages_missing_loaded": loaded_lost,
        "graph_scenario": "virtual_mooring_24h.yaml with cycles: 2 (Tsukuyomi, 3000 m, 2 h sleep)",
        "machine": {"python": platform.python_version(), "cpu_count": __import__("os").cpu_count()},
    }
    from gap_bench import measure_gap  # the model-gap workflow on 4 h and 24 h datasets
    out.update(measure_gap())
    from gap_bench import measure_gap_shapes  # the workflow on held-back seeds of every data shape
    out.update(measure_gap_shapes())
    from startup_bench import measure_startup  # `ros2 run glider_sim dynamics_node` to its first tick
    out.update(measure_startup())
    from forecast_bench import measure_forecast  # mission ensembles on Dask, ocean-field sampling cost
    out.update(measure_forecast())
    from flight_model_bench import measure_flight_model  # pitch-driven flight products beside gliderflight's
    out.update(measure_flight_model())
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
