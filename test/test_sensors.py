import math

import numpy as np
import pytest

from glider_sim.config import ConfigError, Section
from glider_sim.engine.environment import Environment
from glider_sim.engine.sensors import SensorSuite
from glider_sim.engine.state import VehicleState

ENV = Environment.from_config(Section({
    "density": {"kind": "table", "depth_m": [0, 100, 1000], "density_kgm3": [1022, 1026, 1028]},
    "seabed": {"kind": "constant", "depth_m": 500.0},
    "origin_lat_deg": 45.0, "origin_lon_deg": -60.0}, "env.yaml", "environment"))

KEYS = {"depth_m", "pressure_dbar", "roll_rad", "pitch_rad", "heading_rad", "p_radps", "q_radps",
        "r_radps", "specific_force", "altitude_m", "gps"}

NOISY = {"pressure": {"noise_std": 0.05}, "imu": {"noise_std": 0.01, "rate_noise_std": 0.001,
         "accel_noise_std": 0.02}, "compass": {"noise_std": 0.02}, "altimeter": {"noise_std": 0.3},
         "gps": {"noise_m": 5.0, "acquisition_s": 0.0}}


def suite(cfg=None, seed=0, env=ENV):
    return SensorSuite.from_config(Section(cfg, "sensors.yaml", "sensors"), env, seed)


def state(**kw):
    base = dict(t=100.0, north_m=120.0, east_m=-40.0, depth_m=300.0, roll_rad=0.05, pitch_rad=-0.4,
                heading_rad=2.0, p_radps=0.01, q_radps=-0.02, r_radps=0.03,
                specific_force_body=np.array([0.5, -0.1, -9.7]))
    base.update(kw)
    return VehicleState(**base)


def test_defaults_read_truth_exactly():
    s, st = suite(), state(depth_m=420.0)
    r = s.sample(st, 1.0)
    assert set(r) == KEYS
    assert r["depth_m"] == st.depth_m and r["pressure_dbar"] == ENV.pressure_pa(420.0) / 1e4
    assert (r["roll_rad"], r["pitch_rad"], r["heading_rad"]) == (st.roll_rad, st.pitch_rad, st.heading_rad)
    assert (r["p_radps"], r["q_radps"], r["r_radps"]) == (st.p_radps, st.q_radps, st.r_radps)
    np.testing.assert_array_equal(r["specific_force"], st.specific_force_body)
    assert r["specific_force"] is not st.specific_force_body
    assert r["altitude_m"] == pytest.approx(80.0 / (math.cos(0.05) * math.cos(-0.4)))
    assert r["gps"] is None


def test_pressure_hydrostatic_value():
    r = suite().sample(state(depth_m=100.0), 1.0)
    assert r["pressure_dbar"] == pytest.approx(9.81 * 100 * (1022 + 1026) / 2 / 1e4, rel=1e-12)


def readings(seed, n=50):
    s = suite(NOISY, seed)
    out = []
    for _ in range(n):
        r = s.sample(state(depth_m=420.0, antenna_depth_m=-0.2), 1.0)
        out.append([r["depth_m"], r["pressure_dbar"], r["roll_rad"], r["pitch_rad"], r["heading_rad"],
                    r["q_radps"], r["altitude_m"], *r["specific_force"], r["gps"]["north_m"]])
    return np.array(out)


def test_noise_is_seeded():
    a, b, c = readings(7), readings(7), readings(8)
    assert np.all(np.isfinite(a))
    np.testing.assert_array_equal(a, b)
    assert np.all(a != c)


def test_noise_has_configured_std():
    s, st = suite({"pressure": {"noise_std": 0.05}, "imu": {"noise_std": 0.01}}, seed=3), state()
    r = [s.sample(st, 1.0) for _ in range(4000)]
    p = np.array([x["pressure_dbar"] for x in r]) - ENV.pressure_pa(300.0) / 1e4
    pitch = np.array([x["pitch_rad"] for x in r]) - st.pitch_rad
    assert abs(p.mean()) < 0.005 and p.std() == pytest.approx(0.05, rel=0.05)
    assert pitch.std() == pytest.approx(0.01, rel=0.05)
    assert all(x["roll_rad"] != st.roll_rad for x in r[:10])
    assert all(x["q_radps"] == st.q_radps and x["heading_rad"] == st.heading_rad for x in r)  # not configured


def test_depth_noise_follows_pressure_noise():
    s = suite({"pressure": {"noise_std": 0.1}}, seed=1)
    for _ in range(20):
        r = s.sample(state(), 1.0)
        assert r["depth_m"] == pytest.approx(ENV.depth_from_pressure(r["pressure_dbar"] * 1e4), abs=1e-9)
        assert r["depth_m"] != 300.0 and abs(r["depth_m"] - 300.0) < 1.0


def test_quantisation():
    s = suite({"pressure": {"quantum": 0.1}, "imu": {"quantum": 0.001, "accel_quantum": 0.05},
               "compass": {"quantum": math.radians(1.0)}, "altimeter": {"quantum": 0.5}})
    r = s.sample(state(depth_m=123.456), 1.0)
    assert r["pressure_dbar"] == pytest.approx(round(ENV.pressure_pa(123.456) / 1e4, 1), abs=1e-12)
    assert r["depth_m"] == pytest.approx(ENV.depth_from_pressure(r["pressure_dbar"] * 1e4))
    assert r["pitch_rad"] == pytest.approx(-0.4) and r["roll_rad"] == pytest.approx(0.05)
    np.testing.assert_allclose(r["specific_force"], [0.5, -0.1, -9.7])
    s2 = suite({"imu": {"quantum": 0.03}, "compass": {"quantum": math.radians(1.0)}})
    r2 = s2.sample(state(pitch_rad=-0.4123, heading_rad=math.radians(90.4)), 1.0)
    assert r2["pitch_rad"] == pytest.approx(-0.42) and r2["heading_rad"] == pytest.approx(math.radians(90.0))
    assert r2["p_radps"] == 0.01   # rates have their own (unset) quantum


