"""Steady-flight acceptance tests: glider_sim.engine.steady against the published targets.

Targets: Zhou 2012 Table 2.5 and §2.7 for the Slocum; Nakamura et al. 2013 Figs. 34 and 42 for
Tsukuyomi.
"""
import math

import numpy as np
import pytest

from glider_sim.engine.steady import flown_settings, least_damped_oscillation, solve_steady


def rel(x, target, tol):
    """x within a relative tolerance of target."""
    return abs(x - target) <= tol * abs(target)


# ---------------------------------------------------------------- Zhou 2012 Table 2.5 (2-D glide)
def test_zhou_steady_dive_matches_table_2_5(zhou):
    r = solve_steady(zhou, -233.0, 8.5)        # 233 cc heavy, battery +8.5 mm forward
    assert rel(r.speed_mps, 0.547, 0.03), r.speed_mps
    assert abs(r.pitch_deg - (-25.2)) <= 1.0, r.pitch_deg
    assert abs(r.aoa_deg - 1.5) <= 0.3, r.aoa_deg
    assert abs(r.glide_angle_deg - 26.7) <= 1.0, r.glide_angle_deg
    assert rel(r.horizontal_speed_mps, 0.489, 0.03), r.horizontal_speed_mps
    assert rel(r.vertical_speed_mps, 0.246, 0.03), r.vertical_speed_mps   # + = descending
    w = r.body_velocity_mps[2]
    assert abs(w - 0.014) <= 0.002, w                                       # Table 2.5: w = 1.4 cm/s
    # a straight glide: no roll, no sideslip, no turn
    assert abs(r.roll_deg) < 1e-6 and abs(r.sideslip_deg) < 1e-6
    assert r.turn_direction is None and r.turn_radius_m is None


def test_zhou_steady_climb_mirrors_dive(zhou):
    dive = solve_steady(zhou, -233.0, 8.5)
    climb = solve_steady(zhou, 233.0, -8.5)
    assert rel(climb.speed_mps, 0.547, 0.03), climb.speed_mps
    assert abs(climb.pitch_deg - 25.2) <= 1.0, climb.pitch_deg
    assert abs(climb.aoa_deg - (-1.5)) <= 0.3, climb.aoa_deg
    assert abs(climb.glide_angle_deg - 26.7) <= 1.0, climb.glide_angle_deg
    assert rel(climb.vertical_speed_mps, -0.246, 0.03), climb.vertical_speed_mps
    assert rel(climb.horizontal_speed_mps, 0.489, 0.03), climb.horizontal_speed_mps
    # mirror image of the dive (the fixed aft battery's 6.5 cm z offset breaks exact symmetry slightly)
    assert abs(climb.pitch_deg + dive.pitch_deg) < 0.1
    assert abs(climb.aoa_deg + dive.aoa_deg) < 0.01
    assert rel(climb.speed_mps, dive.speed_mps, 0.002)


def test_zhou_lift_drag_balance(zhou):
    """tan γ = D/L with D = (K_D0 + K_D α²)V², L = K_L α V² (reference §8 target 4); W_net = √(L² + D²)."""
    r = solve_steady(zhou, -233.0, 8.5)
    assert abs(math.degrees(math.atan2(r.drag_n, r.lift_n)) - r.glide_angle_deg) < 1e-6
    assert rel(math.hypot(r.lift_n, r.drag_n), 0.233 * 9.81, 1e-6)
    assert rel(r.net_buoyancy_n, -0.233 * 9.81, 1e-6)


# ---------------------------------------------------------------- Zhou 2012 §2.7 (3-D spiral)
def test_zhou_spiral_dive_and_climb(zhou):
    dive = solve_steady(zhou, -233.0, 8.0, roll_mass_mm=50.0)
    climb = solve_steady(zhou, 233.0, -8.0, roll_mass_mm=50.0)
    assert rel(dive.turn_radius_m, 48.0, 0.15), dive.turn_radius_m
    assert rel(climb.turn_radius_m, 36.0, 0.15), climb.turn_radius_m
    assert abs(climb.roll_deg - 10.0) <= 2.0, climb.roll_deg
    # qualitative findings (reference §6 items 1-2, §8 target 7)
    assert dive.turn_direction != climb.turn_direction
    assert dive.turn_direction == "starboard"            # ψ̇ > 0 diving with the trim mass to starboard (§7)
    assert dive.sideslip_deg * climb.sideslip_deg < 0.0  # β reverses sign
    assert dive.body_rates_radps[0] * climb.body_rates_radps[0] > 0.0   # p keeps its sign
    assert dive.turn_radius_m > climb.turn_radius_m and dive.roll_deg < climb.roll_deg
    # reference §7 reproduction with m_t = 1.6 kg: dive 6.0°, climb 9.5°
    assert abs(dive.roll_deg - 6.0) < 0.5 and abs(climb.roll_deg - 9.5) < 0.5


# ---------------------------------------------------------------- Nakamura 2013 Fig. 34
def test_tsukuyomi_steady_glide_fig34(tsukuyomi):
    battery = tsukuyomi.battery_mm_for_cg_shift(2.0)
    assert battery == pytest.approx(12.0)                # 150 kg · 2 mm / 25 kg
    r = solve_steady(tsukuyomi, -500.0, battery)
    assert rel(r.speed_mps, 0.51, 0.02), r.speed_mps
    ratio = r.horizontal_speed_mps / r.vertical_speed_mps
    assert rel(ratio, 1.5, 0.05), ratio
    assert abs(r.drag_n - 2.8) <= 0.1, r.drag_n
    assert abs(r.lift_n - 4.2) <= 0.1, r.lift_n
    assert r.vertical_speed_mps > 0.0 and r.pitch_deg < 0.0
    # -0.5 L at 1025 kg/m3: -5.03 N net (Fig. 34)
    assert r.net_buoyancy_n == pytest.approx(-5.03, abs=0.01)


