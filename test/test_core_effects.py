"""Effect library acceptance tests: each effect switched on through Vehicle.with_effects() and
checked through the Simulator, the kernel loads or the steady solver against a hand-derived number."""
import math

import numpy as np
import pytest

from glider_sim.config import ConfigError, Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.effects import REGISTRY
from glider_sim.engine.environment import Environment
from glider_sim.engine.simulator import Simulator
from glider_sim.engine.steady import solve_steady

G = 9.81


def level_rest_loads(sim, depth_m, u_in=None):
    """Kernel loads on a level vehicle at rest in the water at depth_m (body z = down)."""
    x = np.zeros(12)
    x[2] = depth_m
    F, T, _, rho = dyn.external_loads(0.0, x, np.zeros(5) if u_in is None else u_in, sim.params,
                                      sim.prof, sim.dz)
    return F, T, rho


def test_registry_names():
    assert {"hull_compressibility", "thermal_expansion", "ocean_current", "cg_lateral_offset",
            "battery_position_bias", "pump_volume_bias", "drag_growth", "net_mass_error",
            "pressure_sensor_offset", "pitch_sensor_bias", "compass_bias",
            "wingtip_missed_steps"} <= set(REGISTRY)
    for spec in REGISTRY.values():
        assert spec.doc                                  # the physics is documented


# ---------------------------------------------------------------- buoyancy effects
def test_net_mass_error_speeds_up_the_dive(zhou):
    base = solve_steady(zhou, -233.0, 8.5)
    heavy = zhou.with_effects({"net_mass_error": {"g": 200.0}})
    sim = Simulator(heavy)
    assert sim.params[dyn.Param.MASS] == pytest.approx(zhou.total_mass + 0.2)
    r = solve_steady(heavy, -233.0, 8.5, params=sim.params)
    expected = math.sqrt((0.233 + 0.2) / 0.233)          # V² ∝ net weight at a similar glide angle
    assert r.speed_mps / base.speed_mps == pytest.approx(expected, rel=0.03)
    # exact along-path balance: drag = net weight · sin γ, lift = net weight · cos γ
    w_net = 0.433 * G
    assert r.drag_n == pytest.approx(w_net * math.sin(math.radians(r.glide_angle_deg)), rel=1e-6)
    assert r.lift_n == pytest.approx(w_net * math.cos(math.radians(r.glide_angle_deg)), rel=1e-6)


def test_hull_compressibility_makes_neutral_vehicle_heavy_at_depth(tsukuyomi):
    eps = 3e-10
    sim = Simulator(tsukuyomi.with_effects({"hull_compressibility": {"epsilon_per_pa": eps}}))
    p = sim.env.pressure_pa(1000.0)
    assert p == pytest.approx(1025.0 * G * 1000.0)
    F, _, rho = level_rest_loads(sim, 1000.0)
    expected = rho * tsukuyomi.neutral_volume_m3 * eps * p * G   # N, lost buoyancy (+ down)
    assert expected == pytest.approx(4.44, abs=0.01)
    assert F[2] == pytest.approx(expected, rel=0.01)
    F5, _, _ = level_rest_loads(sim, 5.0)                # just submerged: ε p is 200 times smaller
    assert F5[2] == pytest.approx(expected * sim.env.pressure_pa(5.0) / p, rel=1e-6)
    # without the effect: neutral at every depth
    F_off, _, _ = level_rest_loads(Simulator(tsukuyomi), 1000.0)
    assert abs(F_off[2]) < 1e-9


def test_thermal_expansion_in_cold_water(tsukuyomi):
    alpha, t_ref, temp = 2e-4, 10.0, 2.0
    env = Environment.from_config(Section({"temperature": {"kind": "constant", "value_c": temp}}, "test",
                                          "environment"))
    v = tsukuyomi.with_effects({"thermal_expansion": {"alpha_per_k": alpha, "t_ref_c": t_ref}})
    sim = Simulator(v, env)
    F, _, rho = level_rest_loads(sim, 500.0)
    expected = rho * tsukuyomi.neutral_volume_m3 * alpha * (t_ref - temp) * G   # colder: smaller, heavier
    assert F[2] == pytest.approx(expected, rel=1e-6)
    # both volume effects multiply: V0 (1 - ε p)(1 + α ΔT)
    both = tsukuyomi.with_effects({"thermal_expansion": {"alpha_per_k": alpha, "t_ref_c": t_ref},
                                   "hull_compressibility": {"epsilon_per_pa": 3e-10}})
    sim2 = Simulator(both, env)
    F2, _, _ = level_rest_loads(sim2, 500.0)
    p = sim2.env.pressure_pa(500.0)
    vol = tsukuyomi.neutral_volume_m3 * (1 - 3e-10 * p) * (1 + alpha * (temp - t_ref))
    assert F2[2] == pytest.approx((sim2.params[dyn.Param.MASS] - rho * vol) * G, rel=1e-9)


