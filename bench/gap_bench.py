"""Model-gap workflow speed for `make bench`: the whole workflow (load CSV, segment, hindcast, search,
report with plots) on the 24 h virtual mooring and on the 4 h saw-tooth glide (Tsukuyomi), each
flown with realistic sensor noise and one hidden effect (hull compressibility 2e-11 /Pa) so that the
search really runs. Wall time excludes generating the data, includes writing the report. Each figure
is the best of REPEATS runs (this shared machine's load varies by ±20 % from run to run); the real
data's runs are listed too. measure_gap_shapes: the workflow's worst and median time over held-back
seeds of every data shape (yos, both moorings with the controller in the loop at 10, 4 and 1 s).
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from glider_sim.engine.vehicle import config_path, load_vehicle  # noqa: E402
from glider_sim.gap import report  # noqa: E402
from glider_sim.gap.data import load_measured  # noqa: E402
from glider_sim.gap.measured import write_table  # noqa: E402
from glider_sim.gap.synthetic import generate  # noqa: E402
from glider_sim.gap.workflow import run_gap  # noqa: E402

HIDDEN = {"hull_compressibility": {"epsilon_per_pa": 2.0e-11}}
REPEATS = 3


def _one(scenario: str, workdir: Path) -> dict:
    vehicle = load_vehicle(config_path("vehicles/tsukuyomi.yaml"))
    rows, meta = generate(config_path(f"scenarios/{scenario}"), vehicle, HIDDEN, seed=1)
    csv = workdir / f"{scenario}.csv"
    write_table(csv, rows, meta)
    walls = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = run_gap(csv, vehicle)
        report.write(result, workdir / scenario)
        walls.append(time.perf_counter() - start)
    return {"seconds": min(walls), "evaluations": result["model_evaluations"],
            "named": [n["name"] for n in result["named_effects"]],
            "hours": (rows[-1]["time_s"] - rows[0]["time_s"]) / 3600.0}


def _shared() -> Path:
    """The shared data beside the repository (../shared), or where GLIDER_SIM_SHARED says."""
    import os
    return Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))


def _real(workdir: Path) -> dict:
    """`glider-sim gap --calibrate auto` on the first 4 h of comet 2019's consecutive dives 222-02-154..156
    (real G2 dbd/ebd files, 4.5 s logging), reading the files included."""
    comet = _shared() / "data" / "slocum" / "comet2019"
    if not comet.is_dir():
        return {"gap_seconds_real_4h": None, "gap_real_note": f"{comet} not found"}
    vehicle = load_vehicle(config_path("vehicles/slocum_g2_shallow.yaml"))
    walls = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        m = load_measured(str(comet / "dbd" / "comet-2019-222-02-15[456].[de]bd"), vehicle, comet / "cac")
        m = m.window(0, int(np.searchsorted(m.t, m.t[0] + 4 * 3600.0)))
        result = run_gap(m, vehicle, "auto")
        report.write(result, workdir / "comet")
        walls.append(time.perf_counter() - start)
    return {"gap_seconds_real_4h": round(min(walls), 2),
            "gap_seconds_real_4h_runs": [round(w, 2) for w in walls],
            "gap_real_hours": round((m.t[-1] - m.t[0]) / 3600, 2),
            "gap_model_evaluations_real_4h": result["model_evaluations"],
            "gap_real_calibrated": result["calibration"]["fitted"] if result["calibration"] else []}


# Held-back seeds of every data shape for measure_gap_shapes: no test, study or tuning run uses them.
YO_MISSION = Path(__file__).resolve().parent.parent / "test" / "data" / "gap_yo_mission.yaml"
YO_SEEDS = 4000                 # + the effect's index in the library
MOORING_SEED = 40
# (mission, its vehicle, the effect hidden): the controller in the loop, logged at 10, 4 and 1 s
MOORINGS = {"default mooring": ("missions/virtual_mooring.yaml", "vehicles/tsukuyomi.yaml",
                                {"cg_lateral_offset": {"y_mm": 3.0}}),
            "Slocum mooring": ("missions/slocum_mooring.yaml", "vehicles/slocum_zhou.yaml",
                               {"wingtip_missed_steps": {"fraction": 0.2}})}
PERIODS_S = (10.0, 4.0, 1.0)


def _timed(csv: Path, vehicle, workdir: Path) -> dict:
    """The whole workflow on `csv` (report included): wall and CPU seconds, what it named, its cost."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = run_gap(csv, vehicle)
    report.write(result, workdir)
    c = result["cost"]
    return {"seconds": round(time.perf_counter() - wall, 2),
            "cpu_seconds": round(time.process_time() - cpu, 2),
            "named": [n["name"] for n in result["named_effects"]], "evaluations": c["model_evaluations"],
            "steps_per_simulated_s": round(c["steps_per_simulated_s"], 3),
            "budget_stopped_runs": c["budget_stopped_runs"],
            "slowest_run_s": round(c["slowest_run"]["wall_s"], 2) if c["slowest_run"] else None}


