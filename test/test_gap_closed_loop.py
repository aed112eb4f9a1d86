"""The model-gap workflow on closed-loop mission data: the default virtual mooring (Tsukuyomi, 2 cycles to
a 3000 m seabed) and the Slocum mooring (150 m), flown by glider_control with the controller in the loop,
logged as `glider-sim mission --table` writes it (a row every 1, 4 or 10 s plus every GPS fix), with
realistic sensor noise. The environment carries a uniform current (0.15 and 0.10 m/s east), an effect
the data really hold."""
import pytest

from glider_control.config import load_mission
from glider_sim.engine.vehicle import config_path
from glider_sim.gap.measured import write_table
from glider_sim.gap.synthetic import generate_mission
from glider_sim.gap.workflow import gap_shrink, gap_size, run_gap

pytestmark = pytest.mark.slow              # closed-loop missions, each with a gap search

MISSION = config_path("missions/virtual_mooring.yaml")

CURRENT_EAST_MPS = 0.15            # config/missions/virtual_mooring.yaml


@pytest.fixture(scope="module")
def mooring_table():
    """One engine run logged every second; the 4 s and 10 s logs are its rows at those times plus
    every GPS fix (the sensors are sampled at every step whatever the log interval)."""
    mission = load_mission(MISSION)
    assert mission.scenario.environment.current_ned(1500.0) == pytest.approx((0.0, CURRENT_EAST_MPS, 0.0))
    rows, _ = generate_mission(MISSION, {}, seed=0, period_s=1.0)   # realistic sensor noise, nothing hidden
    return mission, rows


@pytest.mark.parametrize("period_s", [10.0, 4.0, 1.0])
def test_clean_closed_loop_mooring_names_only_the_current_it_carries(mooring_table, period_s, tmp_path):
    mission, table = mooring_table
    rows = [r for r in table
            if "lat_deg" in r or abs(r["time_s"] / period_s - round(r["time_s"] / period_s)) < 1e-6]
    csv = tmp_path / "mooring.csv"
    write_table(csv, rows, {"vehicle": "tsukuyomi", "mission": "virtual_mooring.yaml"})
    result = run_gap(csv, mission.scenario.vehicle)
    assert [n["name"] for n in result["named_effects"]] == ["ocean_current"], result["verdict"]
    assert result["verdict"] == "named ocean_current"            # no unexplained channel left
    current = result["named_effects"][0]["params"]
    # two dives of ~9 h between fixes 5 m apart: the dead reckoning resolves the current to mm/s
    assert current["east_mps"] == pytest.approx(CURRENT_EAST_MPS, abs=0.005)
    assert abs(current["north_mps"]) < 0.005
    assert result["rmse_before"]["position"] > 100.0 > 10.0 > result["rmse_after"]["position"]
    # both dives fly west through the water, back to the mooring: a compass bias would be a cross current
    # (the smallest separable bias is ~29°, the library detects from 15°), and the report says so
    assert "fly one way" in result["not_testable"]["compass_bias"]
    # Tsukuyomi's glide modes are all real (test_core_steady): the hindcast runs no turn-rate observer
    assert result["observer_phases"] == []


def test_a_flight_gap_nothing_explains_does_not_veto_the_current(tmp_path):
    """Sensor-noise seed 2, logged at 10 s: the roll residual of the fit windows sits above 1.5 floors
    (a flight-channel gap) and no library effect explains it; the current, which explains all of the
    dead-reckoning excess, is still named (flight channels have priority, not a veto)."""
    rows, meta = generate_mission(MISSION, {}, seed=2, period_s=10.0)
    csv = tmp_path / "mooring.csv"
    write_table(csv, rows, meta)
    result = run_gap(csv, load_mission(MISSION).scenario.vehicle)
    first_round = {t["name"]: t for t in result["search_log"][0]}
    current = first_round["ocean_current"]
    assert "roll" in current["explained"] and not current["passes"]      # the flight channel has a gap
    assert current["passes_any_channel"]
    assert [n["name"] for n in result["named_effects"]] == ["ocean_current"]
    assert result["named_effects"][0]["params"]["east_mps"] == pytest.approx(CURRENT_EAST_MPS, abs=0.005)


def test_a_pump_bias_on_the_mooring_is_reported_with_its_equivalent(tmp_path):
    """A hidden 30 cc pump bias, sensor-noise seed 3, logged at 10 s (a held-out run of
    docs/gap_validation). It is ρgΔV ≡ Δm·g on this pump schedule: reported as ambiguous with
    net_mass_error, nothing else named. The fit windows leave out the landings and lift-offs, where
    the buoyancy moves the moment the hull leaves the seabed: with the lift-off windows in, the local
    fit of the pump bias stalled at 0.1 cc and three wrong effects were named instead."""
    rows, meta = generate_mission(MISSION, {"pump_volume_bias": {"cc": 30.0}}, seed=3, period_s=10.0)
    csv = tmp_path / "mooring.csv"
    write_table(csv, rows, meta)
    result = run_gap(csv, load_mission(MISSION).scenario.vehicle)
    assert [n["name"] for n in result["named_effects"]] == ["ocean_current"]
    pairs = [{a["chosen"], *a["equivalent"]} for a in result["ambiguous"]]
    assert pairs == [{"pump_volume_bias", "net_mass_error"}]


