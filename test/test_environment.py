import math

import gsw
import numpy as np
import pytest
from scipy.integrate import quad

from glider_sim.config import ConfigError, Section
from glider_sim.engine.environment import Environment, G
from glider_sim.engine.frames import R_EARTH


def env(**cfg):
    return Environment.from_config(Section(cfg, "env.yaml", "environment"))


def test_defaults():
    e = Environment.from_config(Section(None, "env.yaml", "environment"))
    assert e.density(0.0) == e.density(3000.0) == 1025.0
    assert e.temperature(500.0) == 10.0 and e.salinity(500.0) == 35.0
    assert e.current_ned(100.0) == (0.0, 0.0, 0.0)
    assert e.seabed_depth(1e4, -1e4) == math.inf
    assert e.latitude_deg == e.origin_lat_deg == e.origin_lon_deg == 0.0
    assert e.to_latlon(0.0, 0.0) == (0.0, 0.0)


def test_constant_density_pressure_and_inverse():
    e = env(density={"kind": "constant", "value_kgm3": 1025})
    assert e.pressure_pa(1000.0) == pytest.approx(1025 * 9.81 * 1000, rel=1e-12)
    assert e.pressure_pa(0.0) == 0.0
    for z in (-0.5, 0.0, 0.3, 57.0, 1000.0):
        assert e.depth_from_pressure(e.pressure_pa(z)) == pytest.approx(z, abs=1e-9)


def test_table_density_interpolation_and_hydrostatic_integral():
    e = env(density={"kind": "table", "depth_m": [10, 100, 1000], "density_kgm3": [1020, 1025, 1030]})
    assert e.density(0.0) == 1020.0            # held above the first knot
    assert e.density(55.0) == pytest.approx(1022.5)
    assert e.density(550.0) == pytest.approx(1027.5)
    assert e.density(5000.0) == 1030.0         # held below the last knot
    assert e.pressure_pa(100.0) == pytest.approx(G * (1020 * 10 + (1020 + 1025) / 2 * 90), rel=1e-12)
    for z in (3.0, 60.0, 700.0, 1500.0):
        exact = G * quad(e.density, 0.0, z, points=[10, 100, 1000])[0]
        assert e.pressure_pa(z) == pytest.approx(exact, rel=1e-10)
        assert e.depth_from_pressure(e.pressure_pa(z)) == pytest.approx(z, abs=1e-9)


def test_gsw_density_matches_teos10():
    e = env(density={"kind": "gsw"})   # default T = 10 C, S = 35, latitude 0
    z = -gsw.z_from_p(1000.0, 0.0)
    sa = gsw.SA_from_SP(35.0, 1000.0, 0.0, 0.0)
    rho = gsw.rho(sa, gsw.CT_from_t(sa, 10.0, 1000.0), 1000.0)
    assert rho == pytest.approx(1031.44, abs=0.01)
    assert e.density(z) == pytest.approx(rho, abs=0.05)
    # gauge pressure is the hydrostatic integral (g = 9.81); close to gsw.p_from_z (which uses g(lat))
    assert e.pressure_pa(1000.0) == pytest.approx(G * quad(e.density, 0, 1000, limit=200)[0], rel=1e-6)
    assert e.pressure_pa(1000.0) / 1e4 == pytest.approx(gsw.p_from_z(-1000.0, 0.0), rel=5e-3)


def test_gsw_density_follows_temperature_and_salinity_profiles():
    e = env(density={"kind": "gsw"}, latitude_deg=45,
            temperature={"kind": "table", "depth_m": [0, 200], "temperature_c": [20, 4]},
            salinity={"kind": "table", "depth_m": [0, 200], "salinity_psu": [34, 35]})
    assert e.temperature(100.0) == pytest.approx(12.0) and e.salinity(100.0) == pytest.approx(34.5)
    p = gsw.p_from_z(-100.0, 45.0)
    sa = gsw.SA_from_SP(34.5, p, 0.0, 45.0)
    assert e.density(100.0) == pytest.approx(gsw.rho(sa, gsw.CT_from_t(sa, 12.0, p), p), abs=1e-3)
    assert e.density(0.0) < e.density(100.0) < e.density(200.0)


def test_current_table_interpolates_and_clamps():
    e = env(current={"kind": "table", "depth_m": [0, 100, 200], "east_mps": [0.2, 0.0, -0.1],
                     "north_mps": [0.1, 0.3, 0.3]})
    assert e.current_ned(50.0) == pytest.approx((0.2, 0.1, 0.0))
    assert e.current_ned(150.0) == pytest.approx((0.3, -0.05, 0.0))
    assert e.current_ned(-5.0) == pytest.approx((0.1, 0.2, 0.0))
    assert e.current_ned(900.0) == pytest.approx((0.3, -0.1, 0.0))
    u = env(current={"kind": "uniform", "east_mps": 0.25, "north_mps": -0.1})
    assert u.current_ned(321.0) == (-0.1, 0.25, 0.0)


GRID = {"kind": "grid", "east_m": [0, 100, 300], "north_m": [0, 50],
        "depth_m": [[100, 200, 300], [110, 220, 400]]}   # [north][east]


