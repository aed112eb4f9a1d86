"""The pitch-driven flight model (glider_sim.gap.flight_model): trim from steady segments, the steady and
dynamic 2-DOF models against gliderflight on the same real rows, closed-loop recovery of known parameters,
the re-ballast case, and the flight columns of `glider-sim hindcast`."""
from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from glider_sim.config import ConfigError
from glider_sim.engine.vehicle import load_vehicle
from glider_sim.gap import flight_model as fm
from glider_sim.gap.data import load_measured

ROOT = Path(__file__).resolve().parent.parent
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
SLOCUM = SHARED / "data" / "slocum"
COMET = SLOCUM / "comet2019" / "dbd"
G2 = load_vehicle(ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml")
CD0_PER_K = 1.0 / (0.5 * 1024.0 * 0.1)         # the G2's K = ½ ρ_ref S C with ρ_ref 1024, S 0.1 m²

needs_data = pytest.mark.skipif(not COMET.exists(), reason="shared Slocum data not present")


@pytest.fixture(scope="module")
def comet154():
    return load_measured(COMET / "comet-2019-222-02-154.dbd", G2)


@pytest.fixture(scope="module")
def amadeus():
    return load_measured(SLOCUM / "amadeus-2014-204-05-000.dbd", G2)


def _gf_data(d: fm.FlightData) -> dict:
    return dict(time=d.t.copy(), pressure=d.pressure / 1e5, pitch=d.pitch.copy(),
                buoyancy_change=d.pumped * 1e6, density=d.rho.copy(), dhdt=d.dhdt.copy())


@needs_data
def test_steady_model_is_gliderflights(comet154):
    """Same rows, same parameters: the steady glide equals gliderflight's SteadyStateGliderModel on the
    glides (|θ| > 11°; its angle of attack comes from a 100-point table, hence the tolerance)."""
    gliderflight = pytest.importorskip("gliderflight")
    d = fm.flight_data(comet154, G2)
    p = fm.FlightParams.of(G2)
    U, alpha, w = fm.steady_w(d, p)
    gf = gliderflight.SteadyStateGliderModel(rho0=1024.0)
    gf.define(mg=p.mass, Vg=p.volume, Cd0=p.K_D0 * CD0_PER_K, epsilon=p.epsilon)
    r = gf.solve(_gf_data(d))
    rows = fm.in_flight(d) & (np.abs(d.pitch) > math.radians(fm.MIN_PITCH_DEG))
    assert np.sqrt(np.mean((U - r.U)[rows] ** 2)) < 1e-3
    assert np.sqrt(np.mean((w - r.w)[rows] ** 2)) < 5e-4
    glide = rows & (U > 0)
    assert np.max(np.abs(alpha[glide] + r.alpha[glide])) < math.radians(0.05)     # FRD sign: α_gf = −α


@needs_data
def test_dynamic_model_is_gliderflights(comet154):
    """Same rows, same parameters: the dynamic glide follows gliderflight's DynamicGliderModel within a few
    mm/s (both integrate with RK45; gliderflight relaxes to rest at the surface with a 5 s time constant,
    ours starts each dive at rest)."""
    gliderflight = pytest.importorskip("gliderflight")
    d = fm.flight_data(comet154, G2)
    p = fm.FlightParams.of(G2)
    U, _, w = fm.dynamic_glide(d, p)
    gf = gliderflight.DynamicGliderModel(rho0=1024.0, k1=p.added_surge / p.mass, k2=p.added_heave / p.mass,
                                         max_CPUs=1)
    gf.define(mg=p.mass, Vg=p.volume, Cd0=p.K_D0 * CD0_PER_K, epsilon=p.epsilon)
    r = gf.solve(_gf_data(d))
    rows = fm.in_flight(d)
    assert np.sqrt(np.mean((U - r.U)[rows] ** 2)) < 5e-3
    assert np.sqrt(np.mean((w - r.w)[rows] ** 2)) < 3e-3
    # and it is not the steady model: accelerations after each inflection differ from it
    assert np.sqrt(np.mean((w - fm.steady_w(d, p)[2])[rows] ** 2)) > 3e-3


@needs_data
@pytest.mark.parametrize("model", ["steady", "dynamic"])
def test_calibration_recovers_known_ballast_and_drag(comet154, model):
    """Closed loop on real inputs (pitch, pump, density of comet 154): the depth rate a known glider flies,
    plus 1 cm/s of noise, calibrates back to its neutral volume and drag."""
    d = fm.flight_data(comet154, G2)
    truth = copy.copy(fm.FlightParams.of(G2))
    truth.volume, truth.K_D0 = 0.071700, 9.20
    w = fm.MODELS[model](d, truth)[2]
    d.dhdt = w + np.random.default_rng(3).normal(0.0, 0.01, len(w))
    start = copy.copy(truth)
    start.volume, start.K_D0 = 0.071600, 10.5
    rows = fm.steady_rows(d) if model == "steady" else fm.in_flight(d)
    if model == "dynamic":                     # the chord iteration starts from the steady fit, as in use
        start, _, _ = fm.calibrate(d, start, rows, "steady")
    fit, se, rms = fm.calibrate(d, start, rows, model)
    assert abs(fit.volume - truth.volume) < max(3 * se["volume"], 1e-6)
    assert abs(fit.K_D0 - truth.K_D0) < max(3 * se["K_D0"], 0.02 * truth.K_D0)
    assert 0.009 < rms < 0.011


@needs_data
def test_trim_on_comet_matches_glidertrim(comet154):
    """estimate_trim on comet 222-02-154 against gliderflight's glidertrim run on the same file
    (docs/slocum_g2/results/peer_glidertrim.md: Vg 0.071549 m³, Cd0 0.2087) and the peer's pitch relation
    on other dives of the deployment (T1 2013 /m³, spiral/trim_results.txt). The battery does not move
    in these yos, so T2 is the vehicle's static value and the neutral position follows from T3."""
    trim = fm.estimate_trim(comet154, G2)
    assert not trim.t2_fitted
    assert abs(trim.values["neutral_volume_m3"] - 0.071549) < 1e-5
    assert abs(trim.values["K_D0"] * CD0_PER_K / 0.2087 - 1.0) < 0.05
    assert abs(trim.pitch_fit["T1"] / 2013.0 - 1.0) < 0.05
    # the yo flies at m_battpos 0.405-0.417 in, about the vehicle's neutral 0.4073 in: within 1 mm of it
    assert abs(trim.values["battery_neutral_position_m"] - G2.battery.position_m[0]) < 1e-3
    assert trim.pitch_rms_deg < 1.0 and trim.w_rms_mps < 0.02
    assert all(v > 0 for v in trim.stderr.values())


@needs_data
def test_pitch_fit_recovers_battery_trim(amadeus):
    """A pitch made from a known relation on amadeus' own pump rows and its battery drifting ±8 mm over
    the hour (slowly enough to stay settled), plus 0.5° noise, gives T1, T2, T3 back, and the battery
    reading that levels the glider maps onto battery_neutral_position_m."""
    T1, T2, T3 = 1800.0, -26.0, -0.62          # about what amadeus flies (levels at b_p = -24 mm)
    m = copy.copy(amadeus)
    vb = m.col("pump_cc") * 1e-6
    bp = m.col("battery_mm") * 1e-3 + 0.008 * np.sin(2 * math.pi * (m.t - m.t[0]) / 3600.0)
    noise = np.random.default_rng(5).normal(0.0, math.radians(0.5), len(m.t))
    pitch = np.degrees(np.arctan(T1 * vb + T2 * bp + T3) + noise)
    m.cols = dict(m.cols, battery_mm=1e3 * bp, pitch_deg=pitch)
    trim = fm.estimate_trim(m, G2)
    assert trim.t2_fitted
    for k, v in (("T1", T1), ("T2", T2), ("T3", T3)):
        assert abs(trim.pitch_fit[k] - v) < 4 * trim.pitch_stderr[k] + 1e-9, k
    level = -T3 / T2                           # battery reading (m about the logging zero) that levels it
    expected = fm.level_battery_x(G2) - level
    assert abs(trim.values["battery_neutral_position_m"] - expected) < \
        4 * trim.stderr["battery_neutral_position_m"]


@needs_data
@pytest.mark.parametrize("delta", [20.0, -20.0])
def test_rebalance_is_recovered(comet154, delta):
    """The same rows in water 20 kg/m³ denser or lighter: the glider that flies them so is ballasted by
    ΔV = m/ρ₂ − m/ρ₁, and the re-estimated trim finds that change within 10 %."""
    trim = fm.estimate_trim(comet154, G2)
    m2 = copy.copy(comet154)
    m2.cols = dict(comet154.cols, density_kgm3=comet154.col("density_kgm3") + delta)
    trim2 = fm.estimate_trim(m2, G2)
    rho1 = trim.density_kgm3
    expected = G2.total_mass / (rho1 + delta) - G2.total_mass / rho1
    found = trim2.values["neutral_volume_m3"] - trim.values["neutral_volume_m3"]
    assert abs(found / expected - 1.0) < 0.10
    # the same glider, as far from neutral in its new water as in the old
    assert abs(trim2.weight_change_g() - trim.weight_change_g()) < 10.0
    applied = trim2.apply(G2)
    assert applied.neutral_volume_m3 == pytest.approx(trim2.values["neutral_volume_m3"])


@needs_data
def test_held_out_segment_unbiased():
    """Calibrated on comet 222-02-154, reported on 222-02-156 (same glider and ballast, two segments
    later): the dynamic model's vertical water velocity is unbiased within 0.5 cm/s on dives and on climbs,
    and its RMS is below the steady model's."""
    m_cal = load_measured(COMET / "comet-2019-222-02-154.dbd", G2)
    m_out = load_measured(COMET / "comet-2019-222-02-156.dbd", G2)
    out = {}
    for model in ("steady", "dynamic"):
        p = fm.flight_products(m_cal, G2, model).params
        out[model] = fm.flight_products(m_out, G2, model, params=p).stats()
    for phase in ("dive", "climb"):
        assert abs(out["dynamic"][phase]["mean_mps"]) < 0.005, phase
    assert out["dynamic"]["all"]["rms_mps"] < out["steady"]["all"]["rms_mps"]


def test_missing_column_is_named():
    from glider_sim.gap.data import Measured
    t = np.arange(100.0) * 4.0
    m = Measured(t, {"depth_m": np.linspace(0, 30, 100), "pitch_deg": np.full(100, -25.0)}, source="x.csv")
    with pytest.raises(ConfigError, match="pump_cc"):
        fm.flight_data(m, G2)
    products, sources = fm.hindcast_products(m, G2)
    assert products is None and "pump_cc" in sources["flight_model"]["not_used"]
    assert set(sources["columns"].values()) == {fm.SIX_DOF}


@needs_data
def test_hindcast_writes_pitch_driven_columns(tmp_path, amadeus):
    """`glider-sim hindcast` takes speed, angle of attack and vertical water velocity from the calibrated
    dynamic model and says so in the CSV header and the .flight.json sidecar."""
    out = tmp_path / "amadeus.csv"
    exe = Path(sys.executable).with_name("glider-sim")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(ROOT / ".venv" / "numba-cache"))
    vehicle = ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml"
    subprocess.run([str(exe), "hindcast", "--measured", str(SLOCUM / "amadeus-2014-204-05-000.dbd"),
                    "--vehicle", str(vehicle), "--out", str(out)],
                   check=True, env=env, capture_output=True, timeout=600)
    side = json.loads(out.with_suffix(".flight.json").read_text())
    assert set(side["columns"]) == {"speed_mps", "angle_of_attack_deg", "vertical_water_velocity_mps"}
    assert all("dynamic glide" in s for s in side["columns"].values())
    header = [line for line in out.read_text().splitlines() if line.startswith("# flight columns")]
    assert header and "dynamic glide" in header[0]
    from glider_sim.gap.measured import read_table
    data, _ = read_table(out)
    products = fm.flight_products(amadeus, G2)
    t = np.asarray(data["time_s"])
    w = np.asarray(data["vertical_water_velocity_mps"])
    expect = np.interp(t, amadeus.t, products.vertical_water_velocity_mps)
    assert np.nanmax(np.abs(w - expect)) < 1e-4
    assert side["flight_model"]["w_water"]["all"]["rms_mps"] == pytest.approx(
        products.stats()["all"]["rms_mps"], rel=1e-6)


