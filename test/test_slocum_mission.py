"""A Slocum mission flown on the engine and through `glider-sim mission --slocum`: the layered control
in the loop, the dbd-named table and plots, and the hindcast replay of a real comet 2019 segment."""
import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from glider_control.slocum.reader import ddmm_to_deg, deg_to_ddmm, read_mission
from glider_control.slocum.run import SlocumRun, Start
from glider_sim.engine.frames import latlon_from_local
from glider_sim.engine.vehicle import load_vehicle
from glider_sim.gap.flight_model import FlightParams
from glider_sim.gap.slocum_replay import inflections, metrics

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "test" / "data" / "slocum"
G2 = ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml"
SHARED = Path(os.environ.get("GLIDER_SIM_SHARED", Path(__file__).resolve().parents[2] / "shared"))
COMET = SHARED / "data" / "slocum" / "comet2019"
T0 = 1566395646.0                                        # 2019-08-21 13:54:06 UTC
REQUIRED = ("m_present_time", "m_depth", "m_pitch", "m_roll", "m_heading", "c_heading", "m_ballast_pumped",
            "c_ballast_pumped", "m_battpos", "c_battpos", "m_fin", "c_fin", "m_lat", "m_lon", "m_gps_lat",
            "m_gps_lon", "m_water_vx", "m_water_vy", "m_altitude", "m_x_lmc", "m_y_lmc")


def read_csv(path):
    lines = [line for line in Path(path).read_text().splitlines() if not line.startswith("#")]
    rows = list(csv.DictReader(lines))
    return rows[0].keys(), {k: [float(r[k]) for r in rows] for k in rows[0]}


def test_small_mission_flies_on_the_engine():
    """Four half yos between 2 m and 20 m (30 m of water); the start is waypoint 0, so the glider steers to
    waypoint 1, 1.85 km north; then the stack-idle surfacing quits the mission."""
    mission = read_mission(DATA / "missions" / "small.mi")
    start = Start(t0=T0, lat=54.3333, lon=7.41667, water_depth_m=30.0)   # 7 deg 25' E, 54 deg 20' N
    run = SlocumRun(mission, load_vehicle(G2), start).run(3.0)
    assert run.ctl.done == "mission complete (surface end_action quit)"
    rows = run.rows
    t = [r["m_present_time"] for r in rows]
    z = [r["m_depth"] for r in rows]
    turns = inflections(np.array(t), np.array(z))
    assert [k for _, _, k in turns] == ["bottom", "top", "bottom"]
    # the targets are seen at 20 m and 2 m; the pump reverses one cycle later and the glider coasts on
    # while it pumps, by 0.6 m per cycle at 0.15 m/s plus the reversal
    assert 20.0 <= turns[0][1] <= 22.5 and 20.0 <= turns[2][1] <= 22.5      # d_target_depth 20 m
    assert 0.3 <= turns[1][1] <= 2.0                                         # c_target_depth 2 m
    assert {r["c_ballast_pumped"] for r in rows} <= {-233.0, 233.0}          # 1000 clipped to the pump
    dive = [r for r in rows if r["m_depth"] > 5]
    assert all(abs(r["m_battpos"] - 0.405) < 0.03 for r in dive)             # d_/c_pitch_value 0.405 in
    heading = [math.degrees(r["c_heading"]) % 360 for r in dive if r["c_heading"] is not None]
    assert heading and all(min(h, 360 - h) < 3.0 for h in heading)           # due north, no current
    assert rows[-1]["m_depth"] < 0.5
    assert any(e == "waypoint 0 achieved" for _, e in run.ctl.events)
    lat_end = ddmm_to_deg(rows[-1]["x_true_lat"])
    assert lat_end > 54.3333 + 0.001                                         # went north (> 110 m)


