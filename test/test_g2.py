"""The Slocum G2 with its rudder (config/vehicles/slocum_g2_shallow.yaml) against comet 2019, the MAP
calibration's identifiability rule, the Slocum cache-file lookup, the per-dive current and the mission
table that `glider-sim gap` reads."""
import math
import shutil

import numpy as np
import pytest
from test_gap_slocum import SLOCUM

from glider_sim.config import ConfigError
from glider_sim.engine.simulator import Simulator
from glider_sim.engine.vehicle import load_vehicle
from glider_sim.gap.calibrate import select_identifiable
from glider_sim.ros.resources import config_path

G2 = config_path("vehicles/slocum_g2_shallow.yaml")
COMET = SLOCUM / "comet2019"
SEGMENT = "comet-2019-222-02-154"
needs_comet = pytest.mark.skipif(not (COMET / "dbd" / f"{SEGMENT}.dbd").exists(),
                                 reason="shared comet 2019 data not present")


def _turn(rudder_deg: float, pump_cc: float = -230.0, seconds: float = 400.0):
    """Heading rate [rad/s] and speed through water over the last 150 s of a glide with the rudder held."""
    sim = Simulator(load_vehicle(G2))
    sim.reset(depth_m=20.0, pitch_deg=-25.0, speed_mps=0.3, actuators={"pump": pump_cc, "battery": 0.0,
                                                                        "rudder": rudder_deg})
    for name, value in (("pump", pump_cc), ("battery", 0.0), ("rudder", rudder_deg)):
        sim.command(name, value)
    headings, speeds = [], []
    while sim.t < seconds:
        sim.step(1.0)
        if sim.t > seconds - 150.0:
            st = sim.state()
            headings.append(st.heading_rad)
            speeds.append(st.speed_through_water_mps)
    rate = np.polyfit(np.arange(len(headings)), np.unwrap(headings), 1)[0]
    return rate, float(np.mean(speeds))


def test_rudder_turn_rate_matches_comet():
    """comet 2019 (docs/slocum_g2/results/rudder.md): r = k U² δ with k = 0.473 ± 0.011 on the rudder-held
    spiral 034 (U 0.317 m/s diving) and 0.473 ± 0.055 on the heading-held dive 154 (U 0.355), 0.74 on 156:
    0.048-0.060 rad/s per rad of rudder at comet's speeds. The model's turn rate per rudder, from a ±0.1 rad
    rudder (the roll-trim turn cancels in the difference), lies within 0.040-0.075."""
    delta = 0.1
    r_plus, u = _turn(math.degrees(delta))
    r_minus, _ = _turn(-math.degrees(delta))
    assert r_plus > 0.0 > r_minus                            # + rudder turns to starboard (m_fin convention)
    gain = (r_plus - r_minus) / (2.0 * delta)
    assert 0.040 < gain < 0.075, (gain, u)
    assert 0.25 < u < 0.45, u                                # comet's dives: U 0.32-0.36 m/s


def test_a_parameter_the_data_cannot_see_is_held_at_its_prior():
    """Posterior sd in prior units: (JᵀJ + I)^-1. A column the residuals do not feel leaves the sd at 1."""
    rng = np.random.default_rng(3)
    J = np.column_stack([rng.normal(size=200) * 5.0, np.zeros(200), rng.normal(size=200) * 0.02])
    fitted, held = select_identifiable(J, ["K_D0", "cg_z_mm", "K_MR"])
    assert fitted == ["K_D0"]
    assert set(held) == {"cg_z_mm", "K_MR"}
    assert "100 % of its prior sd" in held["cg_z_mm"]


@needs_comet
def test_cache_files_beside_the_data_or_named_are_found_and_missing_ones_named(tmp_path):
    from glider_sim.gap.data import find_cache_dir, load_measured
    here = tmp_path / "beside"
    here.mkdir()
    for ext in ("dbd", "ebd"):
        shutil.copy(COMET / "dbd" / f"{SEGMENT}.{ext}", here)
    files = [str(here / f"{SEGMENT}.dbd"), str(here / f"{SEGMENT}.ebd")]
    with pytest.raises(ConfigError) as err:
        find_cache_dir(files)
    assert ".cac not found in" in str(err.value) and str(here) in str(err.value)
    assert find_cache_dir(files, COMET / "cac") == str(COMET / "cac")          # --cache-dir
    for cac in (COMET / "cac").glob("*.cac"):
        shutil.copy(cac, here)
    assert find_cache_dir(files) == str(here)                                  # beside the files
    m = load_measured(here / f"{SEGMENT}.dbd", load_vehicle(G2))
    assert m.meta["cache_dir"] == str(here)
    assert 150.0 < np.nanmax(np.abs(m.col("pump_cc"))) < 233.5                 # m_ballast_pumped, ±233 cc
    assert np.nanmax(np.abs(m.col("rudder_deg"))) < 13.5                        # m_fin ±0.234 rad
    assert abs(np.nanmedian(m.col("battery_mm"))) < 1.0                         # 0.405 in about 0.4073 in


