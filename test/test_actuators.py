"""Physics and interface tests for glider_sim.engine.actuators (expected values are worked out by hand)."""
import math

import numpy as np
import pytest

from glider_sim.config import ConfigError, Section
from glider_sim.engine.actuators import (
    BuoyancyPump,
    LeadScrewBattery,
    RollMass,
    WingtipStepper,
    actuators_from_config,
)

RHO_G = 1025.0 * 9.80665  # Pa per metre of depth, used to make realistic pressures

PUMP = {
    "min_cc": -250.0, "max_cc": 250.0,
    "piston_area_m2": 2.0e-3,
    "pump_displacement_m3_per_rev": 2.0e-7,     # 0.2 cc/rev
    "motor_speed_rad_s": 100.0 * math.pi,       # 50 rev/s -> D*omega = 1e-5 m3/s = 10 cc/s
    "leak_coeff_m3_per_s_per_pa": 2.0e-13,      # at 10 MPa the leak is 2e-6 m3/s = 2 cc/s
    "retract_quartic": [1e-15, -2e-12, 1e-9, 3e-5, 1e-3],
    "motor_efficiency": 0.5,
    "valve_power_w": 2.0,
}
BATTERY = {"min_mm": -30.0, "max_mm": 30.0, "motor_speed_rad_s": 2 * math.pi * 10.0,
           "screw_lead_m": 2.0e-3, "gear_ratio": 20.0, "motor_power_w": 3.0}
WINGTIP = {"step_deg": 0.1, "max_step_rate_hz": 40.0, "min_deg": -20.0, "max_deg": 20.0,
           "step_energy_j": 0.01, "holding_power_w": 0.05}
ROLL = {"min_mm": -60.0, "max_mm": 60.0, "speed_mm_s": 2.0, "motor_power_w": 1.5}


def make(cls, data, path):
    return cls.from_config(Section(dict(data), "test.yaml", path))


def run(act, seconds, dt=0.1, depth=0.0, pressure=0.0):
    for _ in range(int(round(seconds / dt))):
        act.step(dt, depth, pressure)


# ---------------------------------------------------------------- buoyancy pump
def test_pump_out_rate_falls_with_pressure_per_nam_eq9():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    d_omega = 2.0e-7 * 50.0                                  # m3/s (omega = 50 rev/s)
    for depth in (100.0, 1000.0):
        p = RHO_G * depth
        expected = (d_omega - 2.0e-13 * p) * 1e6             # cc/s
        assert pump.pump_out_rate_cc_s(p) == pytest.approx(expected, rel=1e-12)
        assert pump.piston_out_speed_m_s(p) == pytest.approx(expected * 1e-6 / 2.0e-3, rel=1e-12)
    assert pump.pump_out_rate_cc_s(RHO_G * 100) == pytest.approx(9.798964, abs=1e-6)
    assert pump.pump_out_rate_cc_s(RHO_G * 1000) == pytest.approx(7.989637, abs=1e-6)
    assert pump.pump_out_rate_cc_s(6.0e7) == 0.0             # leak 12 cc/s exceeds the 10 cc/s pump


def test_pump_pressure_loss_adds_to_sea_pressure():
    pump = make(BuoyancyPump, {**PUMP, "pressure_loss_pa": 1.0e6}, "actuators.pump")
    assert pump.pump_out_rate_cc_s(4.0e6) == pytest.approx((1e-5 - 2e-13 * 5e6) * 1e6)


def test_pump_out_stroke_moves_at_pump_rate_and_stops_on_target():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    p = 5.0e6                                                # rate (1e-5 - 1e-6) = 9 cc/s
    pump.command(45.0)
    pump.step(1.0, 500.0, p)
    assert pump.position == pytest.approx(9.0) and pump.velocity == pytest.approx(9.0)
    assert not pump.is_idle
    run(pump, 10.0, dt=0.5, depth=500.0, pressure=p)
    assert pump.position == 45.0 and pump.is_idle and pump.power_w == 0.0   # no overshoot


def test_pump_retraction_follows_quartic():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    coeffs = PUMP["retract_quartic"]
    for depth in (0.0, 50.0, 200.0, 600.0, 1000.0):
        v_b = np.polyval(coeffs, depth)
        assert pump.retract_speed_m_s(depth) == pytest.approx(v_b, rel=1e-12)
        assert pump.retract_rate_cc_s(depth) == pytest.approx(2.0e-3 * v_b * 1e6, rel=1e-12)
    neg = make(BuoyancyPump, {**PUMP, "retract_quartic": [0, 0, 0, -1e-4, 0]}, "actuators.pump")
    assert neg.retract_rate_cc_s(100.0) == 0.0               # v_b clamped at 0


