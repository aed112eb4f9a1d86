"""CLI, scenario runner and measured-data table, checked from outside where users touch them."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from glider_sim.config import ConfigError
from glider_sim.engine.scenario import ScenarioRunner, load_scenario
from glider_sim.gap.measured import COLUMNS, read_table, write_table

ROOT = Path(__file__).resolve().parent.parent
ZHOU = ROOT / "config/vehicles/slocum_zhou.yaml"
TSUKUYOMI = ROOT / "config/vehicles/tsukuyomi.yaml"


def cli(*args, check=True):
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_steady_cli_json_reproduces_zhou_table_2_5():
    out = json.loads(cli("steady", "--vehicle", ZHOU, "--pump-cc", -233, "--battery-mm", 8.5,
                         "--json").stdout)
    for key in ("speed_mps", "pitch_deg", "aoa_deg", "glide_angle_deg", "vertical_speed_mps",
                "horizontal_speed_mps", "roll_deg", "turn_radius_m"):
        assert key in out
    assert out["speed_mps"] == pytest.approx(0.547, rel=0.03)
    assert out["pitch_deg"] == pytest.approx(-25.2, abs=1.0)
    assert out["aoa_deg"] == pytest.approx(1.5, abs=0.3)
    assert out["glide_angle_deg"] == pytest.approx(26.7, abs=1.0)
    assert out["turn_radius_m"] is None


def test_steady_cli_cg_shift_and_lateral_battery_on_tsukuyomi():
    out = json.loads(cli("steady", "--vehicle", TSUKUYOMI, "--pump-cc", -500, "--cg-shift-mm", 2,
                         "--json").stdout)
    assert out["battery_mm"] == pytest.approx(12.0)          # 2 mm x 150 kg / 25 kg
    assert out["speed_mps"] == pytest.approx(0.51, rel=0.02)
    assert out["horizontal_speed_mps"] / out["vertical_speed_mps"] == pytest.approx(1.5, rel=0.05)
    turn = json.loads(cli("steady", "--vehicle", TSUKUYOMI, "--pump-cc", -500, "--cg-shift-mm", 2,
                          "--roll-mass-mm", 30, "--json").stdout)
    assert turn["turn_direction"] == "port" and turn["roll_deg"] > 0


def test_steady_cli_bad_vehicle_names_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(ZHOU.read_text().replace("K_L: 260.0", "K_L: lots"))
    proc = cli("steady", "--vehicle", bad, "--pump-cc", -233, "--battery-mm", 8.5, check=False)
    assert proc.returncode == 2
    assert "bad.yaml" in proc.stderr and "hydrodynamics.K_L" in proc.stderr


def test_simulate_writes_measured_table(tmp_path):
    scenario = tmp_path / "yo.yaml"
    scenario.write_text(f"""
vehicle: {ZHOU}
initial: {{depth_m: 0.0, actuators: {{pump: 200.0, battery: 8.9}}}}
duration_s: 3000
output_period_s: 5
steps:
  - {{name: dive, when: {{at_surface_for_s: 60}}, set: {{pump: -233, battery: 8.5}}}}
  - {{name: climb, when: {{depth_gt_m: 60}}, set: {{pump: 233, battery: -8.5}}}}
  - {{name: surface, when: {{depth_lt_m: 1}}, set: {{pump: 200, battery: 8.9}}}}
end: {{after_s: 120}}
""")
    out = tmp_path / "yo.csv"
    cli("simulate", "--scenario", scenario, "--out", out)
    data, meta = read_table(out)
    assert meta["vehicle"] == "slocum_zhou"
    assert list(data) == list(COLUMNS)
    depth = data["depth_m"]
    assert 60.0 <= max(depth) < 75.0                      # inflects just past 60 m
    assert depth[-1] < 1.5                                 # back at the surface
    fixes = [i for i, lat in enumerate(data["lat_deg"]) if not math.isnan(lat)]
    assert fixes, "GPS fixes at the surface"
    # the antenna tip is at most 0.96 m from the CB: fixes only near the top
    assert all(depth[i] < 0.97 for i in fixes)
    speeds = [s for s, d in zip(data["speed_mps"], depth) if 20 < d < 50]
    assert sum(speeds) / len(speeds) == pytest.approx(0.547, rel=0.05)   # steady Zhou glide in mid-water


@pytest.mark.slow
def test_virtual_mooring_scenario_runs_every_phase_in_order():
    scenario = load_scenario(ROOT / "config/scenarios/virtual_mooring_24h.yaml")
    runner = ScenarioRunner(scenario).run()
    names = [name for _, name, _ in runner.events]
    assert names == ["dive", "brake", "sleep", "ascend", "surface"] * 3
    brake_depths = [d for _, n, d in runner.events if n == "brake"]
    assert all(2677 <= d < 2680 for d in brake_depths)
    assert runner.sim.info[0] == 3                         # one landing per cycle, no chatter
    assert runner.sim.touchdown_vertical_speed < 0.5 * 0.45   # braked landing (unbraked -1 L dive: 0.45 m/s)
    sleeps = [t for t, n, _ in runner.events if n in ("sleep", "ascend")]
    assert sleeps[1] - sleeps[0] == pytest.approx(7200 - 60, abs=1.0)


def test_scenario_errors_name_file_and_field(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text(f"vehicle: {ZHOU}\nsteps:\n  - {{when: {{depht_gt_m: 3}}, set: {{pump: 1}}}}\n")
    with pytest.raises(ConfigError) as err:
        load_scenario(bad)
    assert "s.yaml" in str(err.value) and "steps[0].when.depht_gt_m" in str(err.value)
    bad.write_text(f"vehicle: {ZHOU}\nsteps:\n  - {{when: {{after_s: 3}}, set: {{rudder: 1}}}}\n")
    with pytest.raises(ConfigError, match="steps\\[0\\].set.rudder.*has no rudder"):
        load_scenario(bad)
    bad.write_text(f"vehicle: {ZHOU}\nsteps:\n  - {{when: {{after_s: 3}}, set: {{flap: 1}}}}\n")
    with pytest.raises(ConfigError, match="steps\\[0\\].set.flap.*is not an actuator"):
        load_scenario(bad)


def test_measured_table_rejects_bad_rows(tmp_path):
    path = tmp_path / "m.csv"
    write_table(path, [{"time_s": 0, "depth_m": 1}, {"time_s": 1, "depth_m": float("nan")}])
    data, _ = read_table(path)
    assert data["depth_m"][0] == 1 and math.isnan(data["depth_m"][1])
    path.write_text("time_s,depth_m\n0,1\n0,2\n")
    with pytest.raises(ConfigError, match="time_s"):
        read_table(path)
    path.write_text("time_s,depth_m\n0,deep\n")
    with pytest.raises(ConfigError, match="depth_m"):
        read_table(path)


def test_effects_cli_lists_the_library():
    out = cli("effects").stdout
    for name in ("hull_compressibility", "thermal_expansion", "ocean_current", "cg_lateral_offset",
                 "battery_position_bias", "pump_volume_bias", "drag_growth", "net_mass_error",
                 "pressure_sensor_offset", "pitch_sensor_bias", "compass_bias", "wingtip_missed_steps"):
        assert name in out
