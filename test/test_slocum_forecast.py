"""`glider-sim forecast --slocum`: ensemble members of a Slocum mission, the bounding box of their tracks
and the per-surfacing ellipses as GeoJSON."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from glider_control.slocum.run import Start
from glider_sim.forecast.slocum import Spec, geojson, run_member, summarise

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "test" / "data" / "slocum" / "missions" / "small.mi"
G2 = ROOT / "config" / "vehicles" / "slocum_g2_shallow.yaml"
START = Start(t0=1566395646.0, lat=54.34, lon=7.41667, current=(0.05, 0.0), water_v=(0.05, 0.0),
              water_depth_m=30.0)


def test_members_differ_by_current_and_the_box_holds_every_track():
    spec = Spec(str(SMALL), str(G2), START, hours=0.4, current_std=0.1, seed=3)
    results = [run_member(spec, i) for i in range(5)]
    assert results[0]["current"] == (0.05, 0.0)                        # member 0: the start current
    assert len({r["current"] for r in results}) == 5
    assert all(len(r["surfacings"]) == 1 for r in results)              # small.mi quits at its surfacing
    summary = summarise(spec, results)
    w, s, e, n = summary["bbox"]
    for r in results:
        for _, la, lo in r["track"]:
            assert w <= lo <= e and s <= la <= n
    assert w <= START.lon <= e and s <= START.lat <= n
    ends = np.array([r["surfacings"][0][2] for r in results])
    assert ends.max() - ends.min() > 1e-4                               # the current spread moves them
    surf = summary["surfacings"][0]
    assert surf["members"] == 5 and surf["ellipse"][0] == surf["ellipse"][-1]
    gj = geojson(spec, summary)
    kinds = [f["properties"]["kind"] for f in gj["features"]]
    assert kinds[:2] == ["bounding_box", "start"] and "ellipse_95" in kinds
    ring = gj["features"][0]["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1] and len(ring) == 5


def test_forecast_cli_on_dask(tmp_path):
    args = ["forecast", "--slocum", SMALL, "--vehicle", G2, "--start-lat", "54.34", "--start-lon", "7.41667",
            "--start-time", "2019-08-21T13:54:06Z", "--water-depth", "30", "--current", "0.05", "0.0",
            "--hours", "0.3", "--members", "4", "--workers", "1", "--out", tmp_path]
    proc = subprocess.run([sys.executable, "-m", "glider_sim.cli.main", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    gj = json.loads((tmp_path / "slocum_forecast.geojson").read_text())
    info = json.loads((tmp_path / "slocum_forecast.json").read_text())
    assert gj["type"] == "FeatureCollection" and info["members"] == 4
    w, s, e, n = gj["bbox"]
    assert w < 7.41667 < e or math.isclose(w, 7.41667, abs_tol=1e-3)
    assert s <= 54.34 <= n