def test_pump_retract_stroke_uses_valve_power_and_depth_rate():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    pump.reset(100.0)
    pump.command(-100.0)
    depth = 200.0
    rate = 2.0e-3 * np.polyval(PUMP["retract_quartic"], depth) * 1e6   # cc/s
    pump.step(1.0, depth, RHO_G * depth)
    assert pump.velocity == pytest.approx(-rate)
    assert pump.position == pytest.approx(100.0 - rate)
    assert pump.power_w == pytest.approx(2.0)
    assert pump.energy_j == pytest.approx(2.0)


def test_pump_energy_includes_p_dv_work():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    p = 1.0e7                                                # 10 MPa, about 1000 m
    pump.command(100.0)
    run(pump, 60.0, dt=0.5, depth=1000.0, pressure=p)
    assert pump.position == 100.0
    assert pump.energy_j >= p * 100e-6 / 0.5                 # P*dV/eta = 2 kJ at the least
    q = 1e-5 - 2e-13 * p                                     # 8 cc/s -> 12.5 s of pumping
    expected = p * 1e-5 / 0.5 * (100e-6 / q)                 # shaft flow includes the leak
    assert pump.energy_j == pytest.approx(expected, rel=1e-9)
    assert expected == pytest.approx(2500.0)


def test_pump_stalls_when_leak_exceeds_displacement_but_draws_power():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    pump.command(50.0)
    pump.step(1.0, 6000.0, 6.0e7)
    assert pump.position == 0.0 and not pump.is_idle
    assert pump.power_w == pytest.approx(6.0e7 * 1e-5 / 0.5)


def test_pump_limits_clamp_and_report():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    assert pump.command(400.0) == 250.0 and pump.last_command_clamped
    assert pump.command(-999.0) == -250.0 and pump.last_command_clamped
    assert pump.command(10.0) == 10.0 and not pump.last_command_clamped
    pump.command(250.0)
    run(pump, 100.0, dt=1.0, pressure=1e6)
    assert pump.position == 250.0


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_commands_raise_and_keep_target(bad):
    acts = [make(BuoyancyPump, PUMP, "p"), make(LeadScrewBattery, BATTERY, "b"),
            make(WingtipStepper, WINGTIP, "w"), make(RollMass, ROLL, "r")]
    for act in acts:
        good = act.command(1.0)
        with pytest.raises(ValueError):
            act.command(bad)
        assert act.target == good


def test_stuck_actuator_does_not_move_but_draws_power():
    pump = make(BuoyancyPump, PUMP, "actuators.pump")
    pump.stuck = True
    pump.reset(50.0)
    pump.command(0.0)
    pump.step(2.0, 100.0, RHO_G * 100)
    assert pump.position == 50.0 and pump.power_w == 2.0 and pump.energy_j == 4.0
    roll = make(RollMass, ROLL, "actuators.roll_mass")
    roll.stuck = True
    roll.command(10.0)
    roll.step(1.0, 0.0, 0.0)
    assert roll.position == 0.0 and roll.power_w == 1.5


# ---------------------------------------------------------------- lead-screw battery
def test_battery_speed_is_omega_lead_over_gear_ratio():
    bat = make(LeadScrewBattery, BATTERY, "actuators.battery")
    # Nam Eq. 11 with omega = 10 rev/s: 10 * 2 mm / 20 = 1 mm/s
    assert bat.speed_mm_s == pytest.approx(10.0 * 2.0e-3 / 20.0 * 1e3)
    bat.command(5.0)
    bat.step(2.0, 0.0, 0.0)
    assert bat.position == pytest.approx(2.0) and bat.velocity == pytest.approx(1.0)
    assert bat.power_w == 3.0
    bat.step(4.0, 0.0, 0.0)   # 3 mm left: arrives after 3 s of the 4 s step
    assert bat.position == 5.0 and bat.is_idle
    assert bat.energy_j == pytest.approx(3.0 * 5.0)
    assert bat.power_w == pytest.approx(3.0 * 3.0 / 4.0)


def test_battery_deadband_holds():
    bat = make(LeadScrewBattery, BATTERY, "actuators.battery")
    bat.command(0.4)
    bat.step(1.0, 0.0, 0.0)
    assert bat.position == 0.0 and bat.is_idle and bat.power_w == 0.0 and bat.energy_j == 0.0
    bat.command(-0.6)
    bat.step(1.0, 0.0, 0.0)
    assert bat.position == pytest.approx(-0.6)
    assert bat.command(-80.0) == -30.0 and bat.last_command_clamped


# ---------------------------------------------------------------- roll mass
def test_roll_mass_rate_limited_servo():
    roll = make(RollMass, ROLL, "actuators.roll_mass")
    assert roll.command(70.0) == 60.0 and roll.last_command_clamped
    run(roll, 10.0, dt=0.1)
    assert roll.position == pytest.approx(20.0)
    run(roll, 25.0, dt=0.1)
    assert roll.position == 60.0 and roll.is_idle
    assert roll.energy_j == pytest.approx(1.5 * 30.0)


