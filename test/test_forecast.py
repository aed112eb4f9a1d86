"""Mission ensembles (glider_sim.forecast): posterior draws, the current-error field, the ellipse
statistics, GeoJSON, and `glider-sim forecast` on a LocalCluster and on a `dask scheduler` + `dask worker`
started here on localhost."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from matplotlib.path import Path as PolygonPath

from glider_sim.config import ConfigError, Section
from glider_sim.engine.environment import Environment, local_from_latlon
from glider_sim.forecast import stats
from glider_sim.forecast.member import ForecastSetup, run_member, setup_paths
from glider_sim.forecast.output import geojson
from glider_sim.forecast.posterior import draw_vehicle_raw, read_posterior
from glider_sim.forecast.truth import coverage, shallow_variant, truth_check
from glider_sim.ocean.error import CurrentErrorModel, std_from_dives

ROOT = Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "config/ocean/izu_cmems_sample.nc"
MISSION = ROOT / "config/missions/virtual_mooring.yaml"


def shallow_mission(tmp_path: Path, cycles: int = 1) -> Path:
    """The default mission on a 500 m seabed with a 10 min sleep: one cycle in ~2.7 h of sim time."""
    return shallow_variant(MISSION, tmp_path / "shallow_mission.yaml", 500.0, cycles)


def currents_only(tmp_path: Path, std_mps: float = 0.03) -> Path:
    path = tmp_path / "ocean.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "ocean": {
                    "currents": {"file": str(SAMPLE)},
                    "start_time": "2025-03-01T00:00:00Z",
                    "current_error": {"std_mps": std_mps, "length_km": 25, "time_h": 12},
                }
            }
        )
    )
    return path


# ---- posterior -----------------------------------------------------------------------------------
def test_posterior_from_the_gap_summary_and_from_a_posterior_block(tmp_path):
    for name in ("vehicle_updated.yaml", "summary.json"):
        shutil.copy(ROOT / "docs/slocum_gap/amadeus" / name, tmp_path / name)
    post = read_posterior(tmp_path / "vehicle_updated.yaml")
    summary = json.loads((tmp_path / "summary.json").read_text())["named_effects"][0]
    assert post == {"effects.cg_lateral_offset.y_mm": (summary["params"]["y_mm"], summary["stderr"]["y_mm"])}
    raw = yaml.safe_load((tmp_path / "vehicle_updated.yaml").read_text())
    draws = np.array(
        [
            draw_vehicle_raw(raw, post, np.random.default_rng(i))[1]["effects.cg_lateral_offset.y_mm"]
            for i in range(3000)
        ]
    )
    mean, std = post["effects.cg_lateral_offset.y_mm"]
    assert abs(draws.mean() - mean) < 4 * std / math.sqrt(len(draws))
    assert draws.std(ddof=1) == pytest.approx(std, rel=0.05)
    raw["posterior"] = {
        "hydrodynamics.K_D0": {"std": 0.3},
        "effects.cg_lateral_offset.y_mm": {"mean": 0.5, "std": 0.1},
    }
    (tmp_path / "vehicle_updated.yaml").write_text(yaml.safe_dump(raw))
    post = read_posterior(tmp_path / "vehicle_updated.yaml")
    assert post["hydrodynamics.K_D0"] == (raw["hydrodynamics"]["K_D0"], 0.3)  # mean: the file's value
    assert post["effects.cg_lateral_offset.y_mm"] == (0.5, 0.1)  # the block overrides
    raw["posterior"] = {"hydrodynamics.K_X": {"std": 0.3}}
    (tmp_path / "vehicle_updated.yaml").write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"posterior\.hydrodynamics\.K_X.*not a parameter"):
        read_posterior(tmp_path / "vehicle_updated.yaml")


# ---- current error -------------------------------------------------------------------------------
def test_current_error_has_the_set_size_and_gaussian_correlation():
    model = CurrentErrorModel(std_north_mps=0.03, std_east_mps=0.05, length_m=20e3, time_s=6 * 3600.0)
    e = [model.realise(np.random.default_rng(i)) for i in range(3000)]
    here = np.array([r.at(1e3, -2e3, 3600.0) for r in e])
    far = np.array([r.at(1e3 + 20e3, -2e3, 3600.0) for r in e])  # one length scale away
    later = np.array([r.at(1e3, -2e3, 3600.0 + 6 * 3600.0) for r in e])  # one time scale later
    assert here[:, 0].std() == pytest.approx(0.03, rel=0.05)
    assert here[:, 1].std() == pytest.approx(0.05, rel=0.05)
    rho = math.exp(-0.5)  # exp(-r^2 / 2L^2) at r = L
    assert np.corrcoef(here[:, 0], far[:, 0])[0, 1] == pytest.approx(rho, abs=0.05)
    assert np.corrcoef(here[:, 1], later[:, 1])[0, 1] == pytest.approx(rho, abs=0.05)
    assert abs(np.corrcoef(here[:, 0], here[:, 1])[0, 1]) < 0.06  # components independent


def test_error_size_from_the_last_dives(tmp_path):
    path = tmp_path / "dives.csv"
    path.write_text(
        "# depth-averaged currents per dive\ntime_s,m_water_vx,m_water_vy\n"
        "0,0.10,0.00\n3600,0.15,0.00\n7200,0.20,0.10\n10800,0.25,0.10\n14400,nan,0.3\n"
    )
    std_n, std_e = std_from_dives(path)
    assert std_e == pytest.approx(math.sqrt(((0.075**2 + 0.025**2) * 2) / 3))  # 0.0645: ddof = 1
    assert std_n == pytest.approx(math.sqrt(4 * 0.05**2 / 3))
    path.write_text("time_s,current_east_mps,current_north_mps\n0,0.1,0.0\n1,0.2,0.1\n")
    with pytest.raises(ConfigError, match="at least 3 dives"):
        std_from_dives(path)
    path.write_text("time_s,u,v\n0,0.1,0.0\n")
    with pytest.raises(ConfigError, match="needs current_east_mps and current_north_mps"):
        std_from_dives(path)


# ---- ellipses ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_hotelling_ellipse_covers_95_percent_of_new_draws_and_chi2_does_not():
    """For n = 10 Gaussian members, the T² prediction region holds a new draw 95 % of the time; the
    plug-in χ² ellipse only ~85 % (P(F(2, 8) <= 5.99·10·8/(2·9·11)) = 0.85)."""
    rng = np.random.default_rng(3)
    cov = np.array([[4e4, 3e4], [3e4, 9e4]])
    hits = {m: 0 for m in ("hotelling", "chi2")}
    trials = 4000
    for _ in range(trials):
        pts = rng.multivariate_normal([100.0, -50.0], cov, size=11)
        for m in hits:
            hits[m] += stats.inside(stats.ellipse(pts[:10], m), *pts[10])
    assert hits["hotelling"] / trials == pytest.approx(0.95, abs=0.012)
    assert hits["chi2"] / trials == pytest.approx(0.85, abs=0.02)


def fake_results(n=12, k=(1, 2), seed=0):
    rng = np.random.default_rng(seed)
    frame = Environment.from_config(
        Section({"origin_lat_deg": 34.0, "origin_lon_deg": 139.5}, "<t>", "frame")
    )
    results = []
    for i in range(n):
        surf = []
        for kk in k:
            north, east = rng.normal([300.0 * kk, -500.0], [400.0, 250.0])
            lat, lon = frame.to_latlon(north, east)
            d = math.hypot(north, east)
            surf.append(
                {
                    "k": kk,
                    "t_s": 33000.0 * kk + rng.normal(0, 300),
                    "time_utc": f"2025-03-01T0{kk}:00:00Z",
                    "lat": lat,
                    "lon": lon,
                    "north_m": north,
                    "east_m": east,
                    "distance_m": d,
                    "inside": d <= 1500.0,
                }
            )
        results.append(
            {
                "member": i,
                "truth": False,
                "status": "ok",
                "end": "time limit",
                "reason": "",
                "surfacings": surf,
                "track": [[0.0, 0.0, 0.0], [1.0, north, east]],
            }
        )
    results[3].update(status="failed", reason="emergency ascent: depth_limit")
    return results, frame


def test_geojson_follows_rfc7946_and_the_ellipse_holds_its_mean():
    results, frame = fake_results()
    table = stats.surfacing_table(results, 1500.0)
    doc = json.loads(json.dumps(geojson(table, results, frame, 1500.0, (34.0, 139.5))))
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds.count("ellipse_95") == 2 and kinds.count("bounding_box") == 2 and "failed_member" in kinds
    for f in doc["features"]:
        if f["geometry"]["type"] != "Polygon":
            continue
        ring = np.array(f["geometry"]["coordinates"][0])
        assert np.array_equal(ring[0], ring[-1])  # closed
        assert np.all((139.0 < ring[:, 0]) & (ring[:, 0] < 140.0))  # [lon, lat] order
        assert np.all((33.5 < ring[:, 1]) & (ring[:, 1] < 34.5))
        area2 = np.sum(ring[:-1, 0] * ring[1:, 1] - ring[1:, 0] * ring[:-1, 1])
        assert area2 > 0  # counter-clockwise
        props = f["properties"]
        if props["kind"] == "watch_circle":
            r = [math.hypot(*local_from_latlon(lat, lon, 34.0, 139.5)) for lon, lat in ring]
            assert r == pytest.approx([1500.0] * len(r), abs=0.2)  # 1e-6 deg = 0.1 m
        if props["kind"] == "ellipse_95":
            row = table[props["surfacing"] - 1]
            mean_ll = frame.to_latlon(row["mean_north_m"], row["mean_east_m"])
            assert PolygonPath(ring).contains_point((mean_ll[1], mean_ll[0]))
            pts = [s for r in results for s in r["surfacings"] if s["k"] == props["surfacing"]]
            assert props["p_inside_watch_circle"] == pytest.approx(
                sum(s["inside"] for s in pts) / len(pts), abs=1e-4
            )


# ---- members on the engine -------------------------------------------------------------------------
@pytest.mark.slow
def test_members_differ_by_their_current_error_and_a_failed_member_says_why(tmp_path):
    mission = shallow_mission(tmp_path)
    setup = setup_paths(
        ForecastSetup(str(mission), 34.0, 139.5, 3.0, ocean_path=str(currents_only(tmp_path)))
    )
    a, b = run_member(setup, 0), run_member(setup, 1)
    assert a["status"] == b["status"] == "ok" and a["surfacings"] and b["surfacings"]
    sa, sb = a["surfacings"][0], b["surfacings"][0]
    assert math.hypot(sa["north_m"] - sb["north_m"], sa["east_m"] - sb["east_m"]) > 5.0
    assert a["refreshes"] >= a["sim_s"] / 300  # re-sampled along the track every 300 s
    assert run_member(setup, 0)["surfacings"] == a["surfacings"]  # a member is reproducible
    # a vehicle 3 kg too heavy (drawn from a posterior) cannot lift off: emergency ascent, drop weight
    raw = yaml.safe_load((ROOT / "config/vehicles/tsukuyomi.yaml").read_text())
    raw["effects"] = {"net_mass_error": {"g": 3000.0}}
    raw["posterior"] = {"effects.net_mass_error.g": {"std": 1.0}}
    (tmp_path / "heavy.yaml").write_text(yaml.safe_dump(raw))
    heavy = run_member(
        setup_paths(
            ForecastSetup(
                str(mission),
                34.0,
                139.5,
                3.0,
                ocean_path=str(currents_only(tmp_path)),
                vehicle_path=str(tmp_path / "heavy.yaml"),
            )
        ),
        0,
    )
    assert heavy["status"] == "failed" and heavy["reason"].startswith("emergency ascent: ")
    assert heavy["params"]["effects.net_mass_error.g"] == pytest.approx(3000.0, abs=5.0)


@pytest.mark.slow
def test_truth_check_small(tmp_path):
    """The 40-seed study is docs/forecast/coverage_study.py (docs/forecast.md). Here 3 seeds of 8 members on a
    one-cycle mission: every truth lies inside its ensemble's 99 % ellipse."""
    from glider_sim.forecast.ensemble import dask_client

    template = ForecastSetup(
        str(shallow_mission(tmp_path)), 34.0, 139.5, 4.0, ocean_path=str(currents_only(tmp_path)), seed=100
    )
    with dask_client(workers=2) as client:
        rows = truth_check(template, [1, 2, 3], 8, client, start_window_h=24.0, progress=False, level=0.99)
    # a member may capsize at lift-off in this 500 m variant's 0.25 m/s bottom current (docs/forecast.md)
    assert len(rows) == 3 and all(r["d2"] is not None and r["reached"] >= 6 for r in rows)
    assert coverage(rows, "hotelling") == (1.0, 3)