def measure_gap_shapes(yo_effects: list | None = None, moorings: list | None = None,
                       periods: tuple = PERIODS_S) -> dict:
    """The whole workflow's time on held-back seeds of every data shape: Slocum yos (Zhou, 1.5 h, 5 s rows)
    with each library effect hidden once at twice its detectability threshold, and both moorings flown
    with the controller in the loop (one run logged every second, thinned to 10 and 4 s plus every GPS
    fix, as test_gap_closed_loop does) with an effect of their own hidden. Worst and median wall seconds
    over all runs; CPU seconds beside them (the machine is shared)."""
    from glider_sim.engine.effects import REGISTRY
    from glider_sim.gap.synthetic import draw_hidden, generate_mission
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        zhou = load_vehicle(config_path("vehicles/slocum_zhou.yaml"))
        names = list(REGISTRY)
        for name in yo_effects if yo_effects is not None else names:
            seed = YO_SEEDS + names.index(name)
            hidden = draw_hidden(name, np.random.default_rng(seed), factor=2.0)
            rows, meta = generate(YO_MISSION, zhou, hidden, seed=seed)
            csv = tmp / f"yo_{name}.csv"
            write_table(csv, rows, meta)
            runs.append({"shape": "yos", "period_s": 5.0, "hidden": name, "seed": seed,
                         "hours": round((rows[-1]["time_s"] - rows[0]["time_s"]) / 3600, 2),
                         **_timed(csv, zhou, tmp / "out")})
        for shape in moorings if moorings is not None else list(MOORINGS):
            mission, vehicle_file, hidden = MOORINGS[shape]
            vehicle = load_vehicle(config_path(vehicle_file))
            table, meta = generate_mission(config_path(mission), hidden, seed=MOORING_SEED, period_s=1.0)
            for period in periods:
                rows = [r for r in table
                        if "lat_deg" in r or abs(r["time_s"] / period - round(r["time_s"] / period)) < 1e-6]
                csv = tmp / f"{shape.replace(' ', '_')}_{period:g}.csv"
                write_table(csv, rows, meta)
                runs.append({"shape": shape, "period_s": period, "hidden": next(iter(hidden)),
                             "seed": MOORING_SEED, "rows": len(rows),
                             "hours": round((rows[-1]["time_s"] - rows[0]["time_s"]) / 3600, 2),
                             **_timed(csv, vehicle, tmp / "out")})
    walls = [r["seconds"] for r in runs]
    worst = max(runs, key=lambda r: r["seconds"])
    return {"gap_shapes_worst_s": worst["seconds"], "gap_shapes_median_s": round(float(np.median(walls)), 2),
            "gap_shapes_worst_run": {k: worst[k] for k in ("shape", "period_s", "hidden", "seed")},
            "gap_shapes_worst_cpu_s": max(r["cpu_seconds"] for r in runs),
            "gap_shapes_budget_stopped_runs": sum(r["budget_stopped_runs"] for r in runs),
            "gap_shapes_target_s": 60.0, "gap_shapes_runs": runs}


def measure_gap() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _one("glide_4h.yaml", tmp)                  # warm-up: numba compile / cache load
        r4 = _one("glide_4h.yaml", tmp)
        r24 = _one("virtual_mooring_24h.yaml", tmp)
        real = _real(tmp)
    return {**real, "gap_seconds_24h": round(r24["seconds"], 2), "gap_seconds_4h": round(r4["seconds"], 2),
            "gap_model_evaluations_4h": r4["evaluations"], "gap_model_evaluations_24h": r24["evaluations"],
            "gap_named_4h": r4["named"], "gap_named_24h": r24["named"],
            "gap_dataset_hours": {"4h": round(r4["hours"], 2), "24h": round(r24["hours"], 2)},
            "gap_hidden_effect": HIDDEN}


if __name__ == "__main__":
    import json
    print(json.dumps(measure_gap_shapes() if "--shapes" in sys.argv else measure_gap()))
