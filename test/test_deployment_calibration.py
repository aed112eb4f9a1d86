"""Issue 22 (part B): class priors and the deployment's trim, the prior–data conflict check, and the verdict
of a model that does not fly (exit code, --json), on real Slocum files and a re-ballast case made from
them."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from glider_sim.cli.gap import EXIT_DOES_NOT_FLY
from glider_sim.cli.main import main as gap_main
from glider_sim.config import ConfigError
from glider_sim.engine.priors import Prior, override_sd
from glider_sim.engine.vehicle import load_vehicle
from glider_sim.gap import report
from glider_sim.gap.calibrate import CONFLICT_Z, given_estimate, select_identifiable, start_point, widened_sd
from glider_sim.gap.data import load_measured
from glider_sim.gap.flight_check import measured_depth_rate
from glider_sim.gap.segment import segment
from glider_sim.gap.workflow import TRIM_HOURS, pilot_trim, run_gap, updated_vehicle_raw

ROOT = Path(__file__).resolve().parent.parent
G2 = ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml"
_CANDIDATES = [Path(os.environ["GLIDER_SIM_SHARED"])] if "GLIDER_SIM_SHARED" in os.environ else []
_CANDIDATES += [ROOT.parent / "shared"]
SLOCUM = next((c / "data" / "slocum" for c in _CANDIDATES if (c / "data" / "slocum").is_dir()),
              _CANDIDATES[-1] / "data" / "slocum")
COMET = SLOCUM / "comet2019"
SEG154 = COMET / "dbd" / "comet-2019-222-02-154.dbd"
needs_comet = pytest.mark.skipif(not SEG154.exists(), reason="shared comet 2019 data not present")
PEER_VG_154 = 0.071549      # gliderflight's glidertrim on this file (results/peer_glidertrim.md)


def test_the_g2_priors_describe_the_class_not_the_last_deployment():
    """The trim priors cover re-ballasting between seas: 1004-1028 kg/m³ moves V0 = m/ρ by −0.4 to +2.0 %,
    i.e. within 3 of the prior's sd; the battery's neutral position spans an inch between G2s."""
    v = load_vehicle(G2)
    p = v.priors["neutral_volume_m3"]
    for rho in (1004.0, 1028.0):
        assert abs(p.z(v.total_mass / rho)) < 3.0, rho
    assert v.priors["battery_neutral_position_m"].sd >= 0.0127 - 1e-9
    assert all(pr.source for pr in v.priors.values())


def test_widening_gives_the_evidence_maximising_sd_and_never_narrows():
    # an estimate 12 prior sd away, known to 0.1 sd: the prior is widened to √(12² − 0.1²) of its sd
    assert widened_sd({"z_data": 12.0, "sd_data": 0.1}) == pytest.approx(math.sqrt(144.0 - 0.01))
    # an estimate within its own sd of the prior: the prior is kept
    assert widened_sd({"z_data": 0.5, "sd_data": 2.0}) == 1.0
    assert CONFLICT_Z == 3.0


def test_a_parameter_whose_prior_the_data_reject_is_never_held():
    """The identifiability rule holds the column the data barely see; a parameter whose prior the data
    reject (the `always` set) stays fitted even so."""
    rng = np.random.default_rng(3)
    J = np.column_stack([rng.normal(0, 5.0, 200), rng.normal(0, 0.02, 200)])
    assert select_identifiable(J, ["K_D0", "neutral_volume_m3"])[0] == ["K_D0"]
    fitted, held = select_identifiable(J, ["K_D0", "neutral_volume_m3"], {"neutral_volume_m3"})
    assert fitted == ["K_D0", "neutral_volume_m3"] and not held


def test_the_calibration_starts_from_the_trim_it_is_given():
    v = load_vehicle(G2)
    m = load_measured(SEG154, v, COMET / "cac") if SEG154.exists() else None
    if m is None:
        pytest.skip("shared comet 2019 data not present")
    todo = ["neutral_volume_m3", "battery_neutral_position_m", "K_D0"]
    start = start_point(v, m, todo, v.priors, {"battery_neutral_position_m": 0.435})
    assert start["battery_neutral_position_m"] == 0.435
    rho = float(np.nanmedian(m.col("density_kgm3")))
    assert start["neutral_volume_m3"] == pytest.approx(v.total_mass / rho)        # re-ballasted for its water
    assert start_point(v, m, todo, v.priors, {"neutral_volume_m3": 0.0728})["neutral_volume_m3"] == 0.0728
    with pytest.raises(ConfigError) as exc:
        start_point(v, m, todo, v.priors, {"ballast": 1.0})
    assert exc.value.source == "trim" and exc.value.field == "ballast"


def test_the_updated_vehicle_keeps_the_class_priors_and_records_the_trim(tmp_path):
    v = load_vehicle(G2)
    cal = {"values": {"neutral_volume_m3": 0.0728, "battery_neutral_position_m": 0.435, "K_D0": 10.3},
           "posterior_sd": {"neutral_volume_m3": 2e-6, "battery_neutral_position_m": 7e-4, "K_D0": 0.2},
           "fitted": ["neutral_volume_m3", "battery_neutral_position_m", "K_D0"], "held": {"K_D": "held"},
           "trim": {"neutral_volume_m3": 0.0728, "battery_neutral_position_m": 0.435},
           "rejected": {"neutral_volume_m3": {"prior": 0.071556, "prior_sd": 1e-4, "data": 0.07281,
                                              "data_sd": 3e-6, "widened_sd": 1.2e-3, "value": 0.0728,
                                              "distance": 12.0, "dist": "normal"}}}
    raw = updated_vehicle_raw(v, {}, cal, "some.dbd", True)
    path = tmp_path / "vehicle_updated.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    again = load_vehicle(path)
    assert again.neutral_volume_m3 == 0.0728                          # the calibrated vehicle flies as fitted
    assert float(again.battery.position_m[0]) == 0.435
    for name, prior in v.priors.items():                                # ... and its priors are the class's
        assert (again.priors[name].value, again.priors[name].sd) == (prior.value, prior.sd), name
    dep = raw["deployment"]
    assert dep["trim"]["neutral_volume_m3"] == 0.0728 and dep["data"] == "some.dbd"
    assert dep["priors_rejected"]["neutral_volume_m3"]["prior_sd"] == 1e-4


def test_measured_depth_rate_is_the_centred_slope():
    t = np.arange(0.0, 200.0, 4.0)
    rate = measured_depth_rate(t, 0.15 * t + 3.0)
    assert np.allclose(rate[np.isfinite(rate)], 0.15) and np.isnan(rate[0]) and np.isnan(rate[-1])


@pytest.mark.slow
@needs_comet
def test_a_vehicle_one_percent_heavy_does_not_fly_and_the_exit_code_says_so(tmp_path, capsys):
    """The comet file with the G2 whose neutral volume is 1 % too small (a glider ballasted for water
    ~10 kg/m³ denser), calibrated on its drag alone (which cannot make up a buoyancy error): the hindcast
    misses the depth rate, the verdict says so first, names no effect, and `gap` exits with
    EXIT_DOES_NOT_FLY."""
    raw = yaml.safe_load(G2.read_text())
    raw["neutral_volume_m3"] = 0.99 * raw["neutral_volume_m3"]
    wrong = tmp_path / "g2_heavy.yaml"
    wrong.write_text(yaml.safe_dump(raw))
    code = gap_main(["gap", "--measured", str(SEG154), "--vehicle", str(wrong), "--out", str(tmp_path / "o"),
                     "--cache-dir", str(COMET / "cac"), "--calibrate", "K_D0", "--json"])
    r = json.loads(capsys.readouterr().out)
    assert code == EXIT_DOES_NOT_FLY == 3
    assert r["flies"] is False and r["named_effects"] == []
    assert r["verdict"].startswith("the calibrated model does not reproduce the flight")
    f = r["flight"]
    assert "depth rate" in f["misses"] and f["depth_rate_rmse_mps"] > f["depth_rate_allowed_mps"]
    assert "**no**" in (tmp_path / "o" / "report.md").read_text()


def _reballasted(v, drho: float):
    """comet 154 as if flown in water drho kg/m³ lighter: the density column lowered, everything else as
    measured (the glider then needs a neutral volume larger by V0·ρ/(ρ − drho))."""
    m = load_measured(SEG154, v, COMET / "cac")
    rho = m.cols["density_kgm3"]
    m.cols["density_kgm3"] = rho - drho
    return m, float(np.nanmedian(rho))


@pytest.mark.slow
@needs_comet
@pytest.mark.parametrize("tight", [True, False], ids=["too-tight prior", "class prior"])
def test_a_reballast_is_found_and_the_trim_change_recovered(tight):
    """The comet 154 yos in water 20 kg/m³ lighter. From the class priors, and from the last
    deployment's 100 cc prior (which the data must reject and widen): the neutral-volume change against
    glidertrim's own Vg on the unchanged file is recovered within 10 %, the model flies, and nothing but
    the ocean current is named (no trim effect on top of a calibrated trim)."""
    v = load_vehicle(G2)
    if tight:
        v.priors = override_sd(v.priors, ["neutral_volume_m3=1e-4"])
    m, rho = _reballasted(v, 20.0)
    r = run_gap(m, v, "auto")
    cal = r["calibration"]
    expected = PEER_VG_154 * (rho / (rho - 20.0) - 1.0)
    found = cal["values"]["neutral_volume_m3"] - PEER_VG_154
    assert abs(found / expected - 1.0) < 0.10, (found, expected)
    assert "neutral_volume_m3" in cal["fitted"]
    if tight:
        rej = cal["rejected"]["neutral_volume_m3"]
        assert rej["prior_sd"] == 1e-4 and rej["widened_sd"] > 5e-4 and rej["distance"] > CONFLICT_Z
    assert r["flies"] is True
    assert {n["name"] for n in r["named_effects"]} <= {"ocean_current"}


def test_a_trim_estimate_is_tested_against_its_prior_as_the_data_estimate_is():
    """given_estimate applies data_estimate's distance |z| / √(1 + s²) to an estimate made outside the fit:
    a precise estimate 5 prior sd away is a conflict, the same estimate with 10 prior sd of its own is not."""
    p = Prior(0.0716, 1e-4, "normal", "test")
    sharp = given_estimate(p, 0.0716 + 5e-4, 1e-5)
    assert sharp["z_data"] == pytest.approx(5.0) and sharp["sd_data"] == pytest.approx(0.1)
    assert sharp["distance"] == pytest.approx(5.0 / math.sqrt(1.01)) and sharp["distance"] > CONFLICT_Z
    assert given_estimate(p, 0.0716 + 5e-4, 1e-3)["distance"] == pytest.approx(5.0 / math.sqrt(101.0))
    lognormal = Prior(8.7, 0.25, "lognormal", "test")
    assert given_estimate(lognormal, 8.7 * math.exp(0.5), 1e-3)["z_data"] == pytest.approx(2.0)


@needs_comet
def test_the_pilot_trim_comes_from_the_first_dives_and_finds_a_reballast():
    """workflow.pilot_trim takes the steady rows of the first TRIM_HOURS only; on the comet 154 yos in
    water 18 kg/m³ lighter its neutral volume moves by the physics value m/ρ2 − m/ρ1 within 10 %."""
    v = load_vehicle(G2)
    m = load_measured(SEG154, v, COMET / "cac")
    e = pilot_trim(m, v, segment(m))
    assert not e["whole_record"] and 0.5 < e["hours"] <= TRIM_HOURS and e["dives"] >= 3 and e["climbs"] >= 3
    assert abs(e["dives"] - e["climbs"]) <= 1                 # yos: dives and climbs alternate
    assert {"neutral_volume_m3", "battery_neutral_position_m", "K_D0"} <= set(e["start"])
    assert abs(e["values"]["neutral_volume_m3"] - PEER_VG_154) < 10 * e["stderr"]["neutral_volume_m3"]
    m2, rho = _reballasted(v, 18.0)
    e2 = pilot_trim(m2, v, segment(m2))
    physics = v.total_mass / (rho - 18.0) - v.total_mass / rho
    found = e2["values"]["neutral_volume_m3"] - e["values"]["neutral_volume_m3"]
    assert abs(found / physics - 1.0) < 0.10, (found, physics)


@pytest.mark.slow
@needs_comet
def test_a_reballast_through_the_workflow_starts_from_the_trim_of_the_first_dives(tmp_path):
    """The comet 154 yos in water 18 kg/m³ lighter, `--calibrate auto` from the class priors: the
    calibration starts from the trim of the first hour, recovers the ballast change m/ρ2 − m/ρ1 (from
    glidertrim's Vg on the unchanged file) within 10 %, the model flies, nothing but the ocean current is
    named, and the --json summary and vehicle_updated.yaml's deployment block carry the trim estimate."""
    v = load_vehicle(G2)
    m, rho = _reballasted(v, 18.0)
    r = run_gap(m, v, "auto")
    cal = r["calibration"]
    e = cal["trim_estimate"]
    assert cal["start"]["neutral_volume_m3"] == e["values"]["neutral_volume_m3"] and e["dives"] >= 3
    physics = v.total_mass / (rho - 18.0) - v.total_mass / rho
    found = cal["values"]["neutral_volume_m3"] - PEER_VG_154
    assert abs(found / physics - 1.0) < 0.10, (found, physics)
    assert r["flies"] is True
    assert {n["name"] for n in r["named_effects"]} <= {"ocean_current"}, r["verdict"]
    out = report.write(r, tmp_path / "o")
    assert out["calibration"]["trim_estimate"]["rows"] == e["rows"]
    dep = yaml.safe_load((tmp_path / "o" / "vehicle_updated.yaml").read_text())["deployment"]
    assert dep["trim_estimate"]["values"] == pytest.approx(e["values"])


def test_the_pitch_noise_floor_is_the_pitch_about_its_own_smooth_fit():
    """Synthetic steady runs: a slow quadratic drift per run (what a model driven by still actuators can
    follow) plus white noise of 0.5°: the floor's high-frequency part is the noise (not the drift), the
    floor adds the hindcast resolution in quadrature, and a run shorter than PITCH_MIN_ROWS is left out."""
    from types import SimpleNamespace

    from glider_sim.gap.flight_check import PITCH_MIN_ROWS, pitch_noise_floor
    from glider_sim.gap.hindcast import Residuals
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 4000.0, 4.0)
    pitch = 25.0 * np.sign(np.sin(2 * np.pi * t / 1000.0)) + 1e-5 * (t % 500.0 - 250.0) ** 2
    pitch = pitch + rng.normal(0.0, 0.5, len(t))
    pitch[:3] += 40.0                                            # a short run, to be left out
    cols = {"pitch_deg": pitch}
    ctx = SimpleNamespace(m=SimpleNamespace(t=t, col=cols.__getitem__))
    # the legs are 125 rows long; runs inside them, and a window break inside an unbroken row run
    rows = np.concatenate([np.arange(0, 3), np.arange(10, 120), np.arange(130, 245), np.arange(380, 495)])
    win = np.concatenate([np.zeros(3, int), np.ones(110, int), np.full(115, 2), np.full(115, 3)])
    win[3 + 110 + 115 + 60:] = 4
    res = Residuals(values={"pitch": np.zeros(len(rows))}, rows={"pitch": rows}, window={"pitch": win})
    f = pitch_noise_floor(ctx, res, 0.12)
    assert 3 < PITCH_MIN_ROWS and f["rows"] == len(rows) - 3
    assert f["high_frequency_deg"] == pytest.approx(0.5, rel=0.08)
    assert f["floor_deg"] == pytest.approx(math.hypot(f["high_frequency_deg"], 0.12))
    assert pitch_noise_floor(ctx, Residuals(), 0.12)["rows"] == 0


