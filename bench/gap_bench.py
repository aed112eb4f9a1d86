"""Model-gap workflow speed for `make bench`: the whole workflow (load CSV, segment, hindcast, search,
report with plots) on the 24 h virtual mooring and on the 4 h saw-tooth glide (Tsukuyomi), each
flown with realistic sensor noise and one hidden effect (hull compressibility 2e-11 /Pa) so that the
search really runs. Wall time excludes generating the data, includes writing the report.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from glider_sim.gap import report  # noqa: E402
from glider_sim.gap.synthetic import generate  # noqa: E402
from glider_sim.gap.workflow import run_gap  # noqa: E402
from glider_sim.measured import write_table  # noqa: E402
from glider_sim.vehicle import config_path, load_vehicle  # noqa: E402

HIDDEN = {"hull_compressibility": {"epsilon_per_pa": 2.0e-11}}


def _one(scenario: str, workdir: Path) -> dict:
    vehicle = load_vehicle(config_path("vehicles/tsukuyomi.yaml"))
    rows, meta = generate(config_path(f"scenarios/{scenario}"), vehicle, HIDDEN, seed=1)
    csv = workdir / f"{scenario}.csv"
    write_table(csv, rows, meta)
    start = time.perf_counter()
    result = run_gap(csv, vehicle)
    report.write(result, workdir / scenario)
    wall = time.perf_counter() - start
    return {"seconds": wall, "evaluations": result["model_evaluations"],
            "named": [n["name"] for n in result["named_effects"]],
            "hours": (rows[-1]["time_s"] - rows[0]["time_s"]) / 3600.0}


def measure_gap() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _one("glide_4h.yaml", tmp)                  # warm-up: numba compile / cache load
        r4 = _one("glide_4h.yaml", tmp)
        r24 = _one("virtual_mooring_24h.yaml", tmp)
    return {"gap_seconds_24h": round(r24["seconds"], 2), "gap_seconds_4h": round(r4["seconds"], 2),
            "gap_model_evaluations_4h": r4["evaluations"], "gap_model_evaluations_24h": r24["evaluations"],
            "gap_named_4h": r4["named"], "gap_named_24h": r24["named"],
            "gap_dataset_hours": {"4h": round(r4["hours"], 2), "24h": round(r24["hours"], 2)},
            "gap_hidden_effect": HIDDEN}


if __name__ == "__main__":
    import json
    print(json.dumps(measure_gap()))