# ---------------------------------------------------------------- wingtip stepper
def test_wingtip_quantises_targets_to_whole_steps():
    tip = make(WingtipStepper, WINGTIP, "actuators.wingtip")
    assert tip.command(1.23) == pytest.approx(1.2) and not tip.last_command_clamped
    assert tip.command(25.0) == pytest.approx(20.0) and tip.last_command_clamped


def test_wingtip_rate_limit_n_steps_take_n_over_rate_seconds():
    tip = make(WingtipStepper, WINGTIP, "actuators.wingtip")
    tip.command(10.0)                          # 100 steps at 40 Hz -> 2.5 s
    dt = 0.013                                 # 0.52 steps per call: checks the fractional carry
    calls = 0
    while not tip.is_idle:
        tip.step(dt, 0.0, 0.0)
        calls += 1
        if not tip.is_idle:
            assert tip.position == pytest.approx(math.floor(40.0 * dt * calls + 1e-9) * 0.1)
    assert calls == math.ceil(100 / (40.0 * dt))
    assert (calls - 1) * dt < 2.5 <= calls * dt
    assert tip.actual == pytest.approx(10.0)
    assert tip.energy_j == pytest.approx(100 * 0.01 + 0.05 * calls * dt)


def test_wingtip_missed_steps_leave_actual_short():
    tip = make(WingtipStepper, WINGTIP, "actuators.wingtip")
    tip.missed_step_fraction = 0.25
    tip.command(10.0)                          # 100 commanded steps
    run(tip, 5.0, dt=0.05)
    assert tip.is_idle
    assert tip.position == pytest.approx(10.0)             # the controller believes 100 steps
    assert tip.actual == pytest.approx(7.5)                # 25 steps were lost
    assert tip.steps_short == 25
    with pytest.raises(ValueError):
        tip.missed_step_fraction = 1.5


def test_wingtip_stuck_loses_every_pulse_and_reset_realigns():
    tip = make(WingtipStepper, WINGTIP, "actuators.wingtip")
    tip.stuck = True
    tip.command(-1.0)
    run(tip, 1.0, dt=0.1)
    assert tip.position == pytest.approx(-1.0) and tip.actual == 0.0
    assert tip.energy_j == pytest.approx(10 * 0.01 + 0.05 * 1.0)
    tip.reset(2.0)
    assert tip.position == tip.actual == pytest.approx(2.0) and tip.is_idle


# ---------------------------------------------------------------- configuration
@pytest.mark.parametrize("cls,data,field", [
    (BuoyancyPump, PUMP, "motor_efficiency"),
    (LeadScrewBattery, BATTERY, "screw_lead_m"),
    (WingtipStepper, WINGTIP, "step_deg"),
    (RollMass, ROLL, "speed_mm_s"),
])
def test_bad_config_names_field_and_file(cls, data, field):
    missing = {k: v for k, v in data.items() if k != field}
    with pytest.raises(ConfigError, match=rf"test\.yaml.*actuators\.x\.{field}.*missing"):
        make(cls, missing, "actuators.x")
    with pytest.raises(ConfigError, match=rf"test\.yaml.*actuators\.x\.{field}.*number"):
        make(cls, {**data, field: "fast"}, "actuators.x")
    with pytest.raises(ConfigError, match=r"test\.yaml.*actuators\.x\.max_ccc.*not a known"):
        make(cls, {**data, "max_ccc": 1.0}, "actuators.x")


def test_bad_config_values():
    with pytest.raises(ConfigError, match=r"test\.yaml.*retract_quartic"):
        make(BuoyancyPump, {**PUMP, "retract_quartic": [1, 2, 3]}, "actuators.pump")
    with pytest.raises(ConfigError, match=r"test\.yaml.*motor_efficiency"):
        make(BuoyancyPump, {**PUMP, "motor_efficiency": 1.2}, "actuators.pump")
    with pytest.raises(ConfigError, match=r"test\.yaml.*max_cc.*min_cc"):
        make(BuoyancyPump, {**PUMP, "max_cc": -300.0}, "actuators.pump")


def test_actuators_from_config():
    sec = Section({"pump": PUMP, "wingtip": WINGTIP}, "test.yaml", "actuators")
    acts = actuators_from_config(sec)
    assert set(acts) == {"pump", "wingtip"}
    assert isinstance(acts["pump"], BuoyancyPump) and acts["wingtip"].name == "wingtip"
    with pytest.raises(ConfigError, match=r"test\.yaml.*actuators\.rudder"):
        actuators_from_config(Section({"rudder": {}}, "test.yaml", "actuators"))
    with pytest.raises(ConfigError, match=r"test\.yaml.*actuators\.battery\.gear_ratio"):
        actuators_from_config(Section({"battery": {**BATTERY, "gear_ratio": None}}, "test.yaml",
                                      "actuators"))
