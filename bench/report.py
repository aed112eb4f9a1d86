"""Renders the JSON of `make bench` (bench/results/latest.json) as the markdown of docs/performance.md.

    python bench/report.py [FILE]        # prints the markdown

Also the mkdocs hook (mkdocs.yml `hooks:`): the marker BENCH_MARKER in a page is replaced by the tables,
so the performance page always shows the recorded file, with each part's date, machine and load, and
no figure is copied by hand. A missing or malformed file stops the build with its name and field.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "latest.json"
BENCH_MARKER = "<!-- bench-results -->"

MEANING = {             # one line per figure: what it measures (the unit is in its name or here)
    "engine_rtf_mission_24h": "24 h Tsukuyomi virtual mooring (dives, landings, sleep, ascents)",
    "engine_rtf_glide_4h": "4 h saw-tooth gliding 1000-2000 m, simulated s per wall s",
    "gliderflight_rtf_glide_4h": "the peer: gliderflight's 2-DOF DynamicGliderModel.solve on 4 h of yos",
    "ratio_engine_glide_vs_gliderflight": "engine against the peer, same run",
    "target_engine_rtf": "the target real-time factor of the engine",
    "target_actuator_step_us": "the target cost of one actuator step() (the engine calls it every substep)",
    "graph_rtf_multi_process": "the mooring through the ROS graph, a process per node, recorded (best run)",
    "graph_rtf_single_process": "the same, all nodes in one process and one executor",
    "graph_rtf_multi_process_no_recorder": "one process per node, without the recorder",
    "recording_overhead_fraction": "1 - recorded / unrecorded real-time factor (best against best)",
    "target_recording_overhead_fraction": "the target recording overhead",
    "graph_runs_rtf": "every run's real-time factor, in the order run (interleaved)",
    "graph_runs_stop_s": "schedule end until every node exited and the bag is closed, per run",
    "graph_recorded_bags_complete": "every recorded bag checked tick by tick (lockstep_gaps)",
    "graph_rtf_multi_process_loaded": "recorded, with two CPU-bound processes on both cores",
    "graph_recorded_bags_complete_loaded": "the loaded run's bag checked tick by tick",
    "gap_seconds_real_4h": "gap --calibrate auto on 4 h of comet 2019 dbd files, reading them included",
    "gap_seconds_24h": "the whole gap workflow on 23.5 h of mooring data (target < 60 s)",
    "gap_seconds_4h": "the whole gap workflow on the 4 h glide (target < 10 s)",
    "dynamics_node_startup_s": "ros2 run glider_sim dynamics_node to its first /clock (target < 5 s)",
    "rclpy_node_startup_s": "the floor: a bare rclpy node's first message",
    "ocean_sample_us": "one re-sample of the ocean field (interpolation over the profile + depth tables)",
    "ocean_sampling_rtf": "simulated s per wall s of sampling at one re-sample per refresh_s",
    "forecast_members_per_s_1_worker": "24 h members of the default mission in the sample field, 1 worker",
    "forecast_members_per_s_2_workers": "the same on 2 workers",
    "forecast_scaling_2_vs_1_worker": "2-worker rate / 1-worker rate, same run",
}


def _value(v) -> str:
    if isinstance(v, (dict, list)):
        return "`" + json.dumps(v, separators=(", ", ": ")) + "`"
    if isinstance(v, str):
        return v
    return f"`{v}`"


def render(data: dict, source: str = "bench/results/latest.json", registered: tuple = ()) -> str:
    """Markdown for every part of a bench file: when, on what and under what load, then its figures.
    Registered parts that the file lacks are named, so a page never passes a part off as measured."""
    parts = data.get("parts")
    if not isinstance(parts, dict) or not parts:
        raise ValueError(f"{source}: field 'parts' is missing or empty")
    out = []
    missing = [name for name in registered if name not in parts]
    if missing:
        out += [f"Not measured in `{source}`: {', '.join(missing)} (`bench/run_bench.py --parts "
                f"{','.join(missing)}` measures them and adds them to the file).", ""]
    for name, part in parts.items():
        for field in ("date", "machine", "wall_s", "figures"):
            if field not in part:
                raise ValueError(f"{source}: parts.{name}: field '{field}' is missing")
        m = part["machine"]
        load = part.get("load_average_before", ["?"])[0], part.get("load_average_after", ["?"])[0]
        out += [f"### {name}", "",
                f"Measured {part['date']} on {m.get('hostname', '?')} ({m.get('cpu', '?')}, "
                f"{m.get('cpu_count', '?')} cores, Python {m.get('python', '?')}); load average (1 min) "
                f"{load[0]} before, {load[1]} after; the part took {part['wall_s']} s.", "",
                "| figure | value | what it measures |", "|---|---|---|"]
        for key, value in part["figures"].items():
            out.append(f"| `{key}` | {_value(value)} | {MEANING.get(key, '')} |")
        out.append("")
    return "\n".join(out)


def load(path: Path = RESULTS) -> dict:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: no bench results (run `make bench`)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON ({exc})") from None


def registered_parts() -> tuple:
    """The part names of bench/run_bench.py's registry."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import run_bench
    return tuple(run_bench.PARTS)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """mkdocs hook: the performance page's marker becomes the rendered bench file."""
    if BENCH_MARKER not in markdown:
        return markdown
    source = str(RESULTS.relative_to(RESULTS.parents[2]))
    return markdown.replace(BENCH_MARKER, render(load(RESULTS), source, registered_parts()))


if __name__ == "__main__":
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else RESULTS
    print(render(load(path), str(path), registered_parts()))
