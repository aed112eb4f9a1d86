"""Vehicle YAML: the parameters reach the actuators and the kernel as written, and bad input is
refused with a ConfigError that names the file and the dotted field."""
import copy
import math

import numpy as np
import pytest
import yaml

from glider_sim.config import ConfigError
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.actuators import build_actuators
from glider_sim.engine.simulator import Simulator
from glider_sim.engine.vehicle import config_path, load_vehicle

TSUKUYOMI = config_path("vehicles/tsukuyomi.yaml")
ZHOU = config_path("vehicles/slocum_zhou.yaml")


@pytest.fixture(scope="module")
def raw():
    with open(TSUKUYOMI) as fh:
        return yaml.safe_load(fh)


@pytest.fixture(scope="module")
def tsukuyomi():
    return load_vehicle(TSUKUYOMI)


# ---------------------------------------------------------------- 8. pump through the vehicle config
def test_pump_out_rate_falls_with_depth_as_written(tsukuyomi, raw):
    cfg = raw["actuators"]["pump"]
    sim = Simulator(tsukuyomi)
    pump = sim.actuators["pump"]
    q_theory = cfg["pump_displacement_m3_per_rev"] * cfg["motor_speed_rad_s"] / (2 * math.pi)
    for depth in (0.0, 1000.0, 2677.0, 3000.0):
        p = sim.env.pressure_pa(depth)
        assert p == pytest.approx(1025.0 * 9.81 * depth)
        by_hand = (q_theory - cfg["leak_coeff_m3_per_s_per_pa"] * p) * 1e6
        assert pump.pump_out_rate_cc_s(p) == pytest.approx(by_hand, rel=1e-12)
    surface = pump.pump_out_rate_cc_s(0.0)
    deep = pump.pump_out_rate_cc_s(sim.env.pressure_pa(3000.0))
    assert deep < surface
    assert surface * 60 == pytest.approx(20.0, rel=0.01)          # 20 cc/min at the surface
    assert 8.0 <= deep * 60 <= 12.0                               # ~10 cc/min at depth (Nakamura Sec. VII)


def test_pump_retraction_follows_the_quartic(tsukuyomi, raw):
    cfg = raw["actuators"]["pump"]
    pump = Simulator(tsukuyomi).actuators["pump"]
    for depth in (0.0, 500.0, 1000.0, 2000.0, 3000.0):
        by_hand = np.polyval(cfg["retract_quartic"], depth) * cfg["piston_area_m2"] * 1e6
        assert pump.retract_rate_cc_s(depth) == pytest.approx(by_hand, rel=1e-12)
    assert pump.retract_rate_cc_s(1000.0) == pytest.approx(200.0, rel=0.05)   # 200 cc/s valve (Sec. VII)


def test_pump_in_simulation_moves_at_the_configured_rate(tsukuyomi):
    """Pumping out at 1000 m moves (D ω/2π − K_leak P)·t cc in t seconds."""
    sim = Simulator(tsukuyomi)
    sim.reset(depth_m=1000.0, actuators={"pump": -50.0, "battery": 0.0})
    rate = sim.actuators["pump"].pump_out_rate_cc_s(sim.env.pressure_pa(1000.0))
    sim.command("pump", 50.0)
    sim.run(60.0)
    moved = sim.actuators["pump"].actual + 50.0
    assert moved == pytest.approx(60.0 * rate, rel=0.01)           # it sinks ~2 m meanwhile
    assert sim.u_in[0] == pytest.approx(sim.actuators["pump"].actual * 1e-6)


def test_parameters_reach_the_kernel(tsukuyomi, raw):
    P = tsukuyomi.param_vector()
    masses = raw["masses"]
    total = (masses["hull"]["mass_kg"] + sum(m["mass_kg"] for m in masses["fixed"])
             + masses["battery"]["mass_kg"])
    assert total == 150.0 and P[dyn.Param.MASS] == total
    assert P[dyn.Param.V0] == pytest.approx(total / raw["reference_density_kgm3"])
    assert P[dyn.Param.KD0] == raw["hydrodynamics"]["K_D0"] and P[dyn.Param.KL] == raw["hydrodynamics"]["K_L"]
    assert P[dyn.Param.MF2] == raw["added_mass"]["sway_kg"]
    assert P[dyn.Param.MP] == masses["battery"]["mass_kg"]
    assert P[dyn.Param.MT] == 0.0                                   # no separate roll mass
    assert P[dyn.Param.REST_CLEAR] == raw["seabed_contact"]["rest_clearance_m"]
    assert tsukuyomi.battery_mm_for_cg_shift(5.0) == pytest.approx(30.0)


# ---------------------------------------------------------------- 11. bad input
def write(tmp_path, data, name="bad_vehicle.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def mutate(raw, dotted, value=None, delete=False):
    data = copy.deepcopy(raw)
    keys = dotted.split(".")
    node = data
    for k in keys[:-1]:
        node = node[k]
    if delete:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return data


@pytest.mark.parametrize("dotted, value, delete, field", [
    ("hydrodynamics.K_L", None, True, "hydrodynamics.K_L"),                     # (a) missing
    ("hull.length_m", "long", False, "hull.length_m"),                          # (b) wrong type
    ("hull.colour", "yellow", False, "hull.colour"),                            # (c) unknown key
    ("masses.battery.mass_kg", -25.0, False, "masses.battery.mass_kg"),         # (d) negative mass
    ("masses.hull.mass_kg", -1.0, False, "masses.hull.mass_kg"),
    ("actuators.pump.motor_efficiency", 1.5, False, "actuators.pump.motor_efficiency"),   # (e) actuator
    ("actuators.pump.max_ccc", 1000.0, False, "actuators.pump.max_ccc"),
    ("actuators.battery.max_mm", "far", False, "actuators.battery.max_mm"),
    ("hydrodynamics.K_D0", -1.0, False, "hydrodynamics.K_D0"),
    ("reference_density_kgm3", 5.0, False, "reference_density_kgm3"),
    ("pump_position_m", [0.0, 0.0], False, "pump_position_m"),
])
def test_bad_vehicle_field_names_file_and_field(tmp_path, raw, dotted, value, delete, field):
    path = write(tmp_path, mutate(raw, dotted, value, delete))
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    msg = str(err.value)
    assert "bad_vehicle.yaml" in msg and field in msg, msg
    assert err.value.field == field


def test_unreadable_file(tmp_path):
    with pytest.raises(ConfigError) as err:
        load_vehicle(tmp_path / "no_such_vehicle.yaml")
    assert "no_such_vehicle.yaml" in str(err.value)


def test_not_yaml(tmp_path):
    path = tmp_path / "garbage.yaml"
    path.write_text("name: [unclosed\n  masses: {: :\n")
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert "garbage.yaml" in str(err.value)


def test_top_level_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError) as err:
        load_vehicle(path)
    assert "list.yaml" in str(err.value)


def test_shipped_vehicles_load(raw):
    for path in (TSUKUYOMI, ZHOU):
        v = load_vehicle(path)
        acts = build_actuators(v)
        assert {"pump", "battery", "roll_mass"} <= set(acts)
    assert "wingtip" in build_actuators(load_vehicle(ZHOU))