# ---------------------------------------------------------------- current
def test_ocean_current_carries_neutral_vehicle(tsukuyomi):
    v = tsukuyomi.with_effects({"ocean_current": {"east_mps": 0.1, "north_mps": 0.0}})
    sim = Simulator(v)
    sim.reset(depth_m=500.0, actuators={"pump": 0.0, "battery": 0.0})
    sim.run(600.0)
    s = sim.state()
    assert s.east_m == pytest.approx(60.0, rel=1e-3)     # 0.1 m/s over ground for 600 s
    assert abs(s.north_m) < 1e-6 and s.depth_m == pytest.approx(500.0, abs=1e-6)
    assert s.vel_east_mps == pytest.approx(0.1, rel=1e-6)
    assert s.speed_through_water_mps < 1e-6             # it moves with the water


def test_ocean_current_shear(tsukuyomi):
    v = tsukuyomi.with_effects({"ocean_current": {"east_mps": 0.1, "north_mps": 0.0,
                                                  "shear_north_per_m": 1e-4}})
    sim = Simulator(v)
    sim.reset(depth_m=500.0, actuators={"pump": 0.0, "battery": 0.0})
    sim.run(100.0)
    s = sim.state()
    assert s.vel_north_mps == pytest.approx(0.05, rel=1e-6)   # 1e-4 /s · 500 m
    assert s.north_m == pytest.approx(5.0, rel=1e-3)


def test_slow_glider_in_current_over_ground_velocity(zhou):
    """Over-ground velocity = water-relative velocity + current (Nakamura Eqs. 11-12)."""
    steady = solve_steady(zhou, -233.0, 8.5)
    v = zhou.with_effects({"ocean_current": {"east_mps": 0.1, "north_mps": 0.0}})
    sim = Simulator(v)
    sim.reset(depth_m=20.0, pitch_deg=steady.pitch_deg, speed_mps=steady.speed_mps,
              actuators={"pump": -233.0, "battery": 8.5})
    sim.run(300.0)
    s = sim.state()
    assert s.vel_north_mps == pytest.approx(steady.horizontal_speed_mps, rel=1e-3)   # heading north
    assert s.vel_east_mps == pytest.approx(0.1, rel=1e-6)
    assert s.speed_through_water_mps == pytest.approx(steady.speed_mps, rel=1e-3)


# ---------------------------------------------------------------- lateral CG offset (Zhou field trial)
def test_cg_lateral_offset_static_roll(zhou):
    """With the hydrodynamics removed, tan φ = m y / Σ m z (reference §7; Σ m z = 7.6 · 0.065 = 0.494)."""
    y_mm = 0.5
    sim = Simulator(zhou.with_effects({"cg_lateral_offset": {"y_mm": y_mm}}))
    m = sim.params[dyn.Param.MASS]
    bottom = sim.params[dyn.Param.FM_Z]
    assert bottom == pytest.approx(0.494)
    expected = math.atan(m * y_mm * 1e-3 / bottom)
    assert 2.0 <= math.degrees(expected) <= 5.0          # field trial: persistent 2-5° roll

    def roll_moment(phi):
        x = np.zeros(12)
        x[2], x[3] = 20.0, phi
        return dyn.external_loads(0.0, x, np.zeros(5), sim.params, sim.prof, sim.dz)[1][0]

    from scipy.optimize import brentq
    phi0 = brentq(roll_moment, -0.5, 0.5, xtol=1e-12)
    assert phi0 == pytest.approx(expected, rel=0.01)


