"""The truth check of the forecast's 95 % ellipses over many seeds (docs/forecast.md).

    .venv/bin/python docs/forecast/coverage_study.py [--members 15] [--tune 10] [--report 40] [--workers 2]

Each seed: a start time drawn in the first 48 h of the shipped sample field and a start position
within 500 m of the watch-circle centre; a "true" run of the default mission (2 cycles, 19 h) in the
field plus a known error (its own realisation of the error model); an ensemble of `--members`.
The ellipse method is chosen on the tuning seeds (coverage closest to 0.95) and reported on the
others, which the choice never saw. Also reported: leave-one-out coverage, where each member in turn
is the truth for the other members' ellipse (more checks, the same runs). Writes coverage.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from glider_sim.config import load_yaml  # noqa: E402
from glider_sim.forecast.ensemble import collect, dask_client, submit  # noqa: E402
from glider_sim.forecast.member import ForecastSetup, setup_paths  # noqa: E402
from glider_sim.forecast.stats import METHODS, ellipse, mahalanobis2  # noqa: E402
from glider_sim.forecast.truth import seed_setup, shallow_variant  # noqa: E402

TEMPLATE = ForecastSetup(
    str(ROOT / "config/missions/virtual_mooring.yaml"),
    34.0,
    139.5,
    19.0,
    ocean_path=str(ROOT / "config/ocean/izu_sample.yaml"),
    cycles=2,
    seed=1000,
)


def checks(results: list[dict], level: float) -> tuple[list[dict], list[dict]]:
    """(truth checks, leave-one-out checks): the point's d² and each method's radius² per surfacing."""
    members = [r for r in results if not r["truth"]]
    truth = [r for r in results if r["truth"]]
    ks = sorted({s["k"] for r in members for s in r["surfacings"]})
    out_truth, out_loo = [], []
    for k in ks:
        pts = {
            r["member"]: (s["north_m"], s["east_m"]) for r in members for s in r["surfacings"] if s["k"] == k
        }
        arr = np.array(list(pts.values()))
        for t in truth:
            s = next((s for s in t["surfacings"] if s["k"] == k), None)
            if s is not None:
                out_truth.append(_check(arr, np.array([s["north_m"], s["east_m"]]), k, level))
        for m in pts:
            others = np.array([p for j, p in pts.items() if j != m])
            out_loo.append(_check(others, np.array(pts[m]), k, level))
    return [c for c in out_truth if c], [c for c in out_loo if c]


def _check(pts: np.ndarray, point: np.ndarray, k: int, level: float) -> dict | None:
    ell = ellipse(pts, "chi2", level)
    if ell is None:
        return None
    d2 = float(mahalanobis2(point, np.array(ell["mean"]), np.array(ell["cov_inv"]))[0])
    return {
        "k": k,
        "n": len(pts),
        "d2": d2,
        "inside": {m: d2 <= ellipse(pts, m, level)["radius2"] for m in METHODS},
    }


def rate(items: list[dict], method: str) -> float:
    return sum(c["inside"][method] for c in items) / max(len(items), 1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=15)
    ap.add_argument("--tune", type=int, default=10)
    ap.add_argument("--report", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--level", type=float, default=0.95)
    ap.add_argument("--hours", type=float, default=19.0, help="19 h: 2 surfacings; 10 h: 1")
    ap.add_argument("--shallow", action="store_true", help="the mission on a 500 m seabed (~2.7 h a cycle)")
    ap.add_argument("--cycles", type=int, default=2)
    ap.add_argument("--out", default=str(Path(__file__).with_name("coverage.json")))
    args = ap.parse_args()
    seeds = list(range(args.tune + args.report))
    start = time.perf_counter()
    template = dataclasses.replace(TEMPLATE, hours=args.hours, cycles=args.cycles)
    if args.shallow:
        work = tempfile.mkdtemp(prefix="coverage_")
        mission = shallow_variant(
            TEMPLATE.mission_path, Path(work) / "mission_500m.yaml", 500.0, args.cycles
        )
        ocean = Path(work) / "ocean.yaml"  # currents and error only: the seabed is flat
        data = load_yaml(TEMPLATE.ocean_path)
        data["ocean"].pop("bathymetry")
        data["ocean"]["currents"]["file"] = str(
            Path(TEMPLATE.ocean_path).parent / data["ocean"]["currents"]["file"]
        )
        ocean.write_text(yaml.safe_dump(data))
        template = dataclasses.replace(template, mission_path=str(mission), ocean_path=str(ocean))
    setups = [setup_paths(seed_setup(template, s, start_window_h=48.0, start_radius_m=500.0)) for s in seeds]
    with dask_client(workers=args.workers) as client:
        tasks = [t for s in setups for t in submit(s, args.members, client, truth=True)]
        results = []
        with open(Path(args.out).with_suffix(".runs.jsonl"), "w") as log:  # kept as the runs finish
            for setup, res in collect(tasks, progress=True):
                results.append((setup, res))
                log.write(
                    json.dumps({"seed": setup.seed, **{k: v for k, v in res.items() if k != "track"}}) + "\n"
                )
                log.flush()
    by_seed = {s.seed: [] for s in setups}
    for setup, res in results:
        by_seed[setup.seed].append(res)
    per_seed = {s: checks(by_seed[s], args.level) for s in seeds}
    tune = [c for s in seeds[: args.tune] for c in per_seed[s][0]]
    held = [c for s in seeds[args.tune :] for c in per_seed[s][0]]
    loo = [c for s in seeds[args.tune :] for c in per_seed[s][1]]
    chosen = min(METHODS, key=lambda m: abs(rate(tune, m) - args.level))
    failed = [
        {"seed": setup.seed, "member": r["member"], "truth": r["truth"], "reason": r["reason"]}
        for setup, r in results
        if r["status"] != "ok"
    ]
    out = {
        "hours": args.hours,
        "shallow": args.shallow,
        "cycles": args.cycles,
        "setup": "default mission in config/ocean/izu_sample.yaml; start within 500 m of the "
        "centre and in the first 48 h of the field; truth = field + its own error realisation",
        "members_per_seed": args.members,
        "level": args.level,
        "tuning_seeds": seeds[: args.tune],
        "report_seeds": seeds[args.tune :],
        "tuning_coverage": {m: rate(tune, m) for m in METHODS},
        "tuning_checks": len(tune),
        "chosen_method": chosen,
        "report_coverage": {m: rate(held, m) for m in METHODS},
        "report_checks": len(held),
        "report_coverage_by_surfacing": {
            str(k): {m: rate([c for c in held if c["k"] == k], m) for m in METHODS}
            for k in sorted({c["k"] for c in held})
        },
        "leave_one_out_coverage": {m: rate(loo, m) for m in METHODS},
        "leave_one_out_checks": len(loo),
        "failed_runs": failed,
        "runs": len(results),
        "wall_s": round(time.perf_counter() - start, 1),
        "truth_d2": [{"seed": s, **c} for s in seeds[args.tune :] for c in per_seed[s][0]],
    }
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "truth_d2"}, indent=1))


if __name__ == "__main__":
    main()
