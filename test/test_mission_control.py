"""The virtual-mooring controller on the engine: state sequence, soft landing, station keeping,
faults, steady-glide control quality and config validation."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from glider_control.config import load_mission
from glider_control.guidance import FlightModel, course_to
from glider_control.mission import MissionController, Observation, State
from glider_control.pid import Pid, PidGains
from glider_control.runner import Fault, MissionRunner
from glider_sim.config import ConfigError
from glider_sim.engine.steady import solve_steady
from glider_sim.engine.vehicle import config_path, load_vehicle

MOORING = config_path("missions/virtual_mooring.yaml")
SLOCUM = config_path("missions/slocum_mooring.yaml")
CYCLE = ["DIVE", "BRAKE", "SLEEP", "ASCEND", "SURFACE"]


def variant(tmp_path: Path, base: Path, edit, vehicle_edit=None, name="mission.yaml"):
    """A copy of a mission file with `edit(data)` applied (and `vehicle_edit(vehicle_data)`)."""
    data = yaml.safe_load(base.read_text())
    vehicle = yaml.safe_load(config_path(f"vehicles/{data['vehicle']}").read_text())
    if vehicle_edit is not None:
        vehicle_edit(vehicle)
    (tmp_path / "vehicle.yaml").write_text(yaml.safe_dump(vehicle))
    data["vehicle"] = str(tmp_path / "vehicle.yaml")
    edit(data)
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def states(runner: MissionRunner) -> list[str]:
    return [e["state"] for e in runner.controller.events if e["transition"]]


@pytest.fixture(scope="module")
def default_run():
    return MissionRunner(load_mission(MOORING)).run()


# ---- the default mission ------------------------------------------------------------------
@pytest.mark.slow
def test_default_mission_goes_through_every_state_in_order(default_run):
    assert states(default_run) == ["PRE_DIVE"] + CYCLE * 2 + ["COMPLETE"]
    ctl = default_run.controller
    assert ctl.cycle == 2 and ctl.reason == ""
    brakes = [e for e in ctl.events if e["state"] == "BRAKE"]
    # brake depth from the seabed depth and the descent rate; Nakamura Fig. 36 brakes at 2677 m
    assert all(2600 < e["depth_m"] < 2700 for e in brakes)
    sleeps = [e for e in ctl.events if e["state"] == "SLEEP"]
    ascents = [e for e in ctl.events if e["state"] == "ASCEND"]
    assert [a["t"] - s["t"] for s, a in zip(sleeps, ascents)] == pytest.approx([7200.0, 7200.0], abs=1.0)
    assert all(s["inside"] for s in ctl.surfacings)


@pytest.mark.slow
def test_braked_landing_is_softer_than_an_unbraked_one(default_run, tmp_path):
    def no_brake(d):
        d["mission"]["cycles"] = 1
        brake = d["mission"]["states"]["brake"]
        brake.update(pump_cc=-1000.0, battery_mm=12.0)           # keep diving as before
    unbraked = MissionRunner(load_mission(variant(tmp_path, MOORING,
                                                  no_brake))).run(max_duration_s=8 * 3600.0)
    assert len(default_run.touchdown_speeds) == 2 and len(unbraked.touchdown_speeds) == 1
    hard = unbraked.touchdown_speeds[0]
    assert hard == pytest.approx(0.45, abs=0.05)                 # the steady -1 L, +12 mm descent rate
    assert all(0.0 < v < 0.2 * hard for v in default_run.touchdown_speeds)


@pytest.mark.slow
def test_energy_is_accounted_per_phase_and_sleep_is_frugal(default_run):
    energy = default_run.controller.energy_j
    assert set(CYCLE) | {"PRE_DIVE"} <= set(energy)
    sleep_s = 2 * 7200.0
    cfg = default_run.controller.cfg
    assert energy["SLEEP"] >= cfg.sleep_hotel_w * sleep_s
    # pumping 2 L against 300 bar each ascent costs more than the whole dive (valve only)
    assert energy["ASCEND"] > 10 * energy["DIVE"]


# ---- station keeping ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def station_keeping(tmp_path_factory):
    out = {}
    for gps in (True, False):
        def edit(d, gps=gps):
            d["mission"]["cycles"] = 5
            d["mission"]["guidance"]["gps_correction"] = gps
            d["environment"]["current"] = {"kind": "uniform", "north_mps": -0.1, "east_mps": 0.1732}
        path = variant(tmp_path_factory.mktemp(f"gps{gps}"), MOORING, edit)
        out[gps] = MissionRunner(load_mission(path)).run().controller
    return out


@pytest.mark.slow
def test_gps_correction_keeps_four_of_five_surfacings_in_the_watch_circle(station_keeping):
    ctl = station_keeping[True]
    surfacings = [s for s in ctl.surfacings if s["cycle"] > 0]
    assert len(surfacings) == 5
    print("with GPS correction, distances m:", [round(s["distance_m"]) for s in surfacings])
    assert sum(s["inside"] for s in surfacings) >= 4
    # the estimate converges on the true 0.2 m/s current (heading 120 deg)
    assert math.hypot(ctl.dr.current_north_mps + 0.1, ctl.dr.current_east_mps - 0.1732) < 0.03


@pytest.mark.slow
def test_without_gps_correction_the_vehicle_drifts_out(station_keeping):
    surfacings = [s for s in station_keeping[False].surfacings if s["cycle"] > 0]
    distances = [s["distance_m"] for s in surfacings]
    print("without GPS correction, distances m:", [round(d) for d in distances])
    assert sum(s["inside"] for s in surfacings) <= 1
    assert distances[-1] > 5 * 1500.0 and np.all(np.diff(distances) > 0)


# ---- faults -----------------------------------------------------------------------------------------
def _env_seabed(depth):
    def edit(d):
        d["environment"]["seabed"] = {"kind": "constant", "depth_m": depth}
    return edit


def _density_layer(d):
    # a 10 kg/m^3 denser layer below 1500 m: the -1 L vehicle floats on it (no vertical progress)
    d["environment"]["density"] = {"kind": "table", "depth_m": [0, 1499, 1501, 3000],
                                   "density_kgm3": [1025.0, 1025.0, 1035.0, 1035.0]}


def _timeout(d):
    d["mission"]["limits"]["mission_timeout_s"] = 3600.0


FAULT_CASES = {
    "pump_fault": (MOORING, [Fault("pump_stuck", depth_m=1000.0)], None),
    "battery_fault": (MOORING, [Fault("battery_stuck", depth_m=1000.0)], None),
    "roll_mass_fault": (MOORING, [Fault("roll_mass_stuck", depth_m=1000.0)], None),
    # open loop, a stuck stepper shows only once a turn is needed: stuck as the dive turns onto course
    "wingtip_fault": (SLOCUM, [Fault("wingtip_stuck", depth_m=5.0)], None),
    "sensor_lost:depth": (MOORING, [Fault("sensor_lost", depth_m=1000.0)], None),
    "leak": (MOORING, [Fault("leak", depth_m=1000.0)], None),
    "abort_requested": (MOORING, [Fault("abort", depth_m=1000.0)], None),
    # the oil bladder loses 1.5 L over a seabed deeper than charted: it sinks past the rating
    "depth_limit": (MOORING, [Fault("bladder_loss", depth_m=1000.0, cc=1500.0)], _env_seabed(3500.0)),
    "no_vertical_progress": (MOORING, [], _density_layer),
    "mission_timeout": (MOORING, [], _timeout),
}


@pytest.mark.slow
@pytest.mark.parametrize("reason", list(FAULT_CASES))
def test_every_fault_ends_in_an_emergency_ascent_at_the_surface(reason, tmp_path):
    base, faults, edit = FAULT_CASES[reason]
    path = variant(tmp_path, base, edit or (lambda d: None))
    runner = MissionRunner(load_mission(path), faults=faults).run()
    ctl = runner.controller
    assert ctl.state == State.EMERGENCY and ctl.reason == reason
    assert ctl.done, "the emergency ascent did not reach the surface"
    assert runner.sim.x[2] < 2.0                                    # truly at the surface
    emergency = next(e for e in ctl.events if e["state"] == State.EMERGENCY)
    assert states(runner)[:2] == ["PRE_DIVE", "DIVE"] and emergency["note"] == reason
    assert ctl.diagnostics()["reason"] == reason


@pytest.mark.slow
def test_a_stuck_pump_is_survived_by_the_drop_weight(tmp_path):
    runner = MissionRunner(load_mission(MOORING), faults=[Fault("pump_stuck", depth_m=1000.0)]).run()
    notes = [e["note"] for e in runner.controller.events]
    assert "drop weight released" in notes and runner.controller.done


# ---- control quality -----------------------------------------------------------------------------
def _steady_glide(tmp_path, base, course, y_mm):
    """One cycle on a fixed course, starting 60 deg off it, with a lateral CG offset and sensor noise."""
    def edit(d):
        d["mission"]["cycles"] = 1
        d["mission"]["guidance"]["course_deg"] = course
        d["environment"]["current"] = {"kind": "uniform", "north_mps": 0.0, "east_mps": 0.0}
        d["initial"]["heading_deg"] = course - 60.0

    def vehicle_edit(v):
        v["effects"] = {"cg_lateral_offset": {"y_mm": y_mm}}
        v["sensors"] = {"imu": {"noise_std": 0.002}, "compass": {"noise_std": 0.01},
                        "pressure": {"noise_std": 0.01}}
    mission = load_mission(variant(tmp_path, base, edit, vehicle_edit))
    return mission, MissionRunner(mission, output_period_s=1.0).run()


@pytest.mark.slow
@pytest.mark.parametrize("base, y_mm", [(MOORING, 0.2), (SLOCUM, 0.3)], ids=["tsukuyomi", "slocum"])
def test_pitch_and_heading_settle_in_steady_glide(base, y_mm, tmp_path):
    course = 45.0
    mission, runner = _steady_glide(tmp_path, base, course, y_mm)
    seabed = mission.config.seabed_depth_m
    for state, leg in (("DIVE", mission.config.dive), ("ASCEND", mission.config.climb)):
        rows = [r for r in runner.rows
                if r["state"] == state and 0.4 * seabed <= r["depth_m"] <= 0.9 * seabed]
        assert len(rows) > 200
        pitch_err = np.array([r["pitch_deg"] - leg.pitch_deg for r in rows])
        heading_err = np.array([(r["heading_deg"] - course + 180.0) % 360.0 - 180.0 for r in rows])
        assert np.max(np.abs(pitch_err)) < 2.0, state
        assert np.max(np.abs(heading_err)) < 10.0, state
        # no limit cycle: the attitude does not oscillate about its set point
        assert pitch_err.std() < 0.5 and heading_err.std() < 3.0, state


def test_turn_signs_in_the_configs_match_the_steady_turns():
    """The heading loop's sign (turn direction per + roll) equals the steady spiral's."""
    for path, act in ((MOORING, "battery_y_mm"), (SLOCUM, "wingtip_deg")):
        mission = load_mission(path)
        v, cfg = mission.scenario.vehicle, mission.config
        for leg, sign in ((cfg.dive, cfg.turn_sign_dive), (cfg.climb, cfg.turn_sign_climb)):
            r = solve_steady(v, leg.pump_cc, leg.battery_mm, density=v.reference_density, **{act: 2.0})
            assert r.roll_deg > 0 and math.copysign(1.0, r.turn_rate_deg_s) == sign


def test_dead_reckoning_flight_model_matches_the_steady_solver():
    v = load_vehicle(config_path("vehicles/tsukuyomi.yaml"))
    h = v.raw["hydrodynamics"]
    model = FlightModel(h["K_D0"], h["K_D"], h["K_L"])
    for pump, battery in ((-1000.0, 12.0), (-1000.0, 0.0), (1000.0, -12.0)):
        r = solve_steady(v, pump, battery, density=1025.0)
        speed = model.horizontal_speed(r.vertical_speed_mps, math.radians(r.pitch_deg))
        assert speed == pytest.approx(r.horizontal_speed_mps, rel=0.02)


# ---- building blocks ---------------------------------------------------------------------------------
def test_crab_angle_into_a_cross_current():
    # target due north, current 0.2 m/s toward east, 0.4 m/s through the water: crab 30 deg to port
    heading = course_to(0.0, 0.0, 1000.0, 0.0, 0.0, 0.2, 0.4)
    assert math.degrees(heading) == pytest.approx(330.0)


def test_pid_anti_windup_rate_limit_and_deadband():
    pid = Pid(PidGains(kp=1.0, ki=0.1, out_min=-5.0, out_max=5.0, rate_limit=2.0, deadband=0.5))
    out = [pid.update(10.0, 0.0, 1.0) for _ in range(50)]
    assert out[:3] == [5.0, 5.0, 5.0]                       # the first command jumps (nothing sent yet)
    assert pid.integral == 0.0                              # saturated: the integrator did not wind up
    assert pid.update(0.0, 0.0, 1.0) == 3.0                 # back at 2 units/s, not at once
    held = pid.command
    assert pid.update(0.0, 0.0, 1.0) == held - 2.0
    pid2 = Pid(PidGains(kp=1.0, deadband=0.5))
    pid2.update(1.0, 0.0, 1.0)
    assert pid2.update(1.3, 0.0, 1.0) == 1.0                # a 0.3 change is held back by the deadband
    assert pid2.update(1.6, 0.0, 1.0) == 1.6


@pytest.mark.slow
def test_changes_apply_between_cycles_and_pause_holds_at_the_surface(tmp_path):
    runner = MissionRunner(load_mission(MOORING))
    ctl = runner.controller
    ctl.request_change("sleep_s", 3600.0)
    ctl.request_change("cycles", 1)
    runner.run()
    sleep = next(e for e in ctl.events if e["state"] == "SLEEP")
    ascend = next(e for e in ctl.events if e["state"] == "ASCEND")
    assert ascend["t"] - sleep["t"] == pytest.approx(3600.0, abs=1.0)
    assert states(runner) == ["PRE_DIVE"] + CYCLE + ["COMPLETE"]
    with pytest.raises(ValueError, match="circle_radius_m"):
        ctl.request_change("circle_radius_m", 0.0)
    with pytest.raises(ValueError, match="max_depth_m"):
        ctl.request_change("max_depth_m", 5000.0)

    paused = MissionRunner(load_mission(MOORING))
    paused.controller.pause_at_surface()
    paused.run(max_duration_s=12 * 3600.0)
    assert states(paused) == ["PRE_DIVE"] and not paused.controller.done
    assert paused.controller.start() == (True, "resuming")
    assert paused.controller.start() == (False, "already running (PRE_DIVE)")
    assert paused.controller.abort() == (True, "aborting: abort_requested")
    assert paused.controller.abort() == (False, "nothing to abort (EMERGENCY_ASCENT)")


@pytest.mark.slow
def test_a_watch_circle_moved_before_the_dive_is_where_the_vehicle_goes():
    """The circle's centre changed 2.2 km north (as `ros2 param set` or a fleet's per-glider
    parameter does): the dead reckoning is re-expressed about the new centre, so the vehicle heads
    there and surfaces inside the new circle, not the old one."""
    runner = MissionRunner(load_mission(MOORING))
    ctl = runner.controller
    ctl.request_change("circle_lat_deg", 34.02)
    ctl.request_change("cycles", 1)
    ctl.request_change("sleep_s", 600.0)
    runner.run()
    last = ctl.surfacings[-1]
    assert last["distance_m"] < ctl.cfg.circle_radius_m           # about the new centre
    north_of_old = last["north_m"] + 0.02 * math.pi / 180 * 6_371_000.0
    assert north_of_old > 1000.0                                   # and well away from the old one


def test_controller_rejects_nothing_it_cannot_see():
    """Missing readings are NaN, not exceptions: the controller keeps running and times them out."""
    mission = load_mission(MOORING)
    ctl = MissionController(mission.config, mission.scenario.vehicle)
    for t in range(0, 120):
        ctl.update(Observation(t=float(t)))
    assert ctl.state == State.EMERGENCY and ctl.reason.startswith("sensor_lost")


# ---- configuration errors ---------------------------------------------------------------------------
BAD = {
    "mission.states.hover": lambda d: d["mission"]["states"].update(hover={"duration_s": 1.0}),
    "mission.states.sleep.duration_s": lambda d: d["mission"]["states"]["sleep"].update(duration_s=-5.0),
    "mission.watch_circle.radius_m": lambda d: d["mission"]["watch_circle"].update(radius_m=0.0),
    "mission.limits.max_depth_m": lambda d: d["mission"]["limits"].update(max_depth_m=4000.0),
}


@pytest.mark.parametrize("field", list(BAD))
def test_bad_mission_yaml_is_refused_naming_the_field(field, tmp_path):
    path = variant(tmp_path, MOORING, BAD[field])
    with pytest.raises(ConfigError) as err:
        load_mission(path)
    assert err.value.field == field and str(path) in str(err.value)


@pytest.mark.slow
def test_mission_cli_prints_the_summary_and_writes_the_plots(tmp_path, capsys):
    from glider_sim.cli.main import main
    def one_short_cycle(d):
        d["mission"]["cycles"] = 1
        d["mission"]["states"]["sleep"]["duration_s"] = 600.0
    path = variant(tmp_path, MOORING, one_short_cycle)
    assert main(["mission", "--config", str(path), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for state in ["PRE_DIVE"] + CYCLE + ["COMPLETE"]:
        assert state in out
    assert "energy per phase [Wh]" in out and out.count("inside") == 2      # launch + 1 surfacing
    for png in ("depth_profile.png", "plan_view.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