def test_biases_and_offsets():
    s = suite()
    s.pressure.depth_offset_m = 2.5
    s.imu.pitch_bias_rad, s.compass.heading_bias_rad = math.radians(3.0), math.radians(-10.0)
    r = s.sample(state(depth_m=300.0, heading_rad=math.radians(5.0)), 1.0)
    assert r["depth_m"] == 302.5
    assert r["pressure_dbar"] == ENV.pressure_pa(302.5) / 1e4
    assert r["pitch_rad"] == pytest.approx(-0.4 + math.radians(3.0))
    assert r["heading_rad"] == pytest.approx(math.radians(355.0))       # wrapped into [0, 2 pi)
    assert 0.0 <= s.sample(state(heading_rad=-1e-18), 1.0)["heading_rad"] < 2 * math.pi


def test_altimeter_range_and_limits():
    s = suite({"altimeter": {"max_range_m": 60.0}})
    r = s.sample(state(depth_m=450.0, roll_rad=0.0, pitch_rad=math.radians(10.0)), 1.0)
    assert r["altitude_m"] == pytest.approx(50.0 / math.cos(math.radians(10.0)), rel=1e-12)
    assert math.isnan(s.sample(state(depth_m=430.0, roll_rad=0.0, pitch_rad=0.0), 1.0)["altitude_m"])
    assert s.sample(state(depth_m=500.0, roll_rad=0.0, pitch_rad=0.0), 1.0)["altitude_m"] == 0.0
    assert math.isnan(suite().sample(state(depth_m=300.0), 1.0)["altitude_m"])   # 200 m > default 100 m
    no_bed = Environment.from_config(Section({}, "env.yaml", "environment"))
    assert math.isnan(suite(env=no_bed).sample(state(depth_m=0.0), 1.0)["altitude_m"])


def test_gps_acquisition_period_and_reset():
    s = suite({"gps": {"acquisition_s": 30.0, "period_s": 5.0}})
    up, down = state(antenna_depth_m=-0.3, north_m=1000.0, east_m=2000.0), state(antenna_depth_m=0.5)
    fixes = []
    for k in range(1, 41):
        up.t = float(k)
        fix = s.sample(up, 1.0)["gps"]
        if fix is not None:
            fixes.append(fix["t"])
    assert fixes == [30.0, 35.0, 40.0]       # first after 30 s of exposure, then every period
    assert s.sample(down, 1.0)["gps"] is None
    assert [s.sample(up, 1.0)["gps"] for _ in range(29)] == [None] * 29   # exposure timer restarted
    fix = s.sample(up, 1.0)["gps"]
    assert fix is not None and (fix["north_m"], fix["east_m"]) == (1000.0, 2000.0)
    assert (fix["lat_deg"], fix["lon_deg"]) == pytest.approx(ENV.to_latlon(1000.0, 2000.0))
    assert ENV.to_local(fix["lat_deg"], fix["lon_deg"]) == pytest.approx((1000.0, 2000.0))


def test_gps_interrupted_exposure_and_fine_steps():
    s = suite()   # defaults: 30 s acquisition, 1 s period
    up, down = state(antenna_depth_m=-0.1), state(antenna_depth_m=0.2)
    assert all(s.sample(up, 1.0)["gps"] is None for _ in range(20))
    s.sample(down, 1.0)                                             # a wave washes over the antenna
    got = [s.sample(up, 0.1)["gps"] is not None for _ in range(310)]
    assert got.index(True) == 299 and sum(got) == 2                # 30.0 s and 31.0 s of exposure


def test_gps_noise_is_horizontal_and_seeded():
    s = suite({"gps": {"noise_m": 3.0, "acquisition_s": 0.0}}, seed=5)
    fixes = [s.sample(state(antenna_depth_m=-1.0), 1.0)["gps"] for _ in range(3000)]
    dn = np.array([f["north_m"] for f in fixes]) - 120.0
    de = np.array([f["east_m"] for f in fixes]) + 40.0
    assert dn.std() == pytest.approx(3.0, rel=0.06) and de.std() == pytest.approx(3.0, rel=0.06)
    assert fixes[0]["lat_deg"] == pytest.approx(ENV.to_latlon(fixes[0]["north_m"], fixes[0]["east_m"])[0])


@pytest.mark.parametrize("cfg, field, words", [
    ({"presure": {}}, "sensors.presure", "not a known field"),
    ({"pressure": {"noise_sd": 0.1}}, "sensors.pressure.noise_sd", "not a known field"),
    ({"pressure": {"noise_std": -0.1}}, "sensors.pressure.noise_std", ">= 0"),
    ({"imu": {"rate_quantum": "fine"}}, "sensors.imu.rate_quantum", "number"),
    ({"altimeter": {"max_range_m": 0}}, "sensors.altimeter.max_range_m", "> 0"),
    ({"gps": {"period_s": 0}}, "sensors.gps.period_s", "> 0"),
    ({"gps": {"acquisition_s": None}}, "sensors.gps.acquisition_s", "number"),
    ({"compass": [1, 2]}, "sensors.compass", "mapping"),
])
def test_bad_config_names_file_and_field(cfg, field, words):
    with pytest.raises(ConfigError) as info:
        suite(cfg)
    assert info.value.source == "sensors.yaml" and info.value.field == field and words in info.value.problem