def test_cg_lateral_offset_roll_bias_in_glide(zhou):
    rolls = {}
    for y_mm in (0.5, 1.0):
        v = zhou.with_effects({"cg_lateral_offset": {"y_mm": y_mm}})
        sim = Simulator(v)
        dive = solve_steady(v, -233.0, 8.5, params=sim.params)
        climb = solve_steady(v, 233.0, -8.5, params=sim.params)
        static = math.degrees(math.atan(sim.params[dyn.Param.MASS] * y_mm * 1e-3 / 0.494))
        rolls[y_mm] = (dive.roll_deg, climb.roll_deg, static)
        assert dive.roll_deg > 0.0 and climb.roll_deg > 0.0
        # Zhou 2012 §2.7: hydrodynamics lower the dive roll (6.0/9.2 of static) and raise the climb
        # roll (9.5/9.2)
        assert dive.roll_deg / static == pytest.approx(6.0 / 9.2, rel=0.06)
        assert climb.roll_deg / static == pytest.approx(9.5 / 9.2, rel=0.03)
    dive05, climb05, static05 = rolls[0.5]
    assert 1.5 < dive05 < 5.0 and 2.0 < climb05 < 5.0     # order of the 2-5° field roll
    assert rolls[1.0][0] / dive05 == pytest.approx(2.0, rel=0.03)      # ~linear in y
    assert rolls[1.0][1] / climb05 == pytest.approx(2.0, rel=0.03)


# ---------------------------------------------------------------- calibration biases
def run_dive(vehicle, pump, battery, seconds=1200.0):
    sim = Simulator(vehicle)
    sim.reset(depth_m=20.0, pitch_deg=-20.0, speed_mps=0.4, actuators={"pump": pump, "battery": battery})
    sim.run(seconds)
    return sim


def test_battery_position_bias_equals_moving_the_battery(zhou):
    biased = run_dive(zhou.with_effects({"battery_position_bias": {"mm": 2.0}}), -233.0, 6.5)
    moved = run_dive(zhou, -233.0, 8.5)
    assert biased.actuator_positions()["battery"] == 6.5          # the controller sees 6.5 mm
    assert biased.u_in[1] == pytest.approx(8.5e-3, abs=1e-15)     # the true battery is at 8.5 mm
    np.testing.assert_allclose(biased.x, moved.x, rtol=0, atol=1e-9)
    steady = solve_steady(zhou, -233.0, 8.5)
    assert math.degrees(biased.x[4]) == pytest.approx(steady.pitch_deg, rel=0.01)
    unbiased = solve_steady(zhou, -233.0, 6.5)
    assert abs(math.degrees(biased.x[4]) - unbiased.pitch_deg) > 1.0   # the bias is visible in pitch


def test_pump_volume_bias_equals_moving_the_pump(zhou):
    biased = run_dive(zhou.with_effects({"pump_volume_bias": {"cc": -33.0}}), -200.0, 8.5)
    moved = run_dive(zhou, -233.0, 8.5)
    assert biased.actuator_positions()["pump"] == -200.0
    assert biased.u_in[0] == pytest.approx(-233e-6, abs=1e-15)
    np.testing.assert_allclose(biased.x, moved.x, rtol=0, atol=1e-9)
    steady = solve_steady(zhou, -233.0, 8.5)
    assert math.degrees(biased.x[4]) == pytest.approx(steady.pitch_deg, rel=0.01)
    assert biased.state().speed_through_water_mps == pytest.approx(steady.speed_mps, rel=0.01)


# ---------------------------------------------------------------- sensor biases
def test_sensor_biases_shift_readings_exactly(zhou):
    effects = {"pressure_sensor_offset": {"m": 1.5}, "pitch_sensor_bias": {"deg": 2.0},
               "compass_bias": {"deg": 5.0}}
    sims = []
    for v in (zhou, zhou.with_effects(effects)):
        sim = Simulator(v)
        sim.reset(depth_m=20.0, heading_deg=358.0, pitch_deg=-20.0, speed_mps=0.4,
                  actuators={"pump": -233.0, "battery": 8.5})
        sim.run(30.0)
        sims.append(sim)
    clean, biased = (s.sample_sensors() for s in sims)
    np.testing.assert_array_equal(sims[0].x, sims[1].x)            # the truth is untouched
    assert biased["depth_m"] - clean["depth_m"] == pytest.approx(1.5, abs=1e-12)
    assert biased["pitch_rad"] - clean["pitch_rad"] == pytest.approx(math.radians(2.0), abs=1e-12)
    dh = (biased["heading_rad"] - clean["heading_rad"]) % (2 * math.pi)
    assert dh == pytest.approx(math.radians(5.0), abs=1e-12)
    assert biased["heading_rad"] < clean["heading_rad"]            # 358° + 5° wraps to 3°
    assert biased["roll_rad"] == clean["roll_rad"]
    assert biased["pressure_dbar"] == pytest.approx(sims[0].env.pressure_pa(sims[0].x[2] + 1.5) / 1e4)


