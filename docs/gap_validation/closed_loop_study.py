"""Closed-loop validation of the model-gap workflow on two data shapes (SHAPES): the default virtual mooring
(Tsukuyomi, 3000 m) and the Slocum mooring (Zhou's wingtip Slocum, 150 m), each 2 cycles with a current
carried by the environment, flown by glider_control with the controller in the loop, the sensor readings
logged every 1, 4 or 10 s as `glider-sim mission --table` writes them (plus every GPS fix), with realistic
sensor noise (glider_sim.gap.synthetic.SENSOR_NOISE) and one effect hidden in the simulated vehicle (or
none). `glider-sim gap` then sees the plain vehicle.

Counted per run: detected = the hidden effect is named; ambiguous = it is reported in an ambiguous
pair (fitted, but not separable from an equivalent effect on this data); not testable = the workflow
reports that this data cannot show it (with its reason); the carried current is named;
a false positive = anything else named; gap shrink as the workflow reports it.

Each shape's tuning seeds (the hindcast changes were made looking at their clean runs) and the runs it
lists as looked at are not counted as held out. The workflow's thresholds (IC_THRESHOLD, EXPLAIN_MIN,
DETECT_SIGMA, RESOLUTION) were set on Slocum yos in earlier work and are not changed here.

    PYTHONPATH=. python docs/gap_validation/closed_loop_study.py [--shapes slocum] [--seeds 0,1,2]
        [--periods 10,4,1] [--out FILE]   (--merge FILE... --out FILE joins the rows of several runs)
writes docs/gap_validation/closed_loop.json and prints the table for docs/gap.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from glider_sim.engine.vehicle import config_path, load_vehicle  # noqa: E402
from glider_sim.gap.measured import write_table  # noqa: E402
from glider_sim.gap.synthetic import generate_mission  # noqa: E402
from glider_sim.gap.workflow import run_gap  # noqa: E402

CARRIED = "ocean_current"            # in both missions' environments: the data really carry it


@dataclass(frozen=True)
class Shape:
    """A closed-loop data shape: a mission, the vehicle `glider-sim gap` is given, the hidden effects (each at
    a size a glider pilot would care about on that vehicle), the tuning seeds and the runs looked at."""
    mission: str
    vehicle: str
    hidden: dict
    tuning_seeds: tuple
    looked_at: frozenset = frozenset()


SHAPES = {
    # Tsukuyomi, 2 cycles to a 3000 m seabed, 0.15 m/s east current
    "default mooring": Shape(
        "missions/virtual_mooring.yaml", "vehicles/tsukuyomi.yaml",
        {"clean": {},
         "hull_compressibility": {"hull_compressibility": {"epsilon_per_pa": 2.0e-11}},   # 0.6 L at 3000 m
         "pitch_sensor_bias": {"pitch_sensor_bias": {"deg": 1.0}},
         "compass_bias": {"compass_bias": {"deg": 5.0}},
         "pump_volume_bias": {"pump_volume_bias": {"cc": 30.0}}},
        tuning_seeds=(0,),
        # (2026-12-18: the fit windows leave out landings and lift-offs, found on the pump run; a named
        # effect must be confirmed on the windows outside the fit, found on the compressibility runs)
        looked_at=frozenset({("pump_volume_bias", 10.0, 3), ("hull_compressibility", 4.0, 1),
                             ("hull_compressibility", 1.0, 1)})),
    # Zhou's wingtip Slocum, 2 cycles to a 150 m seabed, 0.10 m/s east current; the turn-rate observer and
    # the lift-off restart were made on seed 0 (clean), the roll-demand limit on seed 1 (clean)
    "Slocum mooring": Shape(
        "missions/slocum_mooring.yaml", "vehicles/slocum_zhou.yaml",
        {"clean": {},
         "hull_compressibility": {"hull_compressibility": {"epsilon_per_pa": 5.0e-10}},   # 37 cc at 150 m
         "pitch_sensor_bias": {"pitch_sensor_bias": {"deg": 1.0}},
         "compass_bias": {"compass_bias": {"deg": 5.0}},
         "pump_volume_bias": {"pump_volume_bias": {"cc": 10.0}},
         "wingtip_missed_steps": {"wingtip_missed_steps": {"fraction": 0.2}}},
        # (2026-12-19: the missed-step members' 2σ² was checked against the emulator's true tip on the 10 s
        # wingtip runs of seeds 0, 1, 3 and 6; 3 and 6 are the runs that fell short before)
        tuning_seeds=(0, 1),
        looked_at=frozenset({("wingtip_missed_steps", 10.0, 3), ("wingtip_missed_steps", 10.0, 6)})),
}


def one(shape_name: str, case: str, period: float, seed: int, workdir: Path) -> dict:
    shape = SHAPES[shape_name]
    rows, meta = generate_mission(config_path(shape.mission), shape.hidden[case], seed=seed, period_s=period)
    csv = workdir / f"{shape_name.replace(' ', '_')}_{case}_{period:g}_{seed}.csv"
    write_table(csv, rows, meta)
    start = time.perf_counter()
    result = run_gap(csv, load_vehicle(config_path(shape.vehicle)))
    named = [n["name"] for n in result["named_effects"]]
    current = next((n["params"] for n in result["named_effects"] if n["name"] == CARRIED), None)
    hidden = set(shape.hidden[case])
    ambiguous = [{a["chosen"], *a["equivalent"]} for a in result["ambiguous"]]
    held_out = seed not in shape.tuning_seeds and (case, period, seed) not in shape.looked_at
    return {"shape": shape_name, "case": case, "period_s": period, "seed": seed, "held_out": held_out,
            "named": named, "detected": hidden <= set(named) if hidden else None,
            "ambiguous": [sorted(a) for a in ambiguous],
            "ambiguous_hidden": bool(hidden) and any(hidden <= a for a in ambiguous),
            "not_testable_hidden": {h: why for h, why in result["not_testable"].items() if h in hidden},
            "current_named": CARRIED in named,
            "current_east_mps": current["east_mps"] if current else None,
            "false_positives": [n for n in named if n not in hidden | {CARRIED}],
            "gap_shrink": result["gap_shrink"], "verdict": result["verdict"],
            "rmse_before": result["rmse_before"], "rmse_after": result["rmse_after"],
            "gap_seconds": time.perf_counter() - start}


COLUMNS = ("data shape", "logging", "case", "held-out runs", "detected", "ambiguous", "reported not testable",
           "current named", "false positives", "gap shrink (median, min)")


def table(rows: list[dict]) -> str:
    out = ["| " + " | ".join(COLUMNS) + " |", "|---" * len(COLUMNS) + "|"]
    for shape_name, shape in SHAPES.items():
        for period in sorted({r["period_s"] for r in rows}, reverse=True):
            for case in shape.hidden:
                rs = [r for r in rows if r["shape"] == shape_name and r["period_s"] == period
                      and r["case"] == case and r["held_out"]]
                if rs:
                    out.append(row(shape_name, period, case, rs))
    return "\n".join(out)


def row(shape_name: str, period: float, case: str, rs: list[dict]) -> str:
    """One table row: the held-out runs `rs` of a shape, logging interval and case."""
    def count(key, hidden_only=True):
        n = sum(bool(r.get(key)) for r in rs)
        return "–" if hidden_only and case == "clean" else f"{n}/{len(rs)}"
    shrink = sorted(r["gap_shrink"] for r in rs)
    cells = [shape_name, f"{period:g} s", case, str(len(rs)), count("detected"), count("ambiguous_hidden"),
             count("not_testable_hidden"), count("current_named", False),
             count("false_positives", False), f"{shrink[len(shrink) // 2]:.2f}, {shrink[0]:.2f}"]
    return "| " + " | ".join(cells) + " |"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated; a unique prefix is enough")
    ap.add_argument("--seeds", default="0,1,2,3")
    ap.add_argument("--periods", default="10,4,1")
    ap.add_argument("--cases", default=None, help="default: every case of each shape")
    ap.add_argument("--out", default=str(Path(__file__).with_name("closed_loop.json")))
    ap.add_argument("--table-only", action="store_true", help="print the table of an existing --out file")
    ap.add_argument("--merge", nargs="+", help="join the rows of these study outputs into --out")
    args = ap.parse_args()
    if args.table_only:
        print(table(json.loads(Path(args.out).read_text())))
        return 0
    if args.merge:
        rows = [r for f in args.merge for r in json.loads(Path(f).read_text())]
        Path(args.out).write_text(json.dumps(rows, indent=1, default=float))
        print(table(rows))
        return 0
    shapes = [next(n for n in SHAPES if n.lower().startswith(p.strip().lower()))
              for p in args.shapes.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for shape_name in shapes:
            cases = args.cases.split(",") if args.cases else list(SHAPES[shape_name].hidden)
            for period in (float(p) for p in args.periods.split(",")):
                for case in cases:
                    for seed in (int(s) for s in args.seeds.split(",")):
                        r = one(shape_name, case, period, seed, Path(tmp))
                        rows.append(r)
                        print(f"{shape_name} {period:g} s {case} seed {seed}: named {r['named']} "
                              f"shrink {r['gap_shrink']:.2f}", file=sys.stderr, flush=True)
                        Path(args.out).write_text(json.dumps(rows, indent=1, default=float))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
