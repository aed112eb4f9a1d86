"""Time-simulation acceptance tests of the 6-DOF kernel through glider_sim.engine.simulator.Simulator.

Each test asserts numbers taken from the references (Zhou 2012, Nakamura et al. 2013) or derived
from the vehicle YAML by hand.
"""
import math

import numpy as np
import pytest

from glider_sim.config import Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.environment import Environment
from glider_sim.engine.simulator import Simulator
from glider_sim.engine.steady import solve_steady


def environment(**data):
    return Environment.from_config(Section(data, "test", "environment"))


def seabed_env(depth_m, rho, east_current=0.0):
    data = {"seabed": {"kind": "constant", "depth_m": depth_m},
            "density": {"kind": "constant", "value_kgm3": rho}}
    if east_current:
        data["current"] = {"kind": "uniform", "north_mps": 0.0, "east_mps": east_current}
    return environment(**data)


# ---------------------------------------------------------------- 3. steady dive by time simulation
def test_zhou_time_simulation_converges_to_steady_dive(zhou):
    steady = solve_steady(zhou, -233.0, 8.5)
    sim = Simulator(zhou)          # default water: the vehicle's reference density, as solve_steady
    sim.reset(depth_m=20.0, pitch_deg=-20.0, speed_mps=0.4, actuators={"pump": -233.0, "battery": 8.5})
    sim.run(1200.0)
    s = sim.state()
    assert s.speed_through_water_mps == pytest.approx(steady.speed_mps, rel=0.01)
    assert math.degrees(s.pitch_rad) == pytest.approx(steady.pitch_deg, rel=0.01)
    assert s.vel_down_mps == pytest.approx(steady.vertical_speed_mps, rel=0.01)
    assert abs(s.roll_rad) < 1e-9 and abs(s.v_mps) < 1e-9
    assert not s.on_seabed and s.depth_m > 200.0


# ---------------------------------------------------------------- 5. Tsukuyomi turn (Fig. 42)
def test_tsukuyomi_lateral_cg_shift_turns_to_port(tsukuyomi):
    """Steady descent, then at t = 1000 s the CG goes 5 mm to starboard (30 mm lateral battery)."""
    sim = Simulator(tsukuyomi)
    sim.reset(depth_m=200.0, pitch_deg=-31.7, speed_mps=0.51, actuators={"pump": -500.0, "battery": 12.0})
    sim.run(1000.0)
    assert sim.state().speed_through_water_mps == pytest.approx(0.51, rel=0.02)
    assert sim.command("roll_mass", 30.0) == 30.0
    heading, roll = [sim.x[5]], []

    def record(s):
        heading.append(s.x[5])
        roll.append(s.x[3])

    sim.run(1500.0, callback=record)
    assert np.all(np.isfinite(sim.x))
    assert sim.u_in[2] == pytest.approx(0.030) and sim.u_in[3] == 0.0     # lateral battery, no roll mass
    turned = math.degrees(np.unwrap(heading)[-1] - heading[0])
    assert turned < -90.0, turned                                        # heading decreases: port turn
    assert min(roll) > 0.0                                               # starboard down throughout
    steady = solve_steady(tsukuyomi, -500.0, 12.0, battery_y_mm=30.0)
    assert steady.turn_direction == "port"
    assert math.degrees(roll[-1]) == pytest.approx(steady.roll_deg, abs=0.5)
    # "the altitude is greatly reduced by this turnaround": it keeps descending
    assert sim.x[2] > 600.0