def test_positions_of_the_table_are_the_dead_reckoning_and_the_true_track():
    """m_lat/m_lon are the dead reckoning m_x_lmc/m_y_lmc about the start and x_true_lat/lon the engine's
    position, in DDMM.mmm: the table's positions (converted for all rows at once) equal the scalar
    conversion of each row, also when the run is flown in two calls."""
    mission = read_mission(DATA / "missions" / "small.mi")
    start = Start(t0=T0, lat=54.3333, lon=7.41667, water_depth_m=30.0)
    run = SlocumRun(mission, load_vehicle(G2), start)
    north_east = []
    step = run.sim.step

    def step_and_keep(dt):                                # the true position at each row, before the step
        north_east.append((float(run.sim.x[0]), float(run.sim.x[1])))
        step(dt)
    run.sim.step = step_and_keep
    run.run(0.05).run(1.0)                                # the mission quits after its 4 half cycles
    assert len(run.rows) == len(north_east) > 150
    for r, (n, e) in zip(run.rows, north_east):
        lat, lon = latlon_from_local(r["m_y_lmc"], r["m_x_lmc"], start.lat, start.lon)
        assert (r["m_lat"], r["m_lon"]) == (deg_to_ddmm(lat), deg_to_ddmm(lon))
        lat, lon = latlon_from_local(n, e, start.lat, start.lon)
        assert (r["x_true_lat"], r["x_true_lon"]) == (deg_to_ddmm(lat), deg_to_ddmm(lon))
    assert run.rows[-1]["x_true_lat"] > run.rows[0]["x_true_lat"] + 0.03     # went north (> 55 m)


def test_cli_writes_dbd_named_table_and_plots(tmp_path):
    out = tmp_path / "run"
    args = ["mission", "--slocum", DATA / "missions" / "small.mi", "--vehicle", G2, "--start-lat", "54.3333",
            "--start-lon", "7.41667", "--start-time", "2019-08-21T13:54:06Z", "--hours", "0.5",
            "--water-depth", "30", "--out", out]
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    header, col = read_csv(out / "flight.csv")
    assert set(REQUIRED) <= set(header)
    assert any(h.startswith("b_3_yo_state") for h in header)
    assert col["m_present_time"][0] == pytest.approx(T0)                    # epoch seconds
    assert col["m_present_time"][-1] - T0 < 1800.0 and col["m_depth"][-1] < 0.5   # quit at the surface
    fix = [(a, b) for a, b in zip(col["m_gps_lat"], col["m_gps_lon"]) if math.isfinite(a)]
    assert fix and ddmm_to_deg(fix[0][0]) == pytest.approx(54.3333, abs=1e-4)   # DDMM.mmm
    assert ddmm_to_deg(fix[0][1]) == pytest.approx(7.41667, abs=1e-4)
    assert max(col["m_depth"]) > 15.0
    assert (out / "depth_profile.png").stat().st_size > 10000 and (out / "plan_view.png").exists()


def test_cli_refuses_a_bad_mission_naming_file_and_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", "mission", "--slocum",
                           str(DATA / "missions" / "bad_enum.mi"), "--start-lat", "54", "--start-lon", "7",
                           "--start-time", "2019-08-21T00:00:00", "--out", str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "bad_enum.mi:21: start_when: prepare_to_dive value 3 is not implemented" in proc.stdout


@pytest.mark.skipif(not COMET.is_dir(), reason="comet 2019 data not present")
def test_replay_of_comet_156_against_the_real_file(tmp_path):
    """The hindcast of nsb3 on segment 222-02-156: the real file's figures come from the dbd file; the
    simulated ones are checked against the issue's targets where the replay meets them (time underwater,
    top inflection depth)."""
    out = tmp_path / "156"
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", "mission", "--slocum",
                           str(COMET / "nsb3" / "missions" / "nsb3.mi"), "--replay",
                           str(COMET / "dbd" / "comet-2019-222-02-156.[de]bd"), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads((out / "comparison.json").read_text())
    real, sim = res["real"], res["sim"]
    assert real["turns"] == 39 and real["bottom_m"] == pytest.approx(35.2, abs=0.1)
    assert real["underwater_s"] == pytest.approx(9942, abs=5)
    # the previous surfacing started in 222-02-154: the every-3-h surfacing timer is known
    assert res["start"]["cycle_start"] == pytest.approx(1566405473.1, abs=1.0)
    assert abs(sim["underwater_s"] / real["underwater_s"] - 1) < 0.05
    assert abs(sim["top_m"] - real["top_m"]) < 2.0
    assert res["surfacing_error_m"] == pytest.approx(res["surfacing_error_fraction"]
                                                     * res["distance_made_good_m"])
    header, col = read_csv(out / "flight.csv")
    mine = metrics({k: np.array(v) for k, v in col.items()},
                   ([], [], []))                                            # the same analysis on the CSV
    assert mine["turns"] == sim["turns"]


