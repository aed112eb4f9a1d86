"""The truth check: does the forecast's 95 % ellipse hold the true surfacing 95 % of the time?

For each seed, a "true" run flies the mission in the forecast field plus a known error (a
realisation of the same error model from a stream the members never use, optionally scaled), from a
start time and position drawn for that seed; an ensemble of the same setup forecasts it. Coverage is
the fraction of the truth's surfacings that fall inside the ensemble's ellipses.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from glider_sim.engine.vehicle import config_path
from glider_sim.forecast.ensemble import collect, submit
from glider_sim.forecast.member import ForecastSetup, load_base, setup_paths
from glider_sim.forecast.stats import METHODS, ellipse, mahalanobis2, surfacing_table


def seed_setup(
    template: ForecastSetup, seed: int, start_window_h: float, start_radius_m: float
) -> ForecastSetup:
    """The template with this seed's start time (uniform in the first start_window_h of the field) and
    start position (uniform in a disc of start_radius_m about the template's start)."""
    base = load_base(setup_paths(template))
    rng = np.random.default_rng([template.seed, 7, seed])
    start = base.start_time + np.timedelta64(int(rng.uniform(0.0, start_window_h) * 3600), "s")
    r, a = start_radius_m * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
    frame = base.circle_frame
    n0, e0 = frame.to_local(template.start_lat, template.start_lon)
    lat, lon = frame.to_latlon(n0 + r * math.cos(a), e0 + r * math.sin(a))
    return dataclasses.replace(
        template, seed=seed, start_time=str(start)[:19] + "Z", start_lat=lat, start_lon=lon
    )


def truth_check(
    template: ForecastSetup,
    seeds: list[int],
    members: int,
    client,
    start_window_h: float = 36.0,
    start_radius_m: float = 500.0,
    level: float = 0.95,
    progress: bool = True,
) -> list[dict]:
    """Per seed and truth surfacing: the truth's squared Mahalanobis distance and each method's radius²."""
    setups = [setup_paths(seed_setup(template, s, start_window_h, start_radius_m)) for s in seeds]
    for setup in setups:
        load_base(setup).env.field.check_window(setup.hours)
    tasks = [t for s in setups for t in submit(s, members, client, truth=True)]  # all seeds queued at once
    by_seed: dict[int, list[dict]] = {s.seed: [] for s in setups}
    for setup, result in collect(tasks, progress):
        by_seed[setup.seed].append(result)
    rows = []
    for setup in setups:
        results = by_seed[setup.seed]
        truth = next(r for r in results if r["truth"])
        table = {row["k"]: row for row in surfacing_table(results, 1.0)}
        for s in truth["surfacings"]:
            row = table.get(s["k"])
            pts = (
                None
                if row is None
                else np.array(
                    [
                        [m["north_m"], m["east_m"]]
                        for r in results
                        if not r["truth"]
                        for m in r["surfacings"]
                        if m["k"] == s["k"]
                    ]
                )
            )
            entry = {
                "seed": setup.seed,
                "k": s["k"],
                "truth_status": truth["status"],
                "reached": 0 if pts is None else len(pts),
                "d2": None,
                "radius2": {},
            }
            ell = None if pts is None else ellipse(pts, "chi2", level)
            if ell is not None:
                entry["d2"] = float(
                    mahalanobis2(
                        np.array([s["north_m"], s["east_m"]]), np.array(ell["mean"]), np.array(ell["cov_inv"])
                    )[0]
                )
                entry["radius2"] = {m: ellipse(pts, m, level)["radius2"] for m in METHODS}
            rows.append(entry)
    return rows


def coverage(rows: list[dict], method: str) -> tuple[float, int]:
    """(fraction of the truth surfacings inside the method's ellipse, count)."""
    usable = [r for r in rows if r["d2"] is not None]
    if not usable:
        return math.nan, 0
    return sum(r["d2"] <= r["radius2"][method] for r in usable) / len(usable), len(usable)


def shallow_variant(
    mission_path: str | Path, out_path: str | Path, seabed_m: float = 500.0, cycles: int = 1
) -> Path:
    """The mission moved onto a flat seabed of `seabed_m` with a 10 min sleep and a brake that stays
    heavy (-400 cc), so one cycle takes ~2.7 h instead of ~9.3 h: for quick truth checks and tests."""


    mission_path = Path(mission_path)
    d = yaml.safe_load(mission_path.read_text())
    local = mission_path.parent / d["vehicle"]
    d["vehicle"] = str(
        local.resolve() if local.exists() else config_path(f"vehicles/{Path(d['vehicle']).name}")
    )
    d["environment"]["seabed"] = {"kind": "constant", "depth_m": seabed_m}
    m = d["mission"]
    m["cycles"], m["seabed_depth_m"] = cycles, seabed_m
    m["states"]["brake"]["pump_cc"] = -400.0
    m["states"]["sleep"].update(duration_s=600.0, pump_cc=-400.0)
    out_path = Path(out_path)
    out_path.write_text(yaml.safe_dump(d))
    return out_path