# ---------------------------------------------------------------- 6. braking and resting (Fig. 36)
def tsukuyomi_dive(vehicle, env, brake):
    steady = solve_steady(vehicle, -1000.0, 12.0, density=1025.0, depth_m=2400.0)
    sim = Simulator(vehicle, env)
    sim.reset(depth_m=2400.0, pitch_deg=steady.pitch_deg, speed_mps=steady.speed_mps,
              actuators={"pump": -1000.0, "battery": 12.0})
    rate = None
    while not sim.on_seabed and sim.t < 20000.0:
        sim.step(1.0)
        if brake and rate is None and sim.x[2] >= 2677.0:
            sim.command("battery", 0.0)
            sim.command("pump", 0.0)                     # +1 L at the pump's own rate
            rate = sim.actuators["pump"].pump_out_rate_cc_s(env.pressure_pa(sim.x[2])) * 60.0
    return sim, rate


@pytest.fixture(scope="module")
def braked_landing(tsukuyomi):
    env = seabed_env(3000.0, 1025.0)
    unbraked, _ = tsukuyomi_dive(tsukuyomi, env, brake=False)
    braked, rate = tsukuyomi_dive(tsukuyomi, env, brake=True)
    return unbraked, braked, rate


def test_tsukuyomi_braking_lands_softly(braked_landing):
    unbraked, braked, rate = braked_landing
    assert unbraked.on_seabed and braked.on_seabed
    v0 = unbraked.touchdown_vertical_speed
    assert v0 > 0.3                                      # the -1 L dive hits at ~0.45 m/s
    assert 8.0 <= rate <= 12.0, rate                     # ~10 cc/min at depth (Sec. VII)
    assert 0.0 < braked.touchdown_vertical_speed <= 0.5 * v0, (braked.touchdown_vertical_speed, v0)
    assert braked.info[dyn.INFO_TOUCHDOWNS] == 1.0


def test_tsukuyomi_rests_without_penetration_or_drift_then_lifts_off(tsukuyomi, braked_landing):
    _, sim, _ = braked_landing
    rest_depth = 3000.0 - tsukuyomi.contact["rest_clearance_m"]
    assert sim.x[2] == pytest.approx(rest_depth, abs=1e-9)
    sim.command("pump", -200.0)                          # still 200 cc heavy
    n0, e0 = sim.x[0], sim.x[1]
    track = []
    sim.run(7200.0, callback=lambda s: track.append((s.x[0], s.x[1], s.x[2], s.on_seabed)))
    track = np.array(track)
    assert sim.actuators["pump"].actual == -200.0
    assert track[:, 3].all()
    assert np.abs(track[:, 2] - rest_depth).max() < 1e-6
    assert np.hypot(track[:, 0] - n0, track[:, 1] - e0).max() < 0.01
    assert sim.state().seabed_depth_m == 3000.0
    # pump to +500 cc: buoyant, it leaves the bottom and rises
    sim.command("pump", 500.0)
    z0 = sim.x[2]
    sim.run(3600.0)
    assert not sim.on_seabed
    assert sim.x[2] < z0 - 1.0


def test_tsukuyomi_resting_holds_against_small_bottom_current(tsukuyomi):
    env = seabed_env(3000.0, 1025.0, east_current=0.02)
    sim = Simulator(tsukuyomi, env)
    sim.reset(depth_m=2990.0, actuators={"pump": -200.0, "battery": 0.0})
    while not sim.on_seabed and sim.t < 3000.0:
        sim.step(1.0)
    assert sim.on_seabed
    assert sim.x[1] > 0.0                                # it drifted with the current while sinking
    n0, e0 = sim.x[0], sim.x[1]
    track = []
    sim.run(7200.0, callback=lambda s: track.append((s.x[0], s.x[1], s.x[2])))
    track = np.array(track)
    assert np.hypot(track[:, 0] - n0, track[:, 1] - e0).max() < 0.01      # static friction holds
    assert np.abs(track[:, 2] - (3000.0 - tsukuyomi.contact["rest_clearance_m"])).max() < 1e-6
    s = sim.state()
    assert abs(s.vel_east_mps) < 1e-9 and s.u_mps == pytest.approx(0.0, abs=1e-12)
    assert s.v_mps == pytest.approx(-0.02, abs=1e-12)   # heading north: the water passes from the east