def held_out_replay(tmp_path, segment: str, trim_from: str) -> dict:
    """comparison.json of the nsb3 hindcast of `segment` flown with the trim estimated on `trim_from`."""
    out = tmp_path / segment
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", "mission", "--slocum",
                           str(COMET / "nsb3" / "missions" / "nsb3.mi"), "--replay",
                           str(COMET / "dbd" / f"comet-2019-{segment}.[de]bd"), "--trim-from",
                           str(COMET / "dbd" / f"comet-2019-{trim_from}.[de]bd"), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    res = json.loads((out / "comparison.json").read_text())
    assert res["trim_from"].endswith(f"{trim_from}.[de]bd")
    return res


@pytest.mark.slow
@pytest.mark.skipif(not COMET.is_dir(), reason="comet 2019 data not present")
def test_held_out_replay_of_156_with_the_trim_of_034(tmp_path):
    """The hindcast of nsb3 on 222-02-156 flown with the trim estimated on another segment, 218-00-034
    (`--trim-from`), so nothing is fitted on the file it is compared with. Checked against the issue's
    targets that this replay meets: inflection depths within 2 m, dive half cycles and time underwater
    within 5 %, surfacing error at most 10 % of the distance made good."""
    res = held_out_replay(tmp_path, "222-02-156", "218-00-034")
    real, sim = res["real"], res["sim"]
    # the trim of 034 is written into the vehicle: its drag is not the shipped vehicle's
    assert res["trim"]["K_D0"] != pytest.approx(FlightParams.of(load_vehicle(G2)).K_D0, rel=0.01)
    assert abs(sim["bottom_m"] - real["bottom_m"]) < 2.0
    assert abs(sim["top_m"] - real["top_m"]) < 2.0
    assert abs(sim["dive_s"] / real["dive_s"] - 1) < 0.05
    assert abs(sim["underwater_s"] / real["underwater_s"] - 1) < 0.05
    assert res["surfacing_error_fraction"] <= 0.10


@pytest.mark.slow
@pytest.mark.skipif(not COMET.is_dir(), reason="comet 2019 data not present")
def test_held_out_replay_of_156_with_the_trim_of_154_meets_every_target(tmp_path):
    """The hindcast of nsb3 on 222-02-156 flown with the trim estimated on the segment before it of the same
    mission, 222-02-154: all of the issue's targets, turns within 2, inflection depths within 2 m, both
    half cycles and the time underwater within 5 %, surfacing error at most 10 % of the distance made good."""
    res = held_out_replay(tmp_path, "222-02-156", "222-02-154")
    real, sim = res["real"], res["sim"]
    assert abs(sim["turns"] - real["turns"]) <= 2
    assert abs(sim["bottom_m"] - real["bottom_m"]) < 2.0
    assert abs(sim["top_m"] - real["top_m"]) < 2.0
    for key in ("dive_s", "climb_s", "underwater_s"):
        assert abs(sim[key] / real[key] - 1) < 0.05, key
    assert res["surfacing_error_fraction"] <= 0.10


def test_trim_from_a_missing_file_is_refused_naming_it(tmp_path):
    """--trim-from files that do not exist stop the run with exit code 2 and an error that names them."""
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", "mission", "--slocum",
                           str(DATA / "missions" / "small.mi"), "--start-lat", "54.3", "--start-lon", "7.4",
                           "--start-time", "2019-08-21T13:54:06Z", "--hours", "0.1",
                           "--trim-from", str(tmp_path / "nothing-*.[de]bd"), "--out", str(tmp_path / "o")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "nothing-" in proc.stderr