AMADEUS = SLOCUM / "amadeus-2014-204-05-000.dbd"


@pytest.mark.slow
@pytest.mark.skipif(not AMADEUS.exists(), reason="shared amadeus 2014 data not present")
def test_a_held_out_deployment_flies_within_its_pitch_noise_floor_and_unbiased():
    """amadeus 2014 (a different glider and year from the comet files the G2 was derived from, and not one
    the flight check's thresholds were chosen on), `--calibrate auto` from the class priors: K_M starts
    from the deployment's pump-to-pitch gain and is not left at the class value, the calibrated 6-DOF
    reproduces the pitch within the data's pitch noise floor (flight_check.pitch_noise_floor), and the
    vertical water velocity is unbiased within 0.5 cm/s on dives and on climbs (issue 22's done-when)."""
    v = load_vehicle(G2)
    r = run_gap(load_measured(AMADEUS, v, SLOCUM / "cac"), v, "auto")
    cal = r["calibration"]
    k_m = cal["trim_estimate"]["values"]["K_M"]
    assert cal["start"]["K_M"] == k_m and abs(k_m - v.hydro["K_M"]) > 10.0
    assert cal["values"]["K_M"] != v.hydro["K_M"]
    f = r["flight"]
    assert r["flies"] is True
    assert f["pitch_within_floor"] and f["pitch_rmse_deg"] <= f["pitch_noise_floor_deg"], f
    assert abs(f["w_water_mean_dive_mps"]) < 0.005 and abs(f["w_water_mean_climb_mps"]) < 0.005, f


