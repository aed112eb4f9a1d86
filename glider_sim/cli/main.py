"""`glider-sim` command line: steady, simulate, effects, mission, launch, replay, demo, gap, hindcast,
forecast."""
from __future__ import annotations

import argparse
import json
import sys
import time

from glider_sim.config import ConfigError


def _steady(args) -> int:
    from glider_sim.engine.steady import solve_steady
    from glider_sim.engine.vehicle import load_vehicle
    vehicle = load_vehicle(args.vehicle)
    battery = (args.battery_mm if args.battery_mm is not None
               else vehicle.battery_mm_for_cg_shift(args.cg_shift_mm))
    lateral = args.roll_mass_mm
    if vehicle.roll_mass is None and lateral:
        kwargs = {"battery_y_mm": lateral}        # no roll mass: the battery moves sideways (Tsukuyomi)
    else:
        kwargs = {"roll_mass_mm": lateral}
    result = solve_steady(vehicle, args.pump_cc, battery, wingtip_deg=args.wingtip_deg,
                          rudder_deg=args.rudder_deg, density=args.density, depth_m=args.depth_m, **kwargs)
    out = result.as_dict()
    out.update({"vehicle": vehicle.name, "pump_cc": args.pump_cc, "battery_mm": battery,
                "cg_shift_mm": battery * vehicle.battery.mass_kg / vehicle.total_mass})
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:22s} {value}")
    return 0


def _simulate(args) -> int:
    from glider_sim.engine.scenario import ScenarioRunner, load_scenario
    from glider_sim.engine.vehicle import load_vehicle
    from glider_sim.gap.measured import write_table
    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    scenario = load_scenario(args.scenario, vehicle)
    if args.seed is not None:
        scenario.seed = args.seed
    runner = ScenarioRunner(scenario).run()
    write_table(args.out, runner.rows, {"vehicle": scenario.vehicle.name, "source": "glider_sim simulate",
                                        "scenario": args.scenario,
                                        "origin_lat_deg": scenario.environment.origin_lat_deg,
                                        "origin_lon_deg": scenario.environment.origin_lon_deg})
    print(f"wrote {len(runner.rows)} rows, {runner.sim.t:.0f} s simulated, to {args.out}")
    return 0


def _effects(args) -> int:
    from glider_sim.engine.effects import REGISTRY, REQUIRED
    for spec in REGISTRY.values():
        params = ", ".join(p if d.default is REQUIRED else f"{p}={d.default}" for p, d in spec.params.items())
        print(f"{spec.name}: {{{params}}}\n    {spec.doc}")
    return 0


def summarize(runner, wall_s: float) -> str:
    sim = runner.sim
    lines = [f"vehicle {sim.vehicle.name}: {sim.t / 3600:.2f} h simulated in {wall_s:.2f} s "
             f"({sim.t / max(wall_s, 1e-9):,.0f}x real time)",
             f"{'t [h]':>7} {'event':<8} {'depth [m]':>9}"]
    for t, name, depth in runner.events:
        lines.append(f"{t / 3600:7.2f} {name:<8} {depth:9.1f}")
    rows = runner.rows
    lines.append(f"landings: {int(sim.info[0])}, last touchdown descent rate "
                 f"{sim.touchdown_vertical_speed:.3f} m/s")
    lines.append(f"max depth {max(r['depth_m'] for r in rows):.1f} m; final position "
                 f"north {rows[-1]['north_m']:.0f} m, east {rows[-1]['east_m']:.0f} m")
    fixes = sum(1 for r in rows if r.get("lat_deg") is not None)
    energy = sum(a.energy_j for a in sim.actuators.values())
    lines.append(f"GPS fixes logged: {fixes}; actuator energy {energy / 3.6e6 * 1000:.1f} Wh")
    return "\n".join(lines)


def _scenario_demo(args) -> int:
    from glider_sim.engine.scenario import ScenarioRunner, load_scenario
    from glider_sim.engine.vehicle import config_path
    from glider_sim.gap.measured import write_table
    path = args.scenario or config_path("scenarios/virtual_mooring_24h.yaml")
    scenario = load_scenario(path)
    ScenarioRunner(scenario, record=False).sim.step(1.0)     # load/compile the numba kernel first
    start = time.perf_counter()
    runner = ScenarioRunner(scenario).run()
    wall = time.perf_counter() - start
    print(summarize(runner, wall))
    if args.table:
        write_table(args.table, runner.rows, {"vehicle": scenario.vehicle.name, "scenario": str(path)})
        print(f"table written to {args.table}")
    return 0


