"""glider_control.slocum.frontseat (what mission_node's mission_file runs): one control cycle per
u_cycle_time of the ticks it is fed, commands in engine units through the vehicle's logging channels,
and on the engine the yo of test/data/slocum/missions/small.mi turns at its targets."""
import math
from pathlib import Path

import pytest

from glider_control.slocum.frontseat import Frontseat
from glider_control.slocum.reader import read_mission
from glider_sim.engine.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SMALL = ROOT / "test/data/slocum/missions/small.mi"      # yo 2-20 m (altitude 4 m), 4 half cycles, quit
SCENARIO = ROOT / "config/scenarios/slocum_nsb3.yaml"    # the G2 on a level 45 m seabed


def frontseat():
    sc = load_scenario(SCENARIO)
    env = sc.environment
    return sc, Frontseat(read_mission(SMALL), sc.vehicle, 1.5e9, env.origin_lat_deg, env.origin_lon_deg)


def test_one_cycle_per_u_cycle_time_with_the_commands_in_engine_units():
    sc, fs = frontseat()
    at_surface = dict(depth_m=0.0, altitude_m=math.nan, roll=0.0, pitch=0.0, heading=0.0,
                      positions={"pump": 233.0, "battery": 20.39, "rudder": 0.0})
    first = fs.step(0.0, **at_surface)
    # prepare_to_dive holds full buoyancy and the battery fully forward: the G2's limits (vehicle YAML)
    assert first["pump"] == pytest.approx(sc.vehicle.actuators["pump"]["max_cc"])
    assert first["battery"] == pytest.approx(sc.vehicle.actuators["battery"]["max_mm"])
    assert all(fs.step(t, **at_surface) is None for t in (1.0, 2.0, 3.0))    # u_cycle_time 4 s
    fs.gps(sc.environment.origin_lat_deg, sc.environment.origin_lon_deg)
    fs.step(4.0, **at_surface)                       # the fix completes prepare_to_dive
    dive = fs.step(8.0, **at_surface)                # pitch idle: the yo's first dive
    assert "3:yo" in fs.state_text()
    assert dive["pump"] == pytest.approx(-233.0)     # d_bpump_value -1000 clipped to the pump's -233 cc
    # d_pitch_value 0.405 in, battery_mm = 25.4 * (m_battpos - 0.4073) (vehicle logging:)
    assert dive["battery"] == pytest.approx(25.4 * (0.405 - 0.4073))


def test_the_yo_on_the_engine_turns_at_its_depth_targets_and_quits():
    from glider_sim.engine.simulator import Simulator
    sc, fs = frontseat()
    sim = Simulator(sc.vehicle, sc.environment, seed=0)
    init = dict(sc.initial)
    sim.reset(actuators=init.pop("actuators"), **init)
    while sim.t < 3600.0 and fs.done is None:
        r = sim.sample_sensors()
        if r["gps"]:
            fs.gps(r["gps"]["lat_deg"], r["gps"]["lon_deg"])
        commands = fs.step(sim.t, r["depth_m"], r["altitude_m"], r["roll_rad"], r["pitch_rad"],
                           r["heading_rad"], sim.actuator_positions())
        for name, value in (commands or {}).items():
            sim.command(name, value)
        sim.step(1.0)
    turns = [z for _, z in fs.ctl.inflections]
    assert len(turns) == 4                              # num_half_cycles_to_do 4
    for z in turns[0::2]:                               # d_target_depth 20 m (the 45 m seabed is far)
        assert 20.0 <= z <= 21.5
    for z in turns[1::2]:                               # c_target_depth 2 m
        assert 1.0 <= z <= 2.0
    assert fs.done is not None and "quit" in fs.done    # surface end_action 0 after the yo