# ---- the command line ------------------------------------------------------------------------------
def forecast_cmd(out: Path, *args) -> list[str]:
    return [
        sys.executable,
        "-m",
        "glider_sim.cli.main",
        "forecast",
        "--out",
        str(out),
        "--no-progress",
        *map(str, args),
    ]


def run_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")  # workers import this checkout
    return env


@pytest.mark.slow
def test_forecast_on_the_default_mission_with_the_shipped_sample_on_a_local_cluster(tmp_path):
    out = tmp_path / "fc"
    proc = subprocess.run(
        forecast_cmd(
            out,
            "--mission",
            MISSION,
            "--ocean",
            ROOT / "config/ocean/izu_sample.yaml",
            "--start-lat",
            34.001,
            "--start-lon",
            139.499,
            "--hours",
            9.6,
            "--members",
            2,
            "--workers",
            2,
        ),
        cwd=ROOT,
        env=run_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "LocalCluster (2 workers)" in proc.stdout and "P(inside 1500 m)" in proc.stdout
    rows = list(csv.DictReader((out / "members.csv").open()))
    assert sorted({r["member"] for r in rows}) == ["0", "1"] and {r["k"] for r in rows} == {"1"}
    summary = json.loads((out / "summary.json").read_text())
    first = summary["surfacings"][0]
    assert first["reached"] == 2
    assert first["p_inside"] == sum(float(r["distance_m"]) <= 1500.0 for r in rows) / 2
    assert summary["current_error"]["std_east_mps"] == 0.03
    doc = json.loads((out / "surfacings.geojson").read_text())
    assert doc["type"] == "FeatureCollection" and any(
        f["properties"]["kind"] == "bounding_box" for f in doc["features"]
    )
    assert (out / "plan_view.png").stat().st_size > 10000


@pytest.mark.slow
def test_bad_input_stops_the_forecast_before_any_member_runs(tmp_path):
    proc = subprocess.run(
        forecast_cmd(
            tmp_path / "fc",
            "--mission",
            MISSION,
            "--ocean",
            ROOT / "config/ocean/izu_sample.yaml",
            "--start-lat",
            34.0,
            "--start-lon",
            139.5,
            "--hours",
            80,
            "--members",
            2,
        ),
        cwd=ROOT,
        env=run_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 2
    assert "izu_cmems_sample.nc: variable 'uo': time 2025-03-04T08:00:00Z is outside the file" in proc.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(proc: subprocess.Popen) -> None:
    """End a process started in its own session, and its children, by its process group."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)


@pytest.mark.slow
def test_forecast_on_a_dask_scheduler_and_worker_on_localhost(tmp_path):
    dask = Path(sys.executable).parent / "dask"
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = run_env()
    procs = []
    try:
        procs.append(
            subprocess.Popen(
                [dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                cwd=ROOT,
                env=env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=open(tmp_path / "scheduler.log", "w"),
            )
        )
        procs.append(
            subprocess.Popen(
                [
                    dask,
                    "worker",
                    address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--name",
                    "glider-test-worker",
                ],
                cwd=tmp_path,
                env=env,
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=open(tmp_path / "worker.log", "w"),
            )
        )
        mission = shallow_mission(tmp_path)
        raw = yaml.safe_load((ROOT / "config/vehicles/tsukuyomi.yaml").read_text())
        raw["effects"] = {"net_mass_error": {"g": 0.0}}
        raw["posterior"] = {
            "effects.net_mass_error.g": {"std": 1500.0}
        }  # some members cannot dive or lift off
        (tmp_path / "vehicle_updated.yaml").write_text(yaml.safe_dump(raw))
        out = tmp_path / "fc"
        deadline = time.monotonic() + 60
        while "Registered to" not in (tmp_path / "worker.log").read_text():
            assert time.monotonic() < deadline, (tmp_path / "worker.log").read_text()[-2000:]
            time.sleep(0.5)
        proc = subprocess.run(
            forecast_cmd(
                out,
                "--mission",
                mission,
                "--ocean",
                currents_only(tmp_path),
                "--vehicle",
                tmp_path / "vehicle_updated.yaml",
                "--start-lat",
                34.0,
                "--start-lon",
                139.5,
                "--hours",
                3.0,
                "--members",
                4,
                "--seed",
                2,
                "--scheduler",
                address,
            ),
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert f"on {address} (1 workers)" in proc.stdout
        summary = json.loads((out / "summary.json").read_text())
        assert summary["posterior"] == {"effects.net_mass_error.g": {"mean": 0.0, "std": 1500.0}}
        failed = summary["failed_members"]
        assert failed and all(f["reason"].startswith(("emergency ascent: ", "diverged: ")) for f in failed)
        reached = summary["surfacings"][0]["reached"] if summary["surfacings"] else 0
        assert reached == 4 - len(failed)  # the failed members did not stop the others
        rows = list(csv.DictReader((out / "members.csv").open()))
        assert {r["member"] for r in rows} == {"0", "1", "2", "3"}
    finally:
        for p in reversed(procs):
            stop(p)
