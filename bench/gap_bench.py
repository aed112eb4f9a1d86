"""Model-gap workflow speed for `make bench`: the whole workflow (load CSV, segment, hindcast, search,
report with plots) on the 24 h virtual mooring and on the 4 h saw-tooth glide (Tsukuyomi), each
flown with realistic sensor noise and one hidden effect (hull compressibility 2e-11 /Pa) so that the
search really runs. Wall time excludes generating the data, includes writing the report. Each figure
is the best of REPEATS runs (this shared machine's load varies by ±20 % from run to run); the real
data's runs are listed too.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from glider_sim.gap import report  # noqa: E402
from glider_sim.gap.data import load_measured  # noqa: E402
from glider_sim.gap.synthetic import generate  # noqa: E402
from glider_sim.gap.workflow import run_gap  # noqa: E402
from glider_sim.measured import write_table  # noqa: E402
from glider_sim.vehicle import config_path, load_vehicle  # noqa: E402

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
    print(json.dumps(measure_gap()))