def test_seabed_grid_bilinear_and_clamped():
    e = env(seabed=GRID)
    assert e.seabed_depth(25.0, 50.0) == pytest.approx((100 + 200 + 110 + 220) / 4)   # cell centre
    assert e.seabed_depth(25.0, 200.0) == pytest.approx((200 + 300 + 220 + 400) / 4)
    assert e.seabed_depth(50.0, 100.0) == pytest.approx(220.0)                         # a node
    assert e.seabed_depth(0.0, 150.0) == pytest.approx(225.0)                          # along an edge
    assert e.seabed_depth(-1e3, -1e3) == pytest.approx(100.0)                          # clamped
    assert e.seabed_depth(1e3, 1e3) == pytest.approx(400.0)
    t = e.seabed_tables()
    assert t["depth"].shape == (2, 3) and t["depth"][1, 2] == 400.0
    np.testing.assert_array_equal(t["east"], [0, 100, 300])
    np.testing.assert_array_equal(t["north"], [0, 50])


def test_seabed_constant_and_none_tables():
    e = env(seabed={"kind": "constant", "depth_m": 850})
    assert e.seabed_depth(1e5, 3.0) == 850.0
    t = e.seabed_tables()
    assert t["depth"].shape == (1, 1) and t["depth"][0, 0] == 850.0
    assert t["north"].shape == t["east"].shape == (1,)
    assert env().seabed_tables()["depth"][0, 0] == 1e9


def test_profile_tables():
    e = env(density={"kind": "table", "depth_m": [0, 33.3, 1000], "density_kgm3": [1024, 1026, 1028]},
            current={"kind": "table", "depth_m": [0, 12.5], "east_mps": [0.1, 0.0], "north_mps": [0.0, 0.2]})
    t = e.profile_tables(500.0)
    z = t["z"]
    assert set(t) == {"z", "rho", "temp_c", "pressure_pa", "cur_north", "cur_east"}
    assert z[0] == 0.0 and z[-1] == 500.0 and np.all(np.diff(z) > 0) and np.all(np.diff(z) <= 5.0 + 1e-12)
    assert 33.3 in z and 12.5 in z
    for k in t:
        assert t[k].dtype == np.float64 and t[k].shape == z.shape
    i = int(np.argmax(z > 200))
    assert t["rho"][i] == pytest.approx(e.density(z[i]))
    assert t["pressure_pa"][i] == pytest.approx(e.pressure_pa(z[i]))
    assert (t["cur_north"][i], t["cur_east"][i]) == pytest.approx(e.current_ned(z[i])[:2])
    assert np.all(t["temp_c"] == 10.0)
    with pytest.raises(ValueError):
        e.profile_tables(0.0)


def test_local_frame_round_trip():
    e = env(origin_lat_deg=60.0, origin_lon_deg=5.0)
    assert e.latitude_deg == 60.0   # gsw latitude defaults to the origin latitude
    north, east = e.to_local(61.0, 6.0)
    assert north == pytest.approx(R_EARTH * math.pi / 180)
    assert east == pytest.approx(R_EARTH * math.pi / 180 * 0.5)
    assert e.to_latlon(north, east) == pytest.approx((61.0, 6.0))
    assert e.to_latlon(*e.to_local(59.5, 4.2)) == pytest.approx((59.5, 4.2))
    w = env(origin_lat_deg=0.0, origin_lon_deg=179.9)          # across the date line
    assert w.to_latlon(*w.to_local(0.0, -179.9)) == pytest.approx((0.0, -179.9))


@pytest.mark.parametrize("cfg, field, words", [
    ({"density": {"kind": "constant"}}, "environment.density.value_kgm3", "missing"),
    ({"density": {"kind": "constant", "value_kgm3": "heavy"}}, "environment.density.value_kgm3", "number"),
    ({"density": {"kind": "table", "depth_m": [0, 10, 10], "density_kgm3": [1, 2, 3]}},
     "environment.density.depth_m", "strictly increasing"),
    ({"density": {"kind": "table", "depth_m": [0, 10], "density_kgm3": [1025]}},
     "environment.density.density_kgm3", "2 values"),
    ({"density": {"kind": "tabel"}}, "environment.density.kind", "must be one of"),
    ({"density": {"kind": "gsw", "value_kgm3": 1}}, "environment.density.value_kgm3", "not a known field"),
    ({"temperature": {"kind": "constant", "value_C": 4}}, "environment.temperature.value_C", "not a known"),
    ({"salinity": {"kind": "table", "depth_m": [0, 1], "salinity_psu": [35, None]}},
     "environment.salinity.salinity_psu", "element 1"),
    ({"current": {"kind": "uniform", "east_mps": 0.1}}, "environment.current.north_mps", "missing"),
    ({"current": {"kind": "table", "depth_m": 5, "east_mps": [0], "north_mps": [0]}},
     "environment.current.depth_m", "list"),
    ({"seabed": {"kind": "grid", "east_m": [0, 1], "north_m": [0, 1], "depth_m": [[1, 2], [3]]}},
     "environment.seabed.depth_m[1]", "2 values"),
    ({"seabed": {"kind": "grid", "east_m": [1, 0], "north_m": [0, 1], "depth_m": [[1, 2], [3, 4]]}},
     "environment.seabed.east_m", "strictly increasing"),
    ({"seabed": {"kind": "constant", "depth_m": True}}, "environment.seabed.depth_m", "number"),
    ({"latitude_deg": 91}, "environment.latitude_deg", "<= 90"),
    ({"origin_lon": 3}, "environment.origin_lon", "not a known field"),
])
def test_bad_config_names_file_and_field(cfg, field, words):
    with pytest.raises(ConfigError) as info:
        env(**cfg)
    assert info.value.source == "env.yaml" and info.value.field == field
    assert words in info.value.problem
    assert str(info.value).startswith(f"env.yaml: field '{field}'")