@needs_data
def test_gap_report_summary_names_the_flight_model(amadeus):
    """The gap report's summary carries the steady pitch-driven model's name and its w_water figures."""
    from glider_sim.gap import hindcast as hc
    from glider_sim.gap import report
    from glider_sim.gap.segment import segment
    ctx = hc.make_context(amadeus, G2, segment(amadeus))
    s = report.flight_model_summary({"_ctx": ctx})
    st = fm.flight_products(amadeus, G2, "steady").stats()
    assert s["model"] == fm.MODEL_NAMES["steady"]
    assert s["w_water_rms_mps"] == pytest.approx(st["all"]["rms_mps"])
    assert s["w_water_mean_dive_mps"] == pytest.approx(st["dive"]["mean_mps"])
    assert 0.005 < s["w_water_rms_mps"] < 0.05


def test_pitch_gain_moment_gives_the_class_k_m_and_reproduces_t1():
    """The K_M that reproduces a pump-to-pitch gain T1 in the 6-DOF steady glide: at the T1 the G2's K_M
    was derived from (docs/slocum_g2/scripts/derive_vehicle.py) it is the file's K_M, a smaller T1 (a
    weaker pitch gain) needs a less negative K_M, and the steady glides at the K_M found give T1 back."""
    from glider_sim.engine.dynamics import HYDRO_INDEX
    from glider_sim.engine.effects import resolve_effects
    from glider_sim.engine.steady import solve_steady
    k_class, sd = fm.pitch_gain_moment(G2, 2013.0, 8.0, 230.0, 1024.0)
    assert k_class == pytest.approx(G2.hydro["K_M"], abs=0.5)
    assert 0.0 < sd < 5.0
    k_weak, _ = fm.pitch_gain_moment(G2, 1600.0, 8.0, 230.0, 1024.0)
    assert k_weak > k_class + 30.0
    P = resolve_effects(G2).params.copy()
    P[HYDRO_INDEX["K_M"]] = k_weak
    up, dn = (solve_steady(G2, s * 230.0, 0.0, density=1024.0, depth_m=20.0, params=P) for s in (1, -1))
    t1 = (math.tan(math.radians(up.pitch_deg)) - math.tan(math.radians(dn.pitch_deg))) / 460e-6
    assert t1 == pytest.approx(1600.0, rel=2e-3)
    with pytest.raises(ConfigError, match="pitch_fit.T1"):
        fm.pitch_gain_moment(G2, 1e5, 8.0, 230.0, 1024.0)