def _mission_report(track, mission, out_dir) -> None:
    from glider_control import report
    print(report.summary(track, mission.config))
    for png in report.plot(track, mission.config, out_dir):
        print(f"plot: {png}")


def _mission(args) -> int:
    """The mission controller on the engine (no ROS): summary and plots; --slocum flies a Slocum .mi file."""
    if args.slocum:
        from glider_sim.cli import slocum as slocum_cli
        return slocum_cli.run(args)
    if not args.config:
        print("error: mission needs --config YAML or --slocum MI")
        return 2
    from glider_control import report
    from glider_control.config import load_mission
    from glider_control.runner import MissionRunner
    mission = load_mission(args.config)
    if args.seed is not None:
        mission.scenario.seed = args.seed
    start = time.perf_counter()
    period = args.table_period_s or mission.scenario.output_period_s
    runner = MissionRunner(mission, table_period_s=period if args.table else None).run()
    wall = time.perf_counter() - start
    print(f"{mission.scenario.vehicle.name}: {runner.sim.t / 3600:.2f} h simulated on the engine "
          f"in {wall:.1f} s")
    _mission_report(report.from_runner(runner), mission, args.out)
    if args.table:
        from glider_sim.gap.measured import write_table
        from glider_sim.gap.synthetic import readings
        env = mission.scenario.environment
        write_table(args.table, readings(runner.table), {"vehicle": mission.scenario.vehicle.name,
                                               "source": "glider_sim mission", "mission": args.config,
                                               "origin_lat_deg": env.origin_lat_deg,
                                               "origin_lon_deg": env.origin_lon_deg})
        fixes = sum(1 for row in runner.table if "lat_deg" in row)
        print(f"table: {len(runner.table)} rows (every {period:g} s and at each of {fixes} GPS fixes) "
              f"in {args.table}")
    return 0 if not runner.controller.reason else 1


def _demo(args) -> int:
    """The default virtual mooring through the ROS 2 graph: bag, summary, plots."""
    from pathlib import Path

    from glider_control import report
    from glider_control.config import load_mission
    from glider_sim.engine.vehicle import config_path
    from glider_sim.ros.launcher import launch, scenario_from_params
    if args.scenario:
        return _scenario_demo(args)
    params = config_path("ros/mission.params.yaml")
    out = Path(args.out)
    bag = out / "bag"
    if bag.exists():
        import shutil
        shutil.rmtree(bag)
        shutil.rmtree(out / "bag_logs", ignore_errors=True)
    mission = load_mission(scenario_from_params(params))
    print(f"running {mission.scenario.source} through the ROS 2 graph (one process per node) ...", flush=True)
    result = launch(params, bag, timeout_s=args.timeout)
    track = report.from_bag(bag, mission.config, mission.scenario.environment)
    sim_s = track.t[-1] if track.t else 0.0
    print(f"graph ran {sim_s / 3600:.2f} h of sim time in {result['wall_s']:.0f} s wall "
          f"({sim_s / max(result['wall_s'], 1e-9):.0f}x real time); bag {bag}")
    _mission_report(track, mission, out)
    return _launch_code(result)


def _launch_code(result: dict) -> int:
    """1, with each failed node's log tail on stderr, if a node of the graph did not exit cleanly."""
    from glider_sim.ros.launcher import failed_nodes
    failed = failed_nodes(result)
    if failed:
        print(failed, file=sys.stderr)
    return 1 if failed else 0


def _launch(args) -> int:
    from glider_sim.ros.launcher import launch
    result = launch(args.config, args.out, single_process=args.single_process, timeout_s=args.timeout,
                    fleet=args.fleet)
    from glider_msgs_py.bag import bag_topics, read_bag
    messages = read_bag(args.out)
    topics = bag_topics(args.out)
    sim_s = max((m[2] for m in messages), default=0) / 1e9
    print(f"graph ran {sim_s:.0f} s of sim time in {result['wall_s']:.1f} s wall "
          f"({sim_s / max(result['wall_s'], 1e-9):.0f}x real time); exit codes {result['exit_codes']}")
    print(f"bag {args.out}: {len(messages)} messages on {len(topics)} topics (logs in {result['logs']})")
    return _launch_code(result)