# ---------------------------------------------------------------- 7. surface floating and GPS
def test_buoyant_slocum_surfaces_and_floats(zhou):
    sim = Simulator(zhou)
    sim.reset(depth_m=5.0, actuators={"pump": 200.0})
    depth = []
    sim.run(600.0, callback=lambda s: depth.append(s.x[2]))
    radius = 0.5 * zhou.diameter_m
    assert min(depth) > -zhou.diameter_m                 # it never flies out of the water
    s = sim.state()
    assert abs(s.vel_down_mps) < 1e-4
    assert -radius < s.depth_m < radius + 0.5 * zhou.length_m * abs(math.sin(s.pitch_rad))
    # Archimedes: the emerged volume carries the 200 cc surplus buoyancy
    emerged = dyn.emerged_slices(sim.params, sim.x[2], sim.x[4]).sum() * sim.params[dyn.Param.V0]
    assert emerged * 1e6 == pytest.approx(200.0, rel=0.01)


def test_gps_fix_only_after_acquisition_time_in_air(zhou):
    sim = Simulator(zhou)
    sim.reset(depth_m=5.0, actuators={"pump": 200.0, "battery": -11.0})
    acquisition = sim.sensors.gps.acquisition_s
    assert acquisition == 30.0
    rows = []
    for _ in range(300):
        sim.step(1.0)
        rows.append((sim.t, sim.state().antenna_depth_m, sim.sample_sensors()["gps"] is not None))
    rows = np.array(rows)
    in_air = rows[:, 1] < 0.0
    assert in_air[-1] and sim.state().antenna_depth_m < 0.0
    assert not rows[~in_air, 2].any()                    # never a fix with the antenna wet
    first_air = rows[in_air][0, 0]
    first_fix = rows[rows[:, 2] == 1.0][0, 0]
    # the first sample with the antenna out counts one 1 s step of exposure
    assert first_fix - (first_air - 1.0) == pytest.approx(acquisition, abs=1.0)
    assert np.all(in_air[rows[:, 0] >= first_air])       # once out it stays out


def test_no_gps_fix_submerged(zhou):
    sim = Simulator(zhou)
    sim.reset(depth_m=10.0, actuators={"pump": 0.0})
    for _ in range(120):
        sim.step(1.0)
        assert sim.sample_sensors()["gps"] is None
    assert sim.state().antenna_depth_m > 9.0


# ---------------------------------------------------------------- 12. seabed contact stability
def test_heavy_slocum_lands_and_rests_cheaply(zhou):
    env = seabed_env(50.0, 1000.0)
    sim = Simulator(zhou, env)
    sim.reset(depth_m=5.0, pitch_deg=-25.0, speed_mps=0.5, actuators={"pump": -250.0, "battery": 8.9})
    limit = 50.0 - zhou.contact["rest_clearance_m"]
    states = []
    while not sim.on_seabed and sim.t < 2000.0:
        sim.step(1.0)
        states.append(sim.x.copy())
    states = np.array(states)
    assert sim.on_seabed
    assert np.all(np.isfinite(states))
    assert states[:, 2].max() <= limit + 1e-9
    assert sim.x[2] == pytest.approx(limit, abs=1e-12)
    assert sim.touchdown_vertical_speed > 0.1
    assert sim.actuators_idle
    calls = [0]

    def count(_):
        calls[0] += 1

    before = sim.x.copy()
    sim.run(86400.0, callback=count)
    assert calls[0] <= 86400 / 60 + 10, calls[0]
    assert sim.on_seabed and np.all(np.isfinite(sim.x))
    assert np.array_equal(sim.x[:3], before[:3])


