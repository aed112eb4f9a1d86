"""The model-gap workflow on real Slocum data (the dbdreader project's test files): loading the dbd/ebd
pair with dbdreader and gsw, and the whole workflow end to end with --calibrate auto."""
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from glider_sim.cli.main import main as gap_main
from glider_sim.gap.data import load_measured

# the shared data sits beside the repository (../shared); GLIDER_SIM_SHARED names another place
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
SLOCUM = SHARED / "data" / "slocum"
AMADEUS = SLOCUM / "amadeus-2014-204-05-000.dbd"
ZHOU = Path(__file__).resolve().parent.parent / "config" / "vehicles" / "slocum_zhou.yaml"
pytestmark = pytest.mark.skipif(not AMADEUS.exists(), reason="shared Slocum data not present")


def test_slocum_files_load_with_units_converted():
    m = load_measured(AMADEUS)
    assert 1.1 < (m.t[-1] - m.t[0]) / 3600 < 1.3 and 4.0 < m.dt < 5.0
    assert 38.0 < np.nanmax(m.col("depth_m")) < 43.0                   # yos to ~40 m
    assert 20.0 < np.nanmax(np.abs(m.col("battery_mm"))) < 30.0          # m_battpos ±~1 inch -> mm
    assert 225.0 < np.nanmax(m.col("pump_cc")) < 240.0                   # m_ballast_pumped, cc
    rho = m.col("density_kgm3")
    assert 1022.0 < np.nanmin(rho) and np.nanmax(rho) < 1027.0           # gsw in-situ density
    assert len(m.fix_t) > 10 and np.all(np.abs(m.fix_north) < 20000)     # decimal-degree fixes, local frame


@pytest.mark.slow
def test_whole_workflow_runs_on_real_data_with_calibration(tmp_path, capsys):
    out = tmp_path / "amadeus"
    assert gap_main(["gap", "--measured", str(AMADEUS), "--vehicle", str(ZHOU), "--out", str(out),
                     "--calibrate", "auto", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    cal = r["calibration"]
    # Zhou's wingtip vehicle is not amadeus: its pitch trim is off by a battery offset of ~14 mm. The MAP
    # fit calibrates it (and the ballasting) instead of naming a pitch sensor bias
    assert {"battery_neutral_position_m", "neutral_volume_m3"} <= set(cal["fitted"])
    assert cal["at_bound"] == [] and all(math.isfinite(v) for v in cal["values"].values())
    prior = cal["prior"]["battery_neutral_position_m"]["value"]
    assert 0.005 < cal["values"]["battery_neutral_position_m"] - prior < 0.03
    assert 0.050 < cal["values"]["neutral_volume_m3"] < 0.0526        # re-ballasted for ~1024 kg/m³ sea water
    assert "K_D" in cal["held"] and "held at its prior" in cal["held"]["K_D"]   # yos cannot show induced drag
    named = {n["name"] for n in r["named_effects"]}
    assert not named & {"pitch_sensor_bias", "battery_position_bias"}
    assert r["rmse_after"]["pitch"] < 0.2 * r["rmse_before"]["pitch"]
    assert r["rmse_after"]["depth"] < 1.0 < r["rmse_before"]["depth"]
    assert r["gap_shrink"] > 0.6 and r["unexplained_channels"]
    assert r["verdict"] and (out / "report.md").exists() and (out / "vehicle_updated.yaml").exists()


SEBASTIAN = SLOCUM / "sebastian-2014-204-05-000.dbd"
G2 = ZHOU.with_name("slocum_g2_shallow.yaml")


@pytest.mark.slow
def test_another_g2_with_its_trim_prior_widened_calibrates_the_trim(tmp_path, capsys):
    """The G2 file is comet's glider; sebastian (2014) is another G2 whose trim it does not tell. With a
    1 mm battery-neutral prior the search named a −20° pitch sensor bias; with `--prior
    battery_neutral_position_m=0.0127` (0.5 in, now also the file's class prior) the trim is calibrated,
    +25 mm (0.435 ± 0.0007 m measured), pitch RMSE 27.8° -> 2.6°, heading 102° -> 6.5°, and no sensor
    bias is named."""
    out = tmp_path / "sebastian"
    assert gap_main(["gap", "--measured", str(SEBASTIAN), "--vehicle", str(G2), "--out", str(out),
                     "--calibrate", "auto", "--prior", "battery_neutral_position_m=0.0127", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    cal = r["calibration"]
    assert cal["prior"]["battery_neutral_position_m"]["sd"] == 0.0127
    assert 0.015 < cal["values"]["battery_neutral_position_m"] - 0.41034 < 0.035
    assert [n["name"] for n in r["named_effects"]] == ["ocean_current"]
    assert r["rmse_after"]["pitch"] < 0.15 * r["rmse_before"]["pitch"]
    assert r["rmse_after"]["heading"] < 0.15 * r["rmse_before"]["heading"]


@pytest.mark.parametrize("item, says", [("K_Q=1", "expected NAME=SD"), ("K_D0", "expected NAME=SD"),
                                        ("K_D0=-1", "positive number"), ("K_D0=abc", "positive number")])
def test_a_bad_prior_override_is_refused_with_the_option_named(tmp_path, capsys, item, says):
    assert gap_main(["gap", "--measured", str(SEBASTIAN), "--vehicle", str(G2), "--out", str(tmp_path),
                     "--prior", item]) != 0
    err = capsys.readouterr().err
    assert "--prior" in err and says in err