# ---------------------------------------------------------------- biofouling
def test_drag_growth_slows_the_glider_after_days(zhou):
    f = 0.1                                              # +10 % K_D0 per day
    v = zhou.with_effects({"drag_growth": {"cd0_fraction_per_day": f}})
    sim = Simulator(v)
    x = np.zeros(12)
    x[2], x[6] = 20.0, 0.5
    u_in = np.zeros(5)
    drag0 = dyn.external_loads(0.0, x, u_in, sim.params, sim.prof, sim.dz)[0][0]
    drag10 = dyn.external_loads(10 * 86400.0, x, u_in, sim.params, sim.prof, sim.dz)[0][0]
    assert drag0 == pytest.approx(-zhou.hydro["K_D0"] * 0.25)
    assert drag10 / drag0 == pytest.approx(1.0 + 10 * f, rel=1e-12)
    # ten days into the deployment the steady dive is slower; it matches the solver with 2·K_D0
    fouled = sim.params.copy()
    fouled[dyn.Param.KD0] *= 1.0 + 10 * f
    steady = solve_steady(zhou, -233.0, 8.5, params=fouled)
    clean = solve_steady(zhou, -233.0, 8.5)
    assert steady.speed_mps < 0.9 * clean.speed_mps
    sim.reset(depth_m=20.0, pitch_deg=-20.0, speed_mps=0.4, actuators={"pump": -233.0, "battery": 8.5})
    sim.t = 10 * 86400.0
    sim.run(1200.0)
    assert sim.state().speed_through_water_mps == pytest.approx(steady.speed_mps, rel=0.01)


# ---------------------------------------------------------------- wingtip stepper missed steps
def test_wingtip_missed_steps_leave_the_tip_short(zhou):
    sim = Simulator(zhou.with_effects({"wingtip_missed_steps": {"fraction": 0.2}}))
    sim.reset(depth_m=20.0, pitch_deg=-25.0, speed_mps=0.55, actuators={"pump": -233.0, "battery": 8.5})
    tip = sim.actuators["wingtip"]
    sim.command("wingtip", 10.0)
    sim.run(10.0)
    assert sim.actuators_idle
    reported = sim.actuator_positions()["wingtip"]
    assert reported == pytest.approx(10.0, abs=tip.step_deg)
    assert tip.actual == pytest.approx(0.8 * reported, abs=tip.step_deg)   # 20 % of the steps lost
    assert sim.u_in[4] == pytest.approx(math.radians(tip.actual))           # the kernel sees the truth
    clean = Simulator(zhou)
    clean.reset(depth_m=20.0, actuators={"pump": -233.0, "battery": 8.5})
    clean.command("wingtip", 10.0)
    clean.run(10.0)
    assert clean.actuators["wingtip"].actual == clean.actuator_positions()["wingtip"]


# ---------------------------------------------------------------- bad effect configuration
@pytest.mark.parametrize("effects, field", [
    ({"bogus_effect": {}}, "effects.bogus_effect"),
    ({"net_mass_error": {"kg": 1.0}}, "effects.net_mass_error.kg"),
    ({"net_mass_error": {}}, "effects.net_mass_error.g"),
    ({"net_mass_error": {"g": "heavy"}}, "effects.net_mass_error.g"),
    ({"wingtip_missed_steps": {"fraction": 1.5}}, "effects.wingtip_missed_steps.fraction"),
])
def test_bad_effect_raises_config_error(zhou, effects, field):
    with pytest.raises(ConfigError) as err:
        zhou.with_effects(effects)
    assert err.value.field == field
    assert field in str(err.value)
    assert "slocum_zhou.yaml" in str(err.value)