def _replay(args) -> int:
    from glider_sim.ros.launcher import replay
    return replay(args.bag, args.rate)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="glider-sim", description="Underwater glider simulator")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("steady", help="solve the steady glide or spiral directly")
    p.add_argument("--vehicle", required=True)
    p.add_argument("--pump-cc", type=float, required=True, help="displacement vs neutral, + = buoyant")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--battery-mm", type=float, help="battery offset from neutral, + = forward")
    g.add_argument("--cg-shift-mm", type=float, help="resulting whole-vehicle CG shift, + = forward")
    p.add_argument("--roll-mass-mm", type=float, default=0.0,
                   help="roll mass (or lateral battery) + = starboard")
    p.add_argument("--wingtip-deg", type=float, default=0.0, help="wingtip deflection, + rolls to starboard")
    p.add_argument("--rudder-deg", type=float, default=0.0, help="rudder deflection, + turns to starboard")
    p.add_argument("--density", type=float, default=None, help="water density (default: vehicle reference)")
    p.add_argument("--depth-m", type=float, default=50.0)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_steady)
    p = sub.add_parser("simulate", help="run an actuator-schedule scenario and write a measured-data table "
                                        "(CSV); a mission file goes to `glider-sim mission`")
    p.add_argument("--vehicle", help="override the scenario's vehicle")
    p.add_argument("--scenario", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--seed", type=int)
    p.set_defaults(func=_simulate)
    p = sub.add_parser("effects", help="list the effect library")
    p.set_defaults(func=_effects)
    p = sub.add_parser("launch", help="run the ROS 2 node graph and record a bag")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--config", help="ROS 2 params YAML (config/ros/graph.params.yaml)")
    g.add_argument("--fleet", help="fleet YAML: several gliders, a namespace each (config/fleets/*.yaml)")
    p.add_argument("--out", required=True, help="bag directory to create")
    p.add_argument("--single-process", action="store_true")
    p.add_argument("--timeout", type=float, default=None, help="wall-clock limit [s]")
    p.set_defaults(func=_launch)
    p = sub.add_parser("replay", help="replay a recorded bag onto the topics")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="playback rate; 0 = as fast as possible")
    p.set_defaults(func=_replay)
    p = sub.add_parser("mission",
                       help="run a mission (config/missions/*.yaml, or a Slocum .mi with --slocum) on the "
                            "engine: summary and plots")
    p.add_argument("--config", help="mission YAML")
    p.add_argument("--out", default="mission_out", help="folder for the plots")
    p.add_argument("--table", help="also write the measured-data table (CSV) of what the controller "
                                   "received: sensor readings, reported actuators, every GPS fix (for "
                                   "`glider-sim gap`)")
    p.add_argument("--table-period-s", type=float, help="row interval of --table (default: output_period_s)")
    p.add_argument("--seed", type=int, help="sensor-noise seed (default: the mission file's)")
    from glider_sim.cli.slocum import add_arguments as slocum_arguments
    slocum_arguments(p)
    p.set_defaults(func=_mission)
    p = sub.add_parser("demo",
                       help="run the default virtual mooring through the ROS 2 graph: bag, summary, plots")
    p.add_argument("--out", default="demo_out", help="folder for the bag and the plots")
    p.add_argument("--timeout", type=float, default=1800.0, help="wall-clock limit [s]")
    p.add_argument("--scenario", help="instead: run this actuator-schedule scenario on the engine")
    p.add_argument("--table", help="with --scenario: write its measured-data table (CSV) here")
    p.set_defaults(func=_demo)
    from glider_sim.cli.gap import add_subcommands as gap_subcommands
    gap_subcommands(sub)                             # gap, hindcast
    from glider_sim.cli.bag import add_subcommands as bag_subcommands
    bag_subcommands(sub)                             # bag info, bag repair
    from glider_sim.cli.forecast import add_subcommand as forecast_subcommand
    forecast_subcommand(sub)                         # forecast
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
