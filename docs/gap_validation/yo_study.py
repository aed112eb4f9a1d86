"""The model-gap workflow on the data shape it was built with, Slocum yos (test/data/gap_yo_mission.yaml:
Zhou's Slocum, 1.5 h of 0-120 m yos, 5 s rows, realistic sensor noise), on seeds that neither the workflow
nor test/test_gap_hidden.py (seeds 0-9 clean, 100-135 hidden) ever used. Each hidden run draws its effect's
magnitude between 1x and 3x the detectability threshold (glider_sim.gap.synthetic.draw_hidden), as the
hidden-effect tests do; the clean runs hide nothing.

Counted per effect: detected = the hidden effect is named; ambiguous = it is reported in an ambiguous
pair; parameter error = relative (glider_sim.gap.synthetic.parameter_error); a false positive =
anything else named (on clean runs: anything named); gap shrink as the workflow reports it.

    PYTHONPATH=. python docs/gap_validation/yo_study.py [--seeds 1000,1001,1002] [--out FILE]
writes docs/gap_validation/yo_held_out.json and prints the table for docs/gap.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from glider_sim.engine.vehicle import config_path, load_vehicle  # noqa: E402
from glider_sim.gap.measured import write_table  # noqa: E402
from glider_sim.gap.synthetic import DETECTABLE, draw_hidden, generate, parameter_error  # noqa: E402
from glider_sim.gap.workflow import run_gap  # noqa: E402

MISSION = ROOT / "test" / "data" / "gap_yo_mission.yaml"
EFFECTS = sorted(DETECTABLE)


def one(case: str, seed: int, workdir: Path) -> dict:
    vehicle = load_vehicle(config_path("vehicles/slocum_zhou.yaml"))
    hidden = {} if case == "clean" else draw_hidden(case, np.random.default_rng([EFFECTS.index(case), seed]))
    rows, meta = generate(MISSION, vehicle, hidden, seed=seed)
    csv = workdir / f"yo_{case}_{seed}.csv"
    write_table(csv, rows, meta)
    r = run_gap(csv, vehicle)
    named = {n["name"]: n["params"] for n in r["named_effects"]}
    ambiguous = [{a["chosen"], *a["equivalent"]} for a in r["ambiguous"]]
    return {"case": case, "seed": seed, "hidden": hidden, "named": sorted(named), "fitted": named,
            "detected": case in named if hidden else None,
            "ambiguous_hidden": bool(hidden) and any(case in a for a in ambiguous),
            "param_error": parameter_error(case, hidden[case], named[case]) if case in named else None,
            "false_positives": [n for n in named if n != case],
            "gap_shrink": r["gap_shrink"], "verdict": r["verdict"]}


COLUMNS = ("case", "runs", "detected", "ambiguous", "parameter error (max)", "false positives",
           "gap shrink (median, min)")


def table(rows: list[dict]) -> str:
    out = ["| " + " | ".join(COLUMNS) + " |", "|---" * len(COLUMNS) + "|"]
    for case in ["clean"] + EFFECTS:
        rs = [r for r in rows if r["case"] == case]
        if not rs:
            continue
        n = len(rs)
        errs = [r["param_error"] for r in rs if r["param_error"] is not None]
        shrink = sorted(r["gap_shrink"] for r in rs)
        hidden = case != "clean"
        cells = [case, str(n), f"{sum(bool(r['detected']) for r in rs)}/{n}" if hidden else "–",
                 f"{sum(r['ambiguous_hidden'] for r in rs)}/{n}" if hidden else "–",
                 f"{max(errs):.1%}" if errs else "–", f"{sum(bool(r['false_positives']) for r in rs)}/{n}",
                 "–" if not hidden else f"{shrink[n // 2]:.2f}, {shrink[0]:.2f}"]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1000,1001,1002")
    ap.add_argument("--cases", default=",".join(["clean"] + EFFECTS))
    ap.add_argument("--out", default=str(Path(__file__).with_name("yo_held_out.json")))
    ap.add_argument("--merge", nargs="+", help="join the rows of these study outputs into --out")
    args = ap.parse_args()
    if args.merge:
        rows = [r for f in args.merge for r in json.loads(Path(f).read_text())]
    else:
        rows = []
        with tempfile.TemporaryDirectory() as tmp:
            for case in args.cases.split(","):
                for seed in (int(s) for s in args.seeds.split(",")):
                    rows.append(one(case, seed, Path(tmp)))
                    r = rows[-1]
                    print(f"yo {case} seed {seed}: named {r['named']} shrink {r['gap_shrink']:.2f}",
                          file=sys.stderr, flush=True)
                    Path(args.out).write_text(json.dumps(rows, indent=1, default=float))
    Path(args.out).write_text(json.dumps(rows, indent=1, default=float))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