@pytest.mark.parametrize("period_s", [10.0, 1.0])
def test_the_slocum_mooring_ends_in_no_significant_gap(period_s, tmp_path):
    """The Slocum mooring (config/missions/slocum_mooring.yaml, 150 m seabed, wingtip roll control), clean,
    seed 0. Its climbs have a lightly damped lateral mode (σ = +0.007/s, 9.1 s period: test_core_steady)
    that the onboard roll loop damps between the logged rows, and an open-loop replay of the logged
    wingtip does not (docs/gap.md gives what it left). With the turn-rate observer in the climbs and each
    flight after a seabed rest started at the measured lift-off, only the 0.10 m/s east current is named
    and no channel is left unexplained: the roll residual stays within 1.2 times its noise floor."""
    mission = config_path("missions/slocum_mooring.yaml")
    rows, meta = generate_mission(mission, {}, seed=0, period_s=period_s)
    csv = tmp_path / "slocum.csv"
    write_table(csv, rows, meta)
    result = run_gap(csv, load_mission(mission).scenario.vehicle)
    assert result["verdict"] == "named ocean_current"
    current = result["named_effects"][0]["params"]
    assert current["east_mps"] == pytest.approx(0.10, abs=0.005) and abs(current["north_mps"]) < 0.015
    assert result["observer_phases"] == ["climb"]
    assert result["rmse_after"]["roll"] < 1.2 * result["noise_floor"]["roll"]
    assert result["gap_shrink"] > 0.9
    # the move-time part of the input-history spread is first order in the logging interval: the
    # heading's grows in proportion to it
    spread = result["input_history_spread"]["before"]
    assert spread["heading"] == pytest.approx(0.05 * period_s, rel=0.3)


def test_an_effect_the_windows_outside_the_fit_do_not_confirm_is_not_named(tmp_path):
    """Hidden compressibility 2e-11 /Pa, sensor-noise seed 1, logged at 4 s (a run of docs/gap_validation).
    After the compressibility, a 0.0046 ± 0.0011 mm lateral CG offset passed on the fit windows (53 % of
    the depth excess); on the windows the fit did not use it makes that excess 61 % worse (the
    compressibility explains 100 % there too), so it is not named."""
    rows, meta = generate_mission(MISSION, {"hull_compressibility": {"epsilon_per_pa": 2.0e-11}}, seed=1,
                                  period_s=4.0)
    csv = tmp_path / "mooring.csv"
    write_table(csv, rows, meta)
    result = run_gap(csv, load_mission(MISSION).scenario.vehicle)
    assert {n["name"] for n in result["named_effects"]} == {"hull_compressibility", "ocean_current"}
    eps = next(n for n in result["named_effects"] if n["name"] == "hull_compressibility")["params"]
    assert eps["epsilon_per_pa"] == pytest.approx(2.0e-11, rel=0.05)


def test_missed_wingtip_steps_on_the_slocum_mooring_are_judged_above_their_replay_spread(tmp_path):
    """Hidden missed wingtip steps (f = 0.2) on the Slocum mooring, seed 0 (a tuning seed), logged at 10 s.
    The stepper loses a pulse in the direction of the move in progress, and the pulses between two rows
    are not in the file, so no replay of the log follows the true tip: from these 10 s rows the
    replay with the true f misses it by 0.44 deg RMS (from 1 s rows it is exact). The fraction is named
    (0.169) and the gap is judged above the model's input-history spread: roll 0.66 deg after naming it
    (the phases' 2σ², test_gap_workflow), against 0.16 deg for the plain model (the move-time part
    alone). Above the noise floor alone the gap shrink is 0.85; above the spread it is 0.97, with no
    channel left unexplained."""
    mission = config_path("missions/slocum_mooring.yaml")
    rows, meta = generate_mission(mission, {"wingtip_missed_steps": {"fraction": 0.2}}, seed=0, period_s=10.0)
    csv = tmp_path / "slocum.csv"
    write_table(csv, rows, meta)
    result = run_gap(csv, load_mission(mission).scenario.vehicle)
    assert result["verdict"] == "named wingtip_missed_steps, ocean_current"
    fraction = result["named_effects"][0]["params"]["fraction"]
    assert 0.15 < fraction < 0.25
    spread = result["input_history_spread"]
    assert spread["after"]["roll"] > 2.0 * spread["before"]["roll"]
    assert spread["after"]["roll"] > result["rmse_after"]["roll"] - result["noise_floor"]["roll"]
    floors = result["noise_floor"]
    above_floor_alone = gap_shrink(gap_size(result["rmse_before"], floors),
                                   gap_size(result["rmse_after"], floors), floors)
    assert above_floor_alone < 0.9 < result["gap_shrink"]
