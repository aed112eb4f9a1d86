"""`glider-sim forecast`: an ensemble of a mission in an ocean forecast, run on Dask."""

from __future__ import annotations

import json
from pathlib import Path

from glider_sim.forecast.stats import DEFAULT_METHOD, METHODS

HELP = "ensemble forecast of a mission's surfacings in an ocean field (Dask): GeoJSON, plot, P(inside)"


def add_subcommand(sub) -> None:
    p = sub.add_parser("forecast", help=HELP, description=HELP)
    p.add_argument("--mission", help="mission YAML (config/missions/*.yaml)")
    p.add_argument("--slocum", metavar="MI", help="a Slocum .mi mission instead of --mission "
                   "(glider_sim.forecast.slocum)")
    p.add_argument("--from-dbd", help="--slocum: start at the last surfacing of this dbd segment (its fix, "
                   "time, m_water_vx/vy, water depth), instead of --start-lat/--start-lon/--start-time")
    p.add_argument("--water-depth", type=float, help="--slocum: level seabed depth, m")
    p.add_argument("--current", type=float, nargs=2, metavar=("EAST", "NORTH"), help="--slocum: current, m/s")
    p.add_argument("--start-lat", type=float, help="start position (the last GPS fix), deg N")
    p.add_argument("--start-lon", type=float, help="start position, deg E")
    p.add_argument(
        "--start-time",
        help="UTC start, ISO 8601 (default: the ocean block's start_time, else the "
        "first time in the current file)",
    )
    p.add_argument("--hours", type=float, required=True, help="forecast length [h]")
    p.add_argument("--members", type=int, default=20, help="ensemble size (default 20)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--ocean",
        help="YAML with an ocean: block (NetCDF currents, T/S, bathymetry, current_error); "
        "default: the mission's environment.ocean, else its analytic environment",
    )
    p.add_argument(
        "--vehicle",
        help="calibrated vehicle (vehicle_updated.yaml of glider-sim gap): flight "
        "parameters are drawn from its posterior",
    )
    p.add_argument(
        "--dive-currents",
        help="CSV of the last dives' depth-averaged currents (current_east_mps, "
        "current_north_mps): their spread sizes the current error",
    )
    p.add_argument(
        "--current-std", type=float, help="current error per component [m/s] (overrides the ocean block)"
    )
    p.add_argument("--cycles", type=int, help="override the mission's number of dive cycles")
    p.add_argument(
        "--scheduler",
        help="address of a running dask scheduler, e.g. tcp://HOST:8786 "
        "(default: a LocalCluster on this machine)",
    )
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: the CPU count)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--ellipse",
        choices=METHODS,
        default=DEFAULT_METHOD,
        help=f"95 %% ellipse method (default {DEFAULT_METHOD})",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_forecast)