@pytest.mark.slow
def test_simulate_refuses_a_mission_file_and_mission_writes_the_gap_table(tmp_path, capsys):
    from glider_sim.cli.main import main
    from glider_sim.gap.data import load_measured
    mission = config_path("missions/virtual_mooring.yaml")
    assert main(["simulate", "--scenario", str(mission), "--out", str(tmp_path / "x.csv")]) == 2
    assert "glider-sim mission --config" in capsys.readouterr().err
    short = tmp_path / "one_cycle.yaml"      # its vehicle, tsukuyomi.yaml, is found among the shipped ones
    short.write_text(mission.read_text().replace("  cycles: 2", "  cycles: 1"))
    table = tmp_path / "mission.csv"
    main(["mission", "--config", str(short), "--out", str(tmp_path / "plots"), "--table", str(table)])
    out = capsys.readouterr().out
    assert "GPS fixes) in" in out
    m = load_measured(table)
    assert np.nanmax(m.col("depth_m")) > 2000.0                                 # the dive to the seabed
    assert len(m.fix_t) >= 2 and m.has("pump_cc") and m.has("battery_mm")


@pytest.mark.slow
@needs_comet
@pytest.mark.parametrize("segment", ["comet-2019-222-02-154", "comet-2019-222-02-156"])
def test_per_dive_current_and_flight_products_on_comet(tmp_path, segment, capsys):
    """The hindcast's depth-averaged current of each 2.8 h dive (last fix before, first fix after, dead
    reckoning through the water) against the glider's own m_water_vx/vy: within 3σ of ours (σ 0.011 m/s).
    Measured: 154 (-0.125, +0.160) against (-0.111, +0.162); 156 (-0.342, +0.194) against (-0.346, +0.176).
    The vertical water velocity of a flight model that fits is centred on zero (North Sea, no convection)."""
    from glider_sim.cli.main import main
    from glider_sim.gap.measured import read_table
    out = tmp_path / "h.csv"
    assert main(["hindcast", "--measured", str(COMET / "dbd" / f"{segment}.dbd"), "--vehicle", str(G2),
                 "--out", str(out), "--cache-dir", str(COMET / "cac")]) == 0
    import csv
    lines = [line for line in (tmp_path / "h.dives.csv").read_text().splitlines() if not line.startswith("#")]
    dives = {k: [float(r[k]) for r in csv.DictReader(lines)] for k in lines[0].split(",")}
    assert len(dives["dive"]) == 1 and dives["duration_s"][0] > 9000.0
    for ours, theirs in (("current_east_mps", "m_water_vx"), ("current_north_mps", "m_water_vy")):
        sigma = dives[ours.replace("current", "sigma")][0]
        assert 0.005 < sigma < 0.03
        assert abs(dives[ours][0] - dives[theirs][0]) < 3.0 * sigma, (ours, dives[ours][0], dives[theirs][0])
    rows, _ = read_table(out)
    w = np.array(rows["vertical_water_velocity_mps"], float)
    aoa = np.array(rows["angle_of_attack_deg"], float)
    assert abs(np.nanmedian(w)) < 0.01 and np.nanmedian(np.abs(aoa)) < 6.0


def test_fit_windows_keep_dives_and_climbs_in_proportion():
    """A yo record alternates dive and climb windows; a plain stride of 2 kept only the dives (so drag and
    buoyancy were one combination and K_D0 was held on comet). The subset keeps both, spread evenly."""
    from glider_sim.gap.search import fit_subset
    windows = list(range(1, 35))
    phases = ["dive" if w % 2 else "climb" for w in windows]
    chosen = fit_subset(windows, phases, 2)
    kinds = [phases[windows.index(w)] for w in chosen]
    assert kinds.count("dive") == kinds.count("climb") == 8
    assert 16 <= len(chosen) <= 18 and chosen == sorted(chosen)
    assert chosen[0] <= 2 and chosen[-1] >= 33                     # spread over the whole record
    assert fit_subset(windows, phases, 1) == windows


@pytest.mark.slow
@needs_comet
def test_comet_calibration_agrees_with_the_peer_method_on_the_same_file():
    """MAP calibration of the G2 on comet 222-02-154 against gliderflight's own glidertrim run on the same
    file (docs/slocum_g2/results/peer_glidertrim.md: Cd0 0.2087, Vg 0.071549 m³; the peer's July value,
    0.1699, is from other dives). Measured: K_D0 10.30 ± 0.24 (Cd0 = K_D0 / (½ ρ S) = 0.2011, −3.6 %),
    V0 0.0715463 (−0.004 %), depth RMSE 0.486 -> 0.165 m. Drag is fitted (not held), nothing at a bound."""
    from glider_sim.gap.workflow import run_gap
    res = run_gap(COMET / "dbd" / f"{SEGMENT}.dbd", load_vehicle(G2), "auto", cache_dir=COMET / "cac")
    cal = res["calibration"]
    assert {"K_D0", "neutral_volume_m3"} <= set(cal["fitted"]) and not cal["at_bound"]
    cd0 = cal["values"]["K_D0"] / (0.5 * 1024.0 * 0.1)          # the vehicle file's K = ½ ρ S C convention
    assert abs(cd0 / 0.2087 - 1.0) < 0.10, cd0
    assert abs(cal["values"]["neutral_volume_m3"] / 0.071549 - 1.0) < 0.001
    assert res["rmse_after_calibration"]["depth"] < 0.5 * res["rmse_before"]["depth"]
    assert [e["name"] for e in res["named_effects"]] == ["ocean_current"]
