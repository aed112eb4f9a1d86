"""`glider-sim mission --slocum FILE.mi`: fly a Slocum mission on the engine, write OUT/flight.csv with the
dbd names, a depth-profile and a plan-view plot; with --replay, the hindcast of a real segment and its
comparison with the real file (OUT/comparison.json and .md)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from glider_control.slocum.reader import MissionError, ddmm_to_deg, read_mission
from glider_control.slocum.run import SlocumRun, Start, epoch_seconds, write_flight
from glider_sim.gap.slocum_replay import compare, replay_start

DR_RESET_M = 50.0      # a dead-reckoning step longer than this in one cycle is a reset to a fix


def add_arguments(p) -> None:
    p.add_argument("--slocum", metavar="MI", help="a Slocum .mi mission (its .ma files in ../mafiles)")
    p.add_argument("--vehicle", default="slocum_g2_shallow.yaml", help="vehicle YAML (--slocum)")
    p.add_argument("--start-lat", type=float, help="start fix, deg (--slocum)")
    p.add_argument("--start-lon", type=float, help="start fix, deg (--slocum)")
    p.add_argument("--start-time", help="start time, ISO 8601 UTC (--slocum)")
    p.add_argument("--hours", type=float, default=3.0, help="hours to fly (--slocum without --replay)")
    p.add_argument("--water-depth", type=float, help="level seabed depth, m (--slocum; default: none)")
    p.add_argument("--current", type=float, nargs=2, metavar=("EAST", "NORTH"), default=(0.0, 0.0),
                   help="depth-averaged current of the sea, m/s, also the glider's m_water_vx/vy (--slocum)")
    p.add_argument("--replay", metavar="DBD", help="fly from this real segment's first fix and time, for "
                   "its duration, in its water; write a comparison with it "
                   "(e.g. 'dbd/comet-2019-222-02-156.[de]bd')")
    p.add_argument("--case", choices=("hindcast", "forecast"), default="hindcast",
                   help="--replay: the sea current is the segment's own estimate (hindcast) or the one the "
                        "glider had at its start (forecast)")
    p.add_argument("--trim-from", metavar="DBD", help="estimate the vehicle's trim (neutral volume, K_D0, "
                   "battery neutral; glider_sim.gap.flight_model.estimate_trim) on these real files and fly "
                   "with it (e.g. another segment's 'dbd/comet-2019-218-00-034.[de]bd', for a held-out "
                   "hindcast)")




def run(args) -> int:
    from glider_sim.engine.vehicle import config_path, load_vehicle
    vehicle_path = Path(args.vehicle)
    vehicle = load_vehicle(vehicle_path if vehicle_path.exists()
                           else config_path(f"vehicles/{vehicle_path.name}"))
    trim = None
    if args.trim_from:
        vehicle, trim = trimmed_vehicle(vehicle, args.trim_from)
        print(f"trim from {args.trim_from}: " + ", ".join(f"{k} {v:.6g}" for k, v in trim.items()))
    try:
        mission = read_mission(args.slocum)
    except MissionError as exc:
        print(f"error: {exc}")
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    real = None
    if args.replay:
        start, real, duration = replay_start(mission, args.replay, args.case)
        hours, extra = duration / 3600.0, 1.0
    else:
        missing = [n for n in ("start_lat", "start_lon", "start_time") if getattr(args, n) is None]
        if missing:
            print("error: --slocum needs " + ", ".join("--" + n.replace("_", "-") for n in missing)
                  + " (or --replay)")
            return 2
        start = Start(t0=epoch_seconds(args.start_time), lat=args.start_lat, lon=args.start_lon,
                      current=tuple(args.current), water_v=tuple(args.current),
                      water_depth_m=args.water_depth)
        hours, extra = args.hours, 0.0
    runner = SlocumRun(mission, vehicle, start).run(hours, extra)
    write_flight(out / "flight.csv", runner.rows, runner.columns,
                 {"vehicle": vehicle.name, "source": "glider_sim slocum mission", "mission": args.slocum,
                  "start_lat_deg": start.lat, "start_lon_deg": start.lon})
    print(f"{mission.path}: {runner.sim.t / 3600:.2f} h flown on the engine, {len(runner.rows)} cycles; "
          f"{runner.ctl.done or 'mission running at the end'}")
    print(f"table: {out / 'flight.csv'}")
    for png in plot(runner.rows, real, out):
        print(f"plot: {png}")
    if real is not None:
        result = compare(real, runner.rows, start)
        keys = ("t0", "lat", "lon", "current", "water_v", "water_depth_m", "initial_wpt",
                "cycle_start", "avg_speed")
        result.update({"segment": args.replay, "case": args.case, "mission": args.slocum,
                       "start": {k: getattr(start, k) for k in keys},
                       "trim_from": args.trim_from, "trim": trim})
        (out / "comparison.json").write_text(json.dumps(result, indent=1, default=float))
        (out / "comparison.md").write_text(table_md([(Path(args.replay).name, result)]))
        print((out / "comparison.md").read_text())
    return 0


def trimmed_vehicle(vehicle, pattern: str):
    """`vehicle` with the trim estimated on the real files `pattern` written in (Trim.apply), and the
    trim's values (CALIBRATABLE names)."""
    from glider_sim.gap.data import load_measured
    from glider_sim.gap.flight_model import estimate_trim
    trim = estimate_trim(load_measured(pattern, vehicle), vehicle)
    return trim.apply(vehicle), {k: float(v) for k, v in trim.values.items()}