def test_tsukuyomi_lateral_cg_turns_to_port(tsukuyomi):
    """+5 mm starboard CG (30 mm lateral battery) while descending turns to PORT (Fig. 42, Concl. 5)."""
    r = solve_steady(tsukuyomi, -500.0, 12.0, battery_y_mm=30.0)
    assert r.turn_direction == "port"
    assert r.turn_rate_deg_s < 0.0
    assert r.roll_deg > 0.0                              # heel to starboard
    assert r.vertical_speed_mps > 0.0


# ---------------------------------------------------------------- Zhou 2012 Ch. 3 (DWM wingtips)
def test_wingtip_deflection_rolls_and_turns(zhou):
    rolls = []
    for delta in (5.0, 10.0, 15.0):
        r = solve_steady(zhou, -233.0, 8.5, wingtip_deg=delta)
        assert r.roll_deg > 0.0, (delta, r.roll_deg)     # + deflection rolls to starboard
        assert r.turn_direction is not None and r.turn_radius_m < 100.0
        rolls.append(r.roll_deg)
    assert rolls[0] < rolls[1] < rolls[2], rolls
    # "roll up to 45° with a relatively small deflection" (reference §6): tens of degrees at 10-15°
    assert rolls[2] < 45.0
    # antisymmetric: -10° mirrors +10°
    minus = solve_steady(zhou, -233.0, 8.5, wingtip_deg=-10.0)
    assert minus.roll_deg == pytest.approx(-rolls[1], abs=1e-6)


# ---------------------------------------------------------------- modes of the linearised flight
def _roll_after_a_kick(vehicle, pump_cc, battery_mm, seconds=150.0):
    """Roll (rad) of the full 6-DOF equations integrated from the steady glide with a 1 deg roll kick."""
    from scipy.integrate import solve_ivp

    from glider_sim.engine import dynamics as dyn
    from glider_sim.engine.effects import resolve_effects
    from glider_sim.engine.steady import uniform_profile
    P = resolve_effects(vehicle).params
    prof, dz = uniform_profile(vehicle.reference_density, max_depth_m=500.0, g=P[dyn.Param.G])
    r = solve_steady(vehicle, pump_cc, battery_mm)
    x0 = [0.0, 0.0, 250.0, math.radians(r.roll_deg + 1.0), math.radians(r.pitch_deg), 0.0,
          *r.body_velocity_mps, *r.body_rates_radps]
    u_in = np.array(dyn.kernel_inputs(pump_cc, battery_mm))
    t = np.arange(0.0, seconds, 0.1)
    sol = solve_ivp(lambda _, x: dyn.rhs(0.0, x, u_in, P, prof, dz), (0.0, seconds), x0, t_eval=t,
                    rtol=1e-9, atol=1e-12)
    return t, sol.y[3] - math.radians(r.roll_deg)


def test_zhou_climb_has_a_lightly_damped_lateral_oscillation_as_a_free_flight_shows(zhou):
    """The linearised climb's least-damped mode against the integrated equations: after a roll kick the roll
    oscillates with the mode's period and grows by exp(σT) per period (the other modes have died out)."""
    mode = least_damped_oscillation(zhou, 233.0, -6.2)
    assert mode.damping_ratio < 0.0 and mode.frequency_rad_s == pytest.approx(0.69, abs=0.01)
    t, roll = _roll_after_a_kick(zhou, 233.0, -6.2)
    late = t > 40.0
    peaks = [i for i in np.flatnonzero(late)[1:-1] if roll[i] > roll[i - 1] and roll[i] >= roll[i + 1]]
    periods = np.diff(t[peaks])
    assert np.allclose(periods, 2 * math.pi / mode.frequency_rad_s, rtol=0.02), periods
    growth = np.log(roll[peaks[-1]] / roll[peaks[0]]) / (t[peaks[-1]] - t[peaks[0]])
    assert growth == pytest.approx(mode.growth_per_s, abs=0.002)


def test_zhou_dive_and_tsukuyomi_glides_are_well_damped(zhou, tsukuyomi):
    """Zhou's dive mode keeps exp(−2πζ/√(1−ζ²)) < 10 % per period; Tsukuyomi's glide modes are all real
    (a free flight after a roll kick decays without a second overshoot)."""
    assert least_damped_oscillation(zhou, -233.0, 6.2).damping_ratio > 0.35
    assert least_damped_oscillation(tsukuyomi, 1000.0, -12.0) is None
    t, roll = _roll_after_a_kick(tsukuyomi, 1000.0, -12.0, seconds=300.0)
    assert np.sum(np.diff(np.sign(roll[t > 1.0])) != 0) <= 1


def test_flown_settings_recover_the_actuators_of_a_steady_glide(zhou):
    """The settings that fly a steady glide's pitch and depth rate are that glide's (round trip)."""
    for pump, battery in ((233.0, -6.2), (-233.0, 6.2), (-150.0, 3.0)):
        r = solve_steady(zhou, pump, battery)
        found = flown_settings(zhou, r.pitch_deg, r.vertical_speed_mps)
        assert found[0] == pytest.approx(pump, abs=1.0) and found[1] == pytest.approx(battery, abs=0.05)
    assert flown_settings(zhou, 60.0, -2.0) is None            # no glide this vehicle can fly