# ---------------------------------------------------------------- integrator stability (stiff roll)
def test_stiff_roll_mode_is_integrated_stably(tsukuyomi):
    """Tsukuyomi's roll damping K_q1 V² over its ~5 kg m² roll inertia is a ~22 /s mode in the
    -1 L dive; fixed 0.5 s RK4 substeps (λh ≈ -11) diverged. A roll disturbance must decay."""
    steady = solve_steady(tsukuyomi, -1000.0, 12.0)
    sim = Simulator(tsukuyomi)
    sim.reset(depth_m=200.0, roll_deg=5.0, pitch_deg=steady.pitch_deg, speed_mps=steady.speed_mps,
              actuators={"pump": -1000.0, "battery": 12.0})
    B = dyn.stiff_damping(sim.x, sim.params)
    I6, _ = dyn.generalized_inertia(sim.u_in, sim.params)
    lam = -B[3, 3] / I6[3, 3]
    assert 15.0 < lam < 30.0                              # ≈ 22 /s: explicit RK4 at 0.5 s has λh ≈ 11
    assert lam * sim.h_max > 2.8                          # ... far outside RK4's stability limit
    sim.run(300.0)
    assert np.all(np.isfinite(sim.x))
    assert abs(math.degrees(sim.x[3])) < 0.01
    assert sim.state().speed_through_water_mps == pytest.approx(steady.speed_mps, rel=0.01)


def test_integrator_keeps_a_steady_spiral_exactly(tsukuyomi):
    """The implicit damping correction must not move an equilibrium: one engine step from the
    solved steady spiral (roll 32 deg, stiff roll damping) leaves velocities and attitude unchanged."""
    from glider_sim.engine.steady import _state
    st = solve_steady(tsukuyomi, -500.0, 12.0, battery_y_mm=30.0)
    sim = Simulator(tsukuyomi)
    sim.reset(depth_m=200.0, actuators={"pump": -500.0, "battery": 12.0, "roll_mass": 30.0})
    z = np.array([*st.body_velocity_mps, math.radians(st.roll_deg), math.radians(st.pitch_deg),
                  math.radians(st.turn_rate_deg_s)])
    sim.x[:] = _state(z, 200.0)
    x0 = sim.x.copy()
    sim.step(1.0)
    assert np.max(np.abs(sim.x[6:12] - x0[6:12])) < 1e-12
    assert abs(sim.x[3] - x0[3]) < 1e-12 and abs(sim.x[4] - x0[4]) < 1e-12


def test_buoyant_nose_up_tsukuyomi_lifts_off_at_once_and_does_not_re_land(tsukuyomi):
    """The virtual mooring's ascent from the seabed (Nakamura 2013 §I): battery at -12 mm (nose up),
    then a small net lift. The hull pivots on its tail as it rotates nose up; a buoyant hull touching
    the bottom is not a landing (dynamics.pivot_on_seabed): re-landing it level and at rest at each tail
    contact would hold it on the bottom long after it is buoyant."""
    env = seabed_env(3000.0, 1025.0, east_current=0.15)
    sim = Simulator(tsukuyomi, env)
    sim.reset(depth_m=2990.0, actuators={"pump": -300.0, "battery": 0.0})
    while not sim.on_seabed and sim.t < 3000.0:
        sim.step(1.0)
    assert sim.on_seabed and sim.info[dyn.INFO_TOUCHDOWNS] == 1.0
    sim.command("battery", -12.0)
    sim.run(600.0)
    assert sim.on_seabed                                 # heavy: the battery move alone does not lift it
    sim.command("pump", 50.0)                            # +50 cc: 0.5 N of net lift (ρ g ΔV)
    depth = []
    while sim.actuators["pump"].actual < 50.0 - 1e-9:
        sim.step(1.0)
        depth.append(sim.x[2])
    assert not sim.on_seabed                             # off the bottom by the time the pump is at +50 cc
    assert sim.info[dyn.INFO_TOUCHDOWNS] == 1.0          # the landing only: no re-landing on the tail
    z0 = sim.x[2]
    sim.run(600.0)
    assert sim.x[2] < z0 - 5.0 and not sim.on_seabed     # and climbing