def _forecast(args) -> int:
    if args.slocum:
        from glider_sim.forecast.slocum import run as slocum_forecast
        return slocum_forecast(args)
    if args.mission is None or args.start_lat is None or args.start_lon is None:
        print("error: forecast needs --mission, --start-lat and --start-lon (or --slocum)")
        return 2
    from glider_sim.config import ConfigError
    from glider_sim.forecast.ensemble import forecast
    from glider_sim.forecast.member import ForecastSetup, load_base, setup_paths
    from glider_sim.forecast.output import geojson, plot_plan_view, write_members_csv, write_summary
    from glider_sim.forecast.stats import surfacing_table

    if args.members < 1:
        raise ConfigError("--members", "members", f"must be >= 1, got {args.members}")
    if not args.hours > 0:
        raise ConfigError("--hours", "hours", f"must be > 0, got {args.hours}")
    setup = setup_paths(
        ForecastSetup(
            mission_path=args.mission,
            start_lat=args.start_lat,
            start_lon=args.start_lon,
            hours=args.hours,
            ocean_path=args.ocean,
            vehicle_path=args.vehicle,
            start_time=args.start_time,
            cycles=args.cycles,
            dive_currents=args.dive_currents,
            current_std_mps=args.current_std,
            seed=args.seed,
        )
    )
    base = load_base(setup)
    if base.error is None and not base.posterior:
        raise ConfigError(
            args.ocean or args.mission,
            "ocean.current_error",
            "no current error and no flight-parameter posterior: every member would be the same "
            "(give current_error in the ocean block, --current-std or --dive-currents)",
        )
    results, info = forecast(setup, args.members, args.scheduler, args.workers, progress=not args.no_progress)
    cfg = base.mission.config
    table = surfacing_table(results, cfg.circle_radius_m, args.ellipse)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info.update(
        {
            "mission": setup.mission_path,
            "ocean": setup.ocean_path,
            "vehicle": setup.vehicle_path,
            "start_lat": args.start_lat,
            "start_lon": args.start_lon,
            "hours": args.hours,
            "watch_circle": {
                "lat_deg": cfg.circle_lat_deg,
                "lon_deg": cfg.circle_lon_deg,
                "radius_m": cfg.circle_radius_m,
            },
            "ellipse_method": args.ellipse,
            "seed": args.seed,
        }
    )
    write_members_csv(out / "members.csv", results)
    (out / "surfacings.geojson").write_text(
        json.dumps(
            geojson(table, results, base.circle_frame, cfg.circle_radius_m, (args.start_lat, args.start_lon))
        )
    )
    write_summary(out / "summary.json", info, table, results)
    centre = base.env.to_local(cfg.circle_lat_deg, cfg.circle_lon_deg)
    plot_plan_view(
        out / "plan_view.png",
        table,
        results,
        base.env,
        centre,
        cfg.circle_radius_m,
        f"{args.members} members, {args.hours:g} h from {info['start_time_utc']}",
    )
    print(report(info, table, results, cfg.circle_radius_m))
    print(
        f"wrote {out / 'members.csv'}, {out / 'surfacings.geojson'}, {out / 'summary.json'}, "
        f"{out / 'plan_view.png'}"
    )
    return 0


def report(info: dict, table: list[dict], results: list[dict], radius_m: float) -> str:
    err = info["current_error"]
    lines = [
        f"forecast: {info['members']} members x {info['hours']:g} h of {Path(info['mission']).name} from "
        f"{info['start_lat']:.4f} N {info['start_lon']:.4f} E at {info['start_time_utc']}, on "
        f"{info['scheduler']} ({info['workers']} workers): {info['ensemble_s']:.0f} s",
        "current error: "
        + (
            f"{err['std_north_mps']:.3f}/{err['std_east_mps']:.3f} m/s (north/east), "
            f"{err['length_km']:g} km, {err['time_h']:g} h"
            if err
            else "none"
        )
        + "; flight parameters: "
        + (
            ", ".join(f"{k} ± {v['std']:.3g}" for k, v in info["posterior"].items())
            or "nominal (no posterior)"
        ),
        f"{'surfacing':>9} {'reached':>8}  {'time (UTC) earliest - latest':<33} {'mean dist':>9} "
        f"{'P(inside ' + format(radius_m, '.0f') + ' m)':>17}  95 % ellipse",
    ]
    for row in table:
        ell = row["ellipse"]
        shape = (
            f"{ell['semi_axes_m'][0]:.0f} x {ell['semi_axes_m'][1]:.0f} m, "
            f"major axis {ell['angle_deg']:.0f} deg"
            if ell
            else "-"
        )
        times = f"{min(row['time_utc'])[:16]} - {max(row['time_utc'])[11:16]}"
        lines.append(
            f"{row['k']:>9} {row['reached']:>4}/{row['members']:<3}  {times:<33} "
            f"{row['mean_distance_m'] / 1e3:7.2f} km {row['p_inside']:>17.2f}  {shape}"
        )
    failed = [r for r in results if r["status"] != "ok"]
    lines.append(
        f"failed members: {len(failed)}" + "".join(f"\n  member {r['member']}: {r['reason']}" for r in failed)
    )
    return "\n".join(lines)
