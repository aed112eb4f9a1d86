"""Model-gap workflow plumbing: loaders and their errors, segmenting, the missed-step replay, the two
CLI commands, bag loading without rclpy, calibration names, and an honest ambiguity."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from glider_sim.cli.main import main as gap_main
from glider_sim.config import ConfigError
from glider_sim.engine.actuators import build_actuators
from glider_sim.engine.vehicle import config_path, load_vehicle
from glider_sim.gap import hindcast as hc
from glider_sim.gap.calibrate import parse_calibrate
from glider_sim.gap.data import load_csv, load_measured
from glider_sim.gap.measured import read_table, write_table
from glider_sim.gap.search import WINGTIP_PHASES
from glider_sim.gap.segment import segment
from glider_sim.gap.synthetic import generate
from glider_sim.gap.workflow import run_gap

DATA = Path(__file__).parent / "data"
MISSION = DATA / "gap_yo_mission.yaml"
ZHOU = config_path("vehicles/slocum_zhou.yaml")


@pytest.fixture(scope="module")
def mission_csv(tmp_path_factory, zhou):
    rows, meta = generate(MISSION, zhou, {"battery_position_bias": {"mm": 1.0}}, seed=21)
    path = tmp_path_factory.mktemp("gap") / "mission.csv"
    write_table(path, rows, meta)
    return path


def _write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("text,field", [
    ("depth_m,pitch_deg\n1,2\n", "time_s"),
    ("time_s,depth_m,warp_factor\n0,1,2\n1,1,2\n", "warp_factor"),
    ("time_s,depth_m\n0,1\n0,2\n", "time_s"),
    ("time_s,pitch_deg\n0,1\n1,2\n", "depth_m"),
    ("time_s,depth_m\n0,1\n1,abc\n", "depth_m (row 3)"),
])
def test_bad_csv_names_file_and_field(tmp_path, text, field):
    path = _write(tmp_path / "bad.csv", text)
    with pytest.raises(ConfigError) as exc:
        load_csv(path)
    assert exc.value.field == field and str(path) in str(exc.value)


def test_missing_file_and_bad_calibrate_name(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_measured(tmp_path / "nope.csv")
    assert exc.value.field == "<file>"
    with pytest.raises(ConfigError) as exc:
        parse_calibrate("K_D0,warp")
    assert exc.value.source == "--calibrate" and exc.value.field == "warp"
    assert parse_calibrate("auto, K_D0,auto") == ("auto", "K_D0")


def test_segments_of_the_test_mission(mission_csv):
    m = load_csv(mission_csv)
    seg = segment(m)
    assert seg.count() == {"surface": 5, "dive": 4, "climb": 4, "rest": 0}
    dives = [s for s in seg.segments if s.phase == "dive"]
    assert all(450.0 < s.duration(m) < 550.0 for s in dives)        # 1.5-120 m at ~0.24 m/s


def test_wingtip_replay_matches_the_stepper_emulator(zhou):
    """hindcast.wingtip_true rebuilds the true deflection from the reported one exactly."""
    f = 0.23
    tip = build_actuators(zhou)["wingtip"]
    tip.missed_step_fraction = f
    reported, actual = [tip.position], [tip.actual]
    for k, target in enumerate([2.0, 0.0, -3.0, 5.0, 0.0, 1.0, -1.0, 0.0] * 3):
        tip.command(target)
        for _ in range(5):
            tip.step(1.0, 10.0, 1e5)
            reported.append(tip.position)
            actual.append(tip.actual)
    true = hc.wingtip_true(np.array(reported), f, 0.1125)
    assert np.max(np.abs(true - np.array(actual))) < 1e-9
    assert np.max(np.abs(np.array(reported) - np.array(actual))) > 0.5     # the loss is not small


def test_a_reversal_between_logged_rows_moves_the_missed_pulse_phase(zhou):
    """The log holds the net step count only: +2 and -2 pulses between two rows leave it unchanged, but
    add 4f = 0.8 to the stepper's accumulator. The replay of the logged rows then matches the stepper
    from that phase (one of search.WINGTIP_PHASES, over which the input-history spread runs), not from 0."""
    f, step = 0.2, 0.1125
    tip = build_actuators(zhou)["wingtip"]
    tip.missed_step_fraction = f

    def move(target):
        tip.command(target)
        for _ in range(5):
            tip.step(1.0, 10.0, 1e5)
    reported, actual = [tip.position], [tip.actual]
    move(2 * step)
    move(0.0)                                           # not logged
    assert (tip.position, tip.actual) == (reported[0], actual[0])      # 4 pulses, none lost (0.8 < 1)
    for target in [3, -2, 4, 0, 1, -3] * 3:
        move(target * step)
        reported.append(tip.position)
        actual.append(tip.actual)
    rep, act = np.array(reported), np.array(actual)
    assert 0.8 in WINGTIP_PHASES
    assert np.max(np.abs(hc.wingtip_true(rep, f, step, 0.8) - act)) < 1e-9
    assert np.max(np.abs(hc.wingtip_true(rep, f, step) - act)) > 0.9 * step


def _stepper_log(zhou, f, seed, dither):
    """The wingtip emulator with missed-step fraction f driven by a seeded random walk of targets, one a
    logged interval of 10 s, and every second a command `dither` steps either side of the target:
    (reported, true) every 10 s."""
    tip = build_actuators(zhou)["wingtip"]
    tip.missed_step_fraction = f
    rng = np.random.default_rng(seed)
    reported, actual, level = [], [], 0.0
    for k in range(2000):
        if k % 10 == 0:
            reported.append(tip.position)
            actual.append(tip.actual)
            level = float(np.clip(level + rng.normal(0.0, 3.0), -40.0, 40.0))
        tip.command((round(level) + int(rng.integers(-dither, dither + 1))) * tip.step_deg)
        tip.step(1.0, 10.0, 1e5)
    return np.array(reported), np.array(actual)


def _replay_error_and_phase_variance(reported, actual, f, step):
    """A member's mean squared error against the true tip (the mean over the members: each could be the
    replay), and the variance over WINGTIP_PHASES."""
    members = np.array([hc.wingtip_true(reported, f, step, a) for a in WINGTIP_PHASES])
    return np.mean((members - actual) ** 2), np.mean(np.var(members, axis=0))


@pytest.mark.parametrize("f", [0.2, 0.23, 0.3])
def test_the_missed_step_replay_misses_the_tip_by_twice_the_phase_variance(zhou, f):
    """search.input_history_spread counts 2σ² for missed wingtip steps: the replay is one member (phase 0)
    and the truth starts from a phase the log does not show. With one move per logged interval (the
    emulator's, test_wingtip_replay_matches_the_stepper_emulator) and the true phase uniform over [0, 1),
    a member's mean squared error over 40 random walks is 2σ² within 15 % (σ² alone falls short)."""
    step, err, var = zhou.actuators["wingtip"]["step_deg"], [], []
    for s in range(40):
        targets = np.clip(np.cumsum(np.random.default_rng(s).normal(0.0, 3.0, 200)), -40.0, 40.0).round()
        reported = np.concatenate([[0.0], targets]) * step
        e, v = _replay_error_and_phase_variance(reported, hc.wingtip_true(reported, f, step, (s + 0.5) / 40),
                                                f, step)
        err.append(e)
        var.append(v)
    assert np.mean(err) == pytest.approx(2.0 * np.mean(var), rel=0.15)


def test_hidden_stepper_dither_makes_the_replay_miss_the_tip_by_more_than_the_spread(zhou):
    """With a command every second, 1-3 steps either side of the target, and rows every 10 s, the pulses
    between rows are not in the log: the replay's error against the emulator's true tip is larger than
    2σ², not smaller (7.6x pooled over 8 runs), so that spread does not overstate what the log leaves
    unknown."""
    step = zhou.actuators["wingtip"]["step_deg"]
    err, var = np.transpose([_replay_error_and_phase_variance(*_stepper_log(zhou, 0.2, s, d), 0.2, step)
                             for s in range(4) for d in (1, 3)])
    assert np.sum(err) > 2.0 * (2.0 * np.sum(var))


def test_hindcast_command_writes_the_table(tmp_path, mission_csv):
    out = tmp_path / "hind.csv"
    assert gap_main(["hindcast", "--measured", str(mission_csv), "--vehicle", str(ZHOU), "--out",
                     str(out)]) == 0
    cols, meta = read_table(out)
    meas, _ = read_table(mission_csv)
    assert meta["source"] == "glider_sim hindcast"
    speed = np.array(cols["speed_mps"])
    depth = np.array(cols["depth_m"])
    flying = depth > 5.0
    assert np.all(np.isfinite(speed)) and 0.3 < np.median(speed[flying]) < 0.7
    t = np.array(cols["time_s"])
    d_meas = np.interp(t, meas["time_s"], meas["depth_m"])
    assert np.sqrt(np.mean((depth - d_meas) ** 2)) < 3.0      # re-initialised every window: no drift


@pytest.mark.slow
def test_gap_command_json_and_files(tmp_path, mission_csv, capsys):
    out = tmp_path / "gap"
    assert gap_main(["gap", "--measured", str(mission_csv), "--vehicle", str(ZHOU), "--out", str(out),
                     "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("named_effects", "rmse_before", "rmse_after", "gap_shrink", "updated_vehicle", "verdict"):
        assert key in result
    assert [n["name"] for n in result["named_effects"]] == ["battery_position_bias"]
    n = result["named_effects"][0]
    assert abs(n["params"]["mm"] - 1.0) < 0.2 and n["stderr"]["mm"] < 0.1
    assert n["evidence"]["delta_ic"] < -10
    assert result["rmse_after"]["pitch"] < 0.3 * result["rmse_before"]["pitch"]
    for f in ("report.md", "hindcast.png", "residuals.png", "vehicle_updated.yaml"):
        assert (out / f).stat().st_size > 500
    updated = load_vehicle(result["updated_vehicle"])
    assert updated.raw["effects"]["battery_position_bias"]["mm"] == pytest.approx(n["params"]["mm"])
    text = (out / "report.md").read_text()
    assert "battery_position_bias" in text and "![hindcast.png](hindcast.png)" in text


@pytest.mark.slow
def test_csv_with_a_subset_of_columns_nans_and_gaps(tmp_path, zhou):
    rows, meta = generate(MISSION, zhou, {}, seed=4)
    keep = ("time_s", "depth_m", "pitch_deg", "pump_cc", "battery_mm", "wingtip_deg")
    rows = [{k: r.get(k) for k in keep} for r in rows]
    for r in rows[200:215]:
        r["pitch_deg"] = math.nan                   # a sensor drop-out
    rows = rows[:400] + rows[430:]                  # a 150 s gap in the record
    path = tmp_path / "subset.csv"
    write_table(path, rows, meta, columns=keep)
    r = run_gap(path, zhou)
    assert r["named_effects"] == []
    assert set(r["rmse_before"]) == {"depth", "pitch", "surface_depth"}
    assert r["not_testable"]["ocean_current"] == "no dive between two GPS fixes"
    assert r["not_testable"]["cg_lateral_offset"] == "roll not measured"
    assert r["unmeasured_inputs"] == ["roll_mass_mm"]


@pytest.mark.slow
def test_pump_bias_and_mass_error_are_reported_ambiguous_on_tsukuyomi(tmp_path, tsukuyomi):
    """Tsukuyomi's pump acts at the CB and the water is uniform: ρ·g·ΔV and Δm·g are the same force."""
    rows, meta = generate(config_path("scenarios/glide_4h.yaml"), tsukuyomi,
                          {"pump_volume_bias": {"cc": 40.0}}, seed=2)
    path = tmp_path / "t.csv"
    write_table(path, rows, meta)
    r = run_gap(path, tsukuyomi)
    assert r["named_effects"] == []
    assert len(r["ambiguous"]) == 1
    group = r["ambiguous"][0]
    assert {group["chosen"], *group["equivalent"]} >= {"pump_volume_bias", "net_mass_error"}
    p = group["params"]
    assert p["pump_volume_bias"]["cc"] == pytest.approx(40.0, rel=0.1)
    assert p["net_mass_error"]["g"] == pytest.approx(-40.0 * 1.025, rel=0.1)     # Δm = −ρ ΔV
    assert "ambiguous" in r["verdict"] and r["gap_shrink_per_channel"]["depth"] > 0.8


@pytest.mark.slow
def test_bag_is_loaded_without_rclpy(tmp_path, zhou):
    ser = pytest.importorskip("rclpy.serialization")
    from glider_msgs_py.bag import BagWriter
    from glider_sim.ros import convert
    rows, meta = generate(MISSION, zhou, {}, seed=5)
    bag_dir = tmp_path / "bag"
    w = BagWriter(bag_dir)
    for topic, typ in (("/glider/depth", "std_msgs/msg/Float64"), ("/glider/imu", "sensor_msgs/msg/Imu"),
                       ("/glider/actuators", "sensor_msgs/msg/JointState"),
                       ("/glider/gps/fix", "sensor_msgs/msg/NavSatFix")):
        w.add_topic(topic, typ)
    for r in rows:
        t_ns = int(round(r["time_s"] * 1e9))
        reading = {"depth_m": r["depth_m"], "roll_rad": math.radians(r["roll_deg"]),
                   "pitch_rad": math.radians(r["pitch_deg"]), "heading_rad": math.radians(r["heading_deg"]),
                   "p_radps": 0.0, "q_radps": 0.0, "r_radps": 0.0, "specific_force": [0.0, 0.0, -9.81]}
        w.write("/glider/depth", ser.serialize_message(convert.depth(reading)), t_ns)
        w.write("/glider/imu", ser.serialize_message(convert.imu(reading, r["time_s"])), t_ns)
        js = convert.joint_state(["pump_cc", "battery_mm", "wingtip_deg", "roll_mass_mm"],
                                 [r["pump_cc"], r["battery_mm"], r["wingtip_deg"], r["roll_mass_mm"]],
                                 [0.0] * 4, [0.0] * 4, r["time_s"])
        w.write("/glider/actuators", ser.serialize_message(js), t_ns)
        if r.get("lat_deg") is not None:
            fix = convert.navsatfix({"lat_deg": r["lat_deg"], "lon_deg": r["lon_deg"]}, r["time_s"])
            w.write("/glider/gps/fix", ser.serialize_message(fix), t_ns)
    w.close()
    code = ("import sys, json; from glider_sim.gap.data import load_measured; "
            "m = load_measured(sys.argv[1]); "
            "print(json.dumps({'rclpy': 'rclpy' in sys.modules, 'n': len(m.t), 'fixes': len(m.fix_t), "
            "'depth': m.cols['depth_m'].tolist(), 'pitch': m.cols['pitch_deg'].tolist(), "
            "'heading': m.cols['heading_deg'].tolist(), 'battery': m.cols['battery_mm'].tolist()}))")
    out = subprocess.run([sys.executable, "-c", code, str(bag_dir)], capture_output=True, text=True,
                         cwd=Path(__file__).parent.parent, check=True)
    got = json.loads(out.stdout)
    assert got["rclpy"] is False
    write_table(tmp_path / "same.csv", rows, meta)
    csv = load_csv(tmp_path / "same.csv")              # the same data through the CSV loader
    assert got["n"] == len(csv.t) and got["fixes"] == len(csv.fix_t) > 50
    np.testing.assert_allclose(got["depth"], csv.cols["depth_m"], rtol=1e-5, atol=1e-5)   # CSV: 6 digits
    np.testing.assert_allclose(got["pitch"], csv.cols["pitch_deg"], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(got["battery"], csv.cols["battery_mm"], rtol=1e-5, atol=1e-5)
    dh = (np.array(got["heading"]) - csv.cols["heading_deg"] + 180) % 360 - 180
    assert np.max(np.abs(dh)) < 1e-3


def test_longitudinal_model_matches_the_steady_solver(zhou):
    """Driven by the pitch of a 6-DOF steady glide, the longitudinal model returns its depth rate."""
    from glider_sim.engine.steady import solve_steady
    P = zhou.param_vector()
    for pump, batt in ((-233.0, 8.5), (233.0, -8.5), (-120.0, 4.0)):
        s = solve_steady(zhou, pump, batt, density=1000.0)
        b = 9.81 * (1000.0 * (P[25] + pump * 1e-6) - P[1])         # net buoyancy g(ρV − m)
        zdot, speed = hc.steady_longitudinal(np.radians([s.pitch_deg]), np.array([b]), P, np.zeros(1))
        assert zdot[0] == pytest.approx(s.vertical_speed_mps, rel=1e-3)
        assert speed[0] == pytest.approx(s.speed_mps, rel=1e-3)


@pytest.mark.slow
def test_without_battery_the_longitudinal_model_runs_and_is_honest_about_buoyancy(tmp_path, zhou):
    """No battery column: the hindcast drives the steady longitudinal model with the measured pitch.
    Without the pitch channel a pump bias, a mass error and a pitch-sensor bias all just shift the
    steady depth rate, so the workflow reports them as one ambiguous group instead of naming one."""
    keep = ("time_s", "depth_m", "pitch_deg", "pump_cc", "temperature_c", "density_kgm3")
    out = {}
    for name, hidden in (("clean", {}), ("pump", {"pump_volume_bias": {"cc": 10.0}})):
        rows, meta = generate(MISSION, zhou, hidden, seed=31)
        path = tmp_path / f"{name}.csv"
        write_table(path, rows, meta, columns=keep)
        out[name] = run_gap(path, zhou)
    assert out["clean"]["named_effects"] == [] and out["clean"]["verdict"].startswith("no significant gap")
    r = out["pump"]
    assert r["named_effects"] == [] and len(r["ambiguous"]) == 1
    group = r["ambiguous"][0]
    assert {"pump_volume_bias", "net_mass_error"} <= {group["chosen"], *group["equivalent"]}
    assert 8.0 < group["params"]["pump_volume_bias"]["cc"] < 15.0
    assert r["gap_shrink_per_channel"]["depth"] > 0.8


def test_compass_bias_resolution_from_the_dives_tracks():
    """σ_b of a compass bias fitted beside a uniform current (dead reckoning Δ = Rot(−b)·D + c·T). Four
    1 km dives to the four points of the compass: the bias columns are orthogonal to the current's, so
    σ_b = σ/(2 L) with σ² = 2·(5 m)² + (5 % of 1 km)², i.e. 1.447°. Two dives on one track and at one
    speed: a current takes the bias up exactly."""
    L, T = 1000.0, 4000.0
    tracks = np.array([[L, 0.0], [0.0, L], [-L, 0.0], [0.0, -L]])            # north, east
    basis = hc.PositionBasis(np.zeros((4, 2), int), tracks, np.full(4, T), np.zeros(4), tracks.copy(),
                             np.zeros(4, int), gps_sigma=5.0)
    sigma = math.sqrt(2 * 5.0 ** 2 + (0.05 * L) ** 2)
    assert basis.compass_sd_deg() == pytest.approx(math.degrees(sigma / (2 * L)), rel=1e-9)
    one_way = hc.PositionBasis(np.zeros((2, 2), int), tracks[[1, 1]], np.full(2, T), np.zeros(2),
                               tracks[[1, 1]], np.zeros(2, int), gps_sigma=5.0)
    assert one_way.compass_sd_deg() == math.inf


def test_a_kernel_failure_in_the_parallel_region_is_a_model_not_flown(mission_csv, zhou, monkeypatch):
    """numba's parallel region re-raises a kernel's ZeroDivisionError (cos θ = 0 in the Euler-angle
    rates, a tumbling candidate) as a SystemError caused by it: that run is a model that cannot be flown
    (NaN, ok False), as in the serial kernel; any other SystemError still propagates."""
    m = load_measured(mission_csv, zhou)
    ctx = hc.make_context(m, zhou, segment(m))

    def kernel_fails(cause):
        def run(*args):
            try:
                raise cause
            except Exception as e:
                raise SystemError("returned a result with an exception set") from e
        return run
    monkeypatch.setattr(hc.kernel, "_run_windows", kernel_fails(ZeroDivisionError("division by zero")))
    run = hc.simulate(ctx, hc.model_spec(zhou, {}), ctx.windows)
    assert not run.ok and np.all(np.isnan(run.out))
    monkeypatch.setattr(hc.kernel, "_run_windows", kernel_fails(KeyError("x")))
    with pytest.raises(SystemError):
        hc.simulate(ctx, hc.model_spec(zhou, {}), ctx.windows)


def test_the_turn_rate_observer_turns_about_the_vertical_only():
    """observe_turn_rate changes the body rates along the earth vertical (Fossen 2011 Eq. 2.29): the
    heading rate moves by the gain times the error less its washed-out part, and the roll and pitch rates
    φ̇ = p + (q sinφ + r cosφ) tanθ, θ̇ = q cosφ − r sinφ stay as they were."""
    x = np.zeros(12)
    x[3], x[4] = math.radians(12.0), math.radians(23.0)
    x[9:12] = 0.01, -0.02, 0.03

    def rates(x):
        phi, theta, (p, q, r) = x[3], x[4], x[9:12]
        return (p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta),
                q * math.cos(phi) - r * math.sin(phi), hc.turn_rate(x))
    before = rates(x)
    washed = np.array([0.004])
    measured = 0.01
    error = before[2] - measured
    hc.observe_turn_rate(x, measured, washed, 0.3, 0.1)
    assert washed[0] == pytest.approx(0.004 + 0.1 * (error - 0.004))
    after = rates(x)
    assert after[0] == pytest.approx(before[0], abs=1e-12) and after[1] == pytest.approx(before[1], abs=1e-12)
    assert after[2] - before[2] == pytest.approx(-0.3 * (error - washed[0]))
