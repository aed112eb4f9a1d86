"""`make bench`: speed figures measured on this machine, each with its peer from the same run.

    python bench/run_bench.py [--parts engine,graph,gap,startup,forecast] [--out FILE] [--fresh]

The bench is a registry of parts (PARTS: name -> function returning a dict of figures), so a new part
is one line. Each part prints a progress line on stderr when it starts and when it ends. The result is
printed as JSON and written to --out (default bench/results/latest.json): the parts run now replace
their entries there, the other parts keep theirs, each with its own date, machine and load, so that
`--parts` re-measures a subset without losing the rest. `--fresh` starts from an empty file.
docs/performance.md is rendered from that file (bench/report.py).

Parts:
- actuators: microseconds per emulator step of every shipped vehicle's actuators;
- engine: real-time factors (simulated s / wall s, best of 3) of the scenario runner, recording the
  measured-data table, against gliderflight's 2-DOF DynamicGliderModel.solve over 4 h of Slocum yos;
- graph: the virtual mooring through the ROS 2 graph (processes started, run to the end of the
  schedule, stopped), with and without the recorder and in one process, interleaved, best of
  GRAPH_REPEATS; then recorded once more while two CPU-bound processes hold both cores; every recorded
  bag is checked tick by tick;
- gap: the model-gap workflow on 4 h and 24 h of synthetic data and on 4 h of real comet 2019 files;
- startup: `ros2 run glider_sim dynamics_node` to its first tick, against a bare rclpy node;
- forecast: ocean-field sampling cost and mission ensembles on Dask with 1 and 2 workers.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from glider_sim.engine.scenario import ScenarioRunner, load_scenario  # noqa: E402
from glider_sim.engine.vehicle import config_path  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "latest.json"
GRAPH_CYCLES = 1        # cycles of the virtual mooring per graph run (9.3 h simulated each)
GRAPH_REPEATS = 2       # interleaved runs per graph configuration; the best counts
FORECAST_MEMBERS = (4, 8)   # members timed on 1 worker, then on 2 workers (24 h each)


def progress(message: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def engine_rtf(scenario_file: str, repeats: int = 3) -> tuple[float, float]:
    scenario = load_scenario(config_path(f"scenarios/{scenario_file}"))
    ScenarioRunner(scenario).run()                 # warm-up: numba compile / cache load
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        runner = ScenarioRunner(scenario).run()
        best = min(best, time.perf_counter() - start)
    return runner.sim.t / best, runner.sim.t


def engine_part() -> dict:
    from gliderflight_peer import measure_gliderflight_rtf
    mission_rtf, mission_t = engine_rtf("virtual_mooring_24h.yaml")
    glide_rtf, glide_t = engine_rtf("glide_4h.yaml")
    peer = measure_gliderflight_rtf(duration_s=glide_t)
    return {
        "engine_rtf_mission_24h": round(mission_rtf),
        "engine_mission_simulated_s": mission_t,
        "engine_rtf_glide_4h": round(glide_rtf),
        "engine_glide_simulated_s": glide_t,
        "gliderflight_rtf_glide_4h": round(peer["gliderflight_rtf_glide_4h"]),
        "gliderflight_version": peer["gliderflight_version"],
        "ratio_engine_glide_vs_gliderflight": round(glide_rtf / peer["gliderflight_rtf_glide_4h"], 2),
        "target_engine_rtf": 20000,
    }


def graph_part() -> dict:
    from graph_bench import graph_rtf
    runs = {"multi": [], "multi_no_recorder": [], "single": []}
    missing = []                                   # messages the recorded bags lack (should be none)
    stop_s = {k: [] for k in runs}
    for i in range(GRAPH_REPEATS):                 # interleaved: this machine's load varies
        for key, single, record, domain in (("multi", False, True, 51),
                                            ("multi_no_recorder", False, False, 52),
                                            ("single", True, True, 53)):
            rtf, _, stop, lost = graph_rtf(single, record, domain + 3 * i, cycles=GRAPH_CYCLES)
            progress(f"  graph {key} run {i + 1}/{GRAPH_REPEATS}: {rtf:.0f}x real time")
            runs[key].append(rtf)
            stop_s[key].append(round(stop, 1))
            if lost:
                missing.append({"run": f"{key} {i}", **lost})
    best = {k: max(v) for k, v in runs.items()}
    # the same recorded run with two CPU-bound processes holding both cores: slower, never lossy
    loaded_rtf, _, loaded_stop, loaded_lost = graph_rtf(False, True, 60, busy=2, cycles=GRAPH_CYCLES)
    progress(f"  graph multi, loaded: {loaded_rtf:.0f}x real time")
    return {
        "graph_rtf_multi_process": round(best["multi"]),
        "graph_rtf_single_process": round(best["single"]),
        "graph_rtf_multi_process_no_recorder": round(best["multi_no_recorder"]),
        "recording_overhead_fraction": round(1.0 - best["multi"] / best["multi_no_recorder"], 3),
        "target_recording_overhead_fraction": 0.10,
        "graph_runs_rtf": {k: [round(x) for x in v] for k, v in runs.items()},
        "graph_runs_stop_s": stop_s,               # schedule end -> every node exited, bag closed
        "graph_recorded_bags_complete": not missing,
        "graph_recorded_messages_missing": missing,
        "graph_rtf_multi_process_loaded": round(loaded_rtf),
        "graph_stop_s_loaded": round(loaded_stop, 1),
        "graph_recorded_bags_complete_loaded": not loaded_lost,
        "graph_recorded_messages_missing_loaded": loaded_lost,
        "graph_scenario": f"virtual_mooring_24h.yaml, cycles: {GRAPH_CYCLES} (Tsukuyomi, 3000 m, 2 h sleep)",
    }


def actuators_part(calls: int = 20000) -> dict:
    """Microseconds per emulator step() of every actuator of the shipped vehicles, moving toward a far
    command (best of 3): the engine calls it every substep, so it must stay a few microseconds."""
    import timeit

    from glider_sim.engine.actuators import build_actuators
    from glider_sim.engine.vehicle import load_vehicle
    out = {}
    for vehicle in ("tsukuyomi", "slocum_zhou"):
        for name, act in build_actuators(load_vehicle(config_path(f"vehicles/{vehicle}.yaml"))).items():
            act.command(getattr(act, "lo", getattr(act, "min_deg", -20.0)))   # a far command: it moves
            best = min(timeit.repeat(lambda: act.step(1e-4, 100.0, 1e6), number=calls, repeat=3))
            out[f"actuator_step_us_{vehicle}_{name}"] = round(best / calls * 1e6, 2)
    out["target_actuator_step_us"] = 20.0
    return out


def gap_part() -> dict:
    from gap_bench import measure_gap  # the model-gap workflow on 4 h and 24 h datasets
    return measure_gap()


def gap_shapes_part() -> dict:
    from gap_bench import measure_gap_shapes  # the workflow on held-back seeds of every data shape
    return measure_gap_shapes()


def flight_model_part() -> dict:
    from flight_model_bench import measure_flight_model  # pitch-driven flight products beside gliderflight's
    return measure_flight_model()


def slocum_part() -> dict:
    from slocum_bench import slocum_forecast_seconds, slocum_mission_rtf  # nsb3.mi on the engine
    return {**slocum_mission_rtf(), **slocum_forecast_seconds()}


def startup_part() -> dict:
    from startup_bench import measure_startup  # `ros2 run glider_sim dynamics_node` to its first tick
    return measure_startup()


def forecast_part() -> dict:
    from forecast_bench import measure_forecast  # mission ensembles on Dask, ocean-field sampling cost
    return measure_forecast(*FORECAST_MEMBERS)


PARTS = {               # name -> function returning a dict of figures; run in this order
    "engine": engine_part,
    "actuators": actuators_part,
    "graph": graph_part,
    "gap": gap_part,
    "startup": startup_part,
    "forecast": forecast_part,
    "gap_shapes": gap_shapes_part,
    "flight_model": flight_model_part,
    "slocum": slocum_part,
}


def machine() -> dict:
    """What the figures were measured on: they depend on the CPU and on what else ran."""
    model = ""
    try:
        model = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                      if line.startswith("model name")), "")
    except OSError:
        pass
    return {"hostname": platform.node(), "cpu": model or platform.processor(), "cpu_count": os.cpu_count(),
            "python": platform.python_version(), "system": f"{platform.system()} {platform.release()}"}


def run_part(name: str) -> dict:
    load_before = [round(x, 2) for x in os.getloadavg()]
    date = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    start = time.perf_counter()
    figures = PARTS[name]()
    return {"date": date, "machine": machine(), "wall_s": round(time.perf_counter() - start, 1),
            "load_average_before": load_before, "load_average_after": [round(x, 2) for x in os.getloadavg()],
            "figures": figures}


def parse_parts(text: str) -> list[str]:
    names = [p.strip() for p in text.split(",") if p.strip()]
    unknown = [p for p in names if p not in PARTS]
    if unknown or not names:
        raise SystemExit(f"run_bench.py: --parts: unknown part(s) {', '.join(unknown) or '(none given)'}; "
                         f"the parts are {', '.join(PARTS)}")
    return names


def load_results(path: Path) -> dict:
    if not path.exists():
        return {"parts": {}}
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SystemExit(f"run_bench.py: {path}: not a bench JSON file ({exc}); use --fresh to replace it")
    if not isinstance(data.get("parts"), dict):
        raise SystemExit(f"run_bench.py: {path}: field 'parts' is missing; use --fresh to replace it")
    return data


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--parts", default=",".join(PARTS), help=f"comma-separated subset of {', '.join(PARTS)}")
    ap.add_argument("--out", type=Path, default=RESULTS, help="the JSON file to update (default %(default)s)")
    ap.add_argument("--fresh", action="store_true", help="start from an empty file instead of updating it")
    args = ap.parse_args(argv)
    names = parse_parts(args.parts)
    if not args.fresh:
        load_results(args.out)                                    # a broken file stops the run at once
    measured, start = {}, time.perf_counter()
    for i, name in enumerate(names, 1):
        progress(f"{i}/{len(names)} {name}: started")
        measured[name] = run_part(name)
        progress(f"{i}/{len(names)} {name}: done in {measured[name]['wall_s']:.0f} s")
        # re-read before each write, so that another run's parts written meanwhile are kept
        data = {"parts": {}} if args.fresh else load_results(args.out)
        data["parts"].update(measured)
        data["parts"] = {k: data["parts"][k] for k in [*PARTS, *data["parts"]] if k in data["parts"]}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(data, indent=2) + "\n")      # after each part: a partial result
    progress(f"all {len(names)} part(s) in {time.perf_counter() - start:.0f} s; wrote {args.out}")
    print(json.dumps(data, indent=2))
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