def test_the_report_gives_the_pitch_against_its_noise_floor():
    """The report's flight section says whether the pitch is within its noise floor, and is silent where
    no floor was found (a record without pitch)."""
    f = {"pitch_rmse_deg": 1.2, "pitch_noise_floor_deg": 0.6, "pitch_within_floor": False,
         "pitch_mean_dive_deg": 0.5, "pitch_mean_climb_deg": None}
    line, = report.pitch_floor_line(f)
    assert "0.6 °" in line and "**not within**" in line and "0.5 ° / –" in line
    assert report.pitch_floor_line({**f, "pitch_noise_floor_deg": math.nan}) == []


def test_k_m_from_the_pitch_gain_needs_the_vehicles_masses_to_agree_with_the_battery_gain():
    """masses_agree: a fitted battery gain T2 within CONFLICT_Z standard errors of the vehicle's static one
    (the G2's −24.45 /m) lets the pitch gain set K_M; one beyond does not; an unfitted T2 tests nothing."""
    from types import SimpleNamespace

    from glider_sim.gap.workflow import masses_agree
    v = load_vehicle(G2)

    def fit(t2, se, fitted=True):
        return SimpleNamespace(t2_fitted=fitted, pitch_fit={"T2": t2}, pitch_stderr={"T2": se})
    assert masses_agree(fit(-26.3, 1.83), v)
    assert not masses_agree(fit(-24.45 - (CONFLICT_Z + 0.5) * 1.83, 1.83), v)
    assert masses_agree(fit(-40.0, 0.0, fitted=False), v)
