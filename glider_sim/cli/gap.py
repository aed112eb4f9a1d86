"""`glider-sim gap` and `glider-sim hindcast` (registered into glider_sim.cli.main by add_subcommands).

Run on its own: python -m glider_sim.cli.gap gap --measured PATH --vehicle PATH --out DIR
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

CALIBRATE_HELP = ("vehicle parameters fitted (MAP, with the priors of the vehicle file) before the search: "
                  "'auto' = every parameter with a prior that the data can identify, or a comma-separated "
                  "list "
                  "(see glider_sim.engine.priors.CALIBRATABLE: K_D0, K_L, neutral_volume_m3, "
                  "battery_neutral_position_m, cg_y_mm, ...)")
EXIT_DOES_NOT_FLY = 3    # `gap`: the (calibrated) model does not reproduce the flight; no effect was named
GAP_EPILOG = ("exit status: 0 the workflow ran and the model flies (verdict printed); 1 a run-time error; "
              "2 bad input (the file and field are named); 3 the calibrated model does not reproduce the "
              "measured depth rate or pitch within the data's noise (check trim, density and priors): no "
              "effect is named, --json gives \"flies\": false and the figures under \"flight\"")
CACHE_HELP = ("folder of the Slocum sensor-list cache (.cac) files; default: the first of cac/ beside the "
              "files, their own folder, ../cac and dbdreader's default folder that holds them all")


def _gap(args) -> int:
    from glider_sim.engine.priors import override_sd
    from glider_sim.engine.vehicle import load_vehicle
    from glider_sim.gap import report
    from glider_sim.gap.workflow import run_gap
    vehicle = load_vehicle(args.vehicle)
    vehicle.priors = override_sd(vehicle.priors, args.prior)
    result = run_gap(args.measured, vehicle, args.calibrate,
                     show_progress=not args.json and sys.stderr.isatty(), cache_dir=args.cache_dir)
    out = report.write(result, args.out, title=f"Model-gap report: {vehicle.name}")
    if args.json:
        print(json.dumps(out))
    else:
        print(result["verdict"])
        if result["calibration"]:
            print("calibration (MAP):")
            for line in report.calibration_lines(result["calibration"]):
                print("  " + line)
        for n in result["named_effects"]:
            ps = ", ".join(f"{k}={v:.4g}±{n['stderr'][k]:.2g}"
                           for k, v in n["params"].items() if k in n["stderr"])
            print(f"  {n['name']}: {ps} (ΔIC {n['evidence']['delta_ic']:.1f})")
        print("RMSE before: " + ", ".join(f"{c} {v:.3g}" for c, v in result["rmse_before"].items()))
        print("RMSE after:  " + ", ".join(f"{c} {v:.3g}" for c, v in result["rmse_after"].items()))
        print(f"gap shrink {100 * result['gap_shrink']:.0f}%; "
              f"{result['model_evaluations']} model evaluations "
              f"in {result['seconds']:.1f} s; report {out['report']}, vehicle {out['updated_vehicle']}")
    return 0 if result["flies"] else EXIT_DOES_NOT_FLY


def _hindcast(args) -> int:
    from glider_sim.engine.vehicle import load_vehicle
    from glider_sim.gap import hindcast as hc
    from glider_sim.gap.data import load_measured
    from glider_sim.gap.flight_model import hindcast_products
    from glider_sim.gap.measured import COLUMNS, write_table
    from glider_sim.gap.segment import segment
    vehicle = load_vehicle(args.vehicle)
    m = load_measured(args.measured, vehicle, args.cache_dir)
    ctx = hc.make_context(m, vehicle, segment(m))
    spec = hc.model_spec(vehicle, vehicle.effects)
    run = hc.simulate(ctx, spec, ctx.windows)
    products, sources = hindcast_products(m, vehicle)
    rows = hc.hindcast_table(ctx, run, spec, products)
    flight = Path(args.out).with_suffix(".flight.json")
    write_table(args.out, rows, {"vehicle": vehicle.name, "source": "glider_sim hindcast",
                                 "measured": str(args.measured),
                                 "note": "windows re-initialised from the measured depth and heading; "
                                         "speed_mps is the modelled speed through water; "
                                         "vertical_water_velocity_mps = -(measured - modelled depth rate), "
                                         "+ up",
                                 "flight columns": "; ".join(f"{c}: {s}"
                                                             for c, s in sources["columns"].items()),
                                 "flight model": flight.name}, COLUMNS + hc.FLIGHT_COLUMNS)
    flight.write_text(json.dumps(sources, indent=1))
    print(f"wrote {len(rows)} hindcast rows to {args.out}; flight columns from "
          f"{products.name if products else 'the 6-DOF run'} ({flight})")
    dives = hc.dive_currents(ctx, hc.position_basis(ctx, run), spec)
    if dives:
        path = Path(args.out).with_suffix(".dives.csv")
        write_table(path, dives, {"vehicle": vehicle.name, "source": "glider_sim hindcast",
                                  "note": "depth-averaged current per dive: (GPS displacement between the "
                                          "last fix before and the first after the dive - dead reckoning "
                                          "through the water) / time free; m_water_*: the glider's own"},
                    hc.DIVE_COLUMNS)
        print(f"wrote the depth-averaged current of {len(dives)} dives to {path}")
    else:
        print("no dive between two GPS fixes that the model flew through: no per-dive current")
    return 0


def add_subcommands(sub) -> None:
    """Register `gap` and `hindcast` on an argparse subparsers object."""
    p = sub.add_parser("gap", help="find and name the effect the model is missing, from measured data",
                       epilog=GAP_EPILOG)
    p.add_argument("--measured", required=True,
                   help="bag dir / .mcap, measured-data CSV, or Slocum .dbd/.ebd")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--out", required=True, help="directory for report.md, plots and vehicle_updated.yaml")
    p.add_argument("--calibrate", help=CALIBRATE_HELP)
    p.add_argument("--cache-dir", help=CACHE_HELP)
    p.add_argument("--prior", action="append", metavar="NAME=SD",
                   help="widen (or narrow) one prior of the vehicle file for this run: its 1σ in the "
                        "parameter's unit, a fraction for a lognormal prior; repeatable")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_gap)
    p = sub.add_parser("hindcast",
                       help="drive the model with the measured actuators; write a measured-data table")
    p.add_argument("--measured", required=True)
    p.add_argument("--vehicle", required=True)
    p.add_argument("--out", required=True, help="CSV file")
    p.add_argument("--cache-dir", help=CACHE_HELP)
    p.set_defaults(func=_hindcast)