def _row_text(name, res) -> list[str]:
    r, s = res["real"], res["sim"]
    def f(v, p=1):
        return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{p}f}"
    err = res.get("surfacing_error_m")
    return [name, f"{r['turns']} / {s['turns']}", f"{f(r['bottom_m'])} / {f(s['bottom_m'])}",
            f"{f(r['top_m'])} / {f(s['top_m'])}", f"{f(r['dive_s'], 0)} / {f(s['dive_s'], 0)}",
            f"{f(r['climb_s'], 0)} / {f(s['climb_s'], 0)}",
            f"{f(r['underwater_s'] / 60, 1)} / {f(s['underwater_s'] / 60, 1)}",
            f"{f(r['heading_err_deg'])} / {f(s['heading_err_deg'])}",
            "n/a" if err is None else f"{err:.0f} m = {100 * res['surfacing_error_fraction']:.0f} % of "
                                      f"{res['distance_made_good_m']:.0f} m"]


def table_md(results: list[tuple[str, dict]]) -> str:
    head = ["segment", "turns", "bottom turn m", "top turn m", "dive s", "climb s", "underwater min",
            "rms heading - c_heading deg", "surfacing error"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_row_text(n, r)) + " |" for n, r in results]
    return "\n".join(lines) + "\n\nEach cell: real / simulated.\n"


def plot(rows: list[dict], real: dict | None, out: Path) -> list[Path]:
    """depth_profile.png (depth against time) and plan_view.png (dead reckoning, the true track and the
    fixes), with the real flight beside the simulated one when there is one."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t0 = rows[0]["m_present_time"]
    t = (np.array([r["m_present_time"] for r in rows]) - t0) / 3600.0
    fig, ax = plt.subplots(figsize=(10, 4))
    if real is not None:
        ax.plot((real["m_present_time"] - t0) / 3600.0, real["m_depth"], color="0.5", lw=1,
                label="real (dbd)")
    ax.plot(t, [r["m_depth"] for r in rows], color="C0", lw=1, label="simulated")
    ax.invert_yaxis()
    ax.set(xlabel="hours since start", ylabel="m_depth (m)", title="depth profile")
    ax.legend(loc="lower right")
    paths = [out / "depth_profile.png"]
    fig.savefig(paths[0], dpi=110, bbox_inches="tight")
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 6))
    def conv(k):
        return np.array([ddmm_to_deg(r[k]) if math.isfinite(r[k]) else np.nan for r in rows])
    ax.plot(conv("x_true_lon"), conv("x_true_lat"), color="C0", lw=1, label="simulated (true)")
    dr_lat, dr_lon = conv("m_lat"), conv("m_lon")
    x, y = np.array([r["m_x_lmc"] for r in rows]), np.array([r["m_y_lmc"] for r in rows])
    reset = np.r_[False, np.hypot(np.diff(x), np.diff(y)) > DR_RESET_M]   # a fix restarted the reckoning
    dr_lat[reset], dr_lon[reset] = np.nan, np.nan
    ax.plot(dr_lon, dr_lat, color="C0", lw=0.8, ls="--", label="simulated dead reckoning")
    ax.plot(conv("m_gps_lon"), conv("m_gps_lat"), "o", color="C0", ms=3, label="simulated fixes")
    if real is not None:
        _, lat, lon = real["fixes"]
        ax.plot(lon, lat, "s", color="0.3", ms=3, label="real fixes")
    ax.set(xlabel="longitude (deg)", ylabel="latitude (deg)", title="plan view")
    ax.set_aspect(1.0 / max(math.cos(math.radians(rows[0].get("x_true_lat", 0) / 100.0)), 0.1))
    ax.legend(fontsize=8)
    paths.append(out / "plan_view.png")
    fig.savefig(paths[1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return paths
