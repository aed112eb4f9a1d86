"""Forecast outputs: members.csv, surfacings.geojson (RFC 7946), summary.json and plan_view.png."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from glider_sim.forecast.stats import outline

COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def _ll(frame, north_m: float, east_m: float) -> list[float]:
    lat, lon = frame.to_latlon(float(north_m), float(east_m))
    return [round(lon, 6), round(lat, 6)]  # GeoJSON order: longitude, latitude


def _ring(frame, pts: np.ndarray) -> list[list[float]]:
    ring = [_ll(frame, n, e) for n, e in pts]
    ring[-1] = ring[0]
    return ring


def geojson(
    table: list[dict], results: list[dict], frame, radius_m: float, start: tuple[float, float]
) -> dict:
    """FeatureCollection: the watch circle, the start, and per surfacing its 95 % ellipse, bounding box
    and member positions; failed members at their last position with the reason."""
    s = np.linspace(0.0, 2.0 * math.pi, 73)
    circle = np.column_stack([radius_m * np.sin(s), radius_m * np.cos(s)])  # counter-clockwise
    feats = [
        {
            "type": "Feature",
            "geometry": {"type": "Polygon", "coordinates": [_ring(frame, circle)]},
            "properties": {
                "kind": "watch_circle",
                "radius_m": radius_m,
                "stroke": "#d62728",
                "fill-opacity": 0.0,
            },
        },
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [round(start[1], 6), round(start[0], 6)]},
            "properties": {"kind": "start"},
        },
    ]
    for row in table:
        k = row["k"]
        colour = COLOURS[(k - 1) % len(COLOURS)]
        common = {
            "surfacing": k,
            "members": row["members"],
            "reached": row["reached"],
            "p_inside_watch_circle": round(row["p_inside"], 4),
            "time_earliest_utc": min(row["time_utc"]),
            "time_latest_utc": max(row["time_utc"]),
        }
        ell = row["ellipse"]
        if ell is not None:
            feats.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "Polygon", "coordinates": [_ring(frame, outline(ell))]},
                    "properties": {
                        "kind": f"ellipse_{round(ell['level'] * 100)}",
                        **common,
                        "method": ell["method"],
                        "semi_axes_m": [round(x, 1) for x in ell["semi_axes_m"]],
                        "major_axis_deg_from_north": round(ell["angle_deg"], 1),
                        "stroke": colour,
                        "fill": colour,
                        "fill-opacity": 0.2,
                    },
                }
            )
        b = row["bbox"]
        box = [
            [b["lon_min"], b["lat_min"]],
            [b["lon_max"], b["lat_min"]],
            [b["lon_max"], b["lat_max"]],
            [b["lon_min"], b["lat_max"]],
            [b["lon_min"], b["lat_min"]],
        ]
        feats.append(
            {
                "type": "Feature",
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [[[round(x, 6), round(y, 6)] for x, y in box]],
                },
                "properties": {"kind": "bounding_box", **common, "stroke": colour, "fill-opacity": 0.0},
            }
        )
        pts = [
            [round(s_["lon"], 6), round(s_["lat"], 6)]
            for r in results
            if not r.get("truth")
            for s_ in r["surfacings"]
            if s_["k"] == k
        ]
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "MultiPoint", "coordinates": pts},
                "properties": {"kind": "member_surfacings", **common, "marker-color": colour},
            }
        )
    for r in results:
        if r["status"] != "ok" and r["track"]:
            _, n, e = r["track"][-1]
            feats.append(
                {
                    "type": "Feature",
                    "geometry": {"type": "Point", "coordinates": _ll(frame, n, e)},
                    "properties": {"kind": "failed_member", "member": r["member"], "reason": r["reason"]},
                }
            )
    return {"type": "FeatureCollection", "features": feats}


def write_members_csv(path: Path, results: list[dict]) -> None:
    cols = [
        "member",
        "k",
        "time_utc",
        "t_s",
        "lat",
        "lon",
        "north_m",
        "east_m",
        "distance_m",
        "inside",
        "status",
        "end",
        "reason",
    ]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in sorted(results, key=lambda r: r["member"]):
            rows = r["surfacings"] or [{}]
            for s in rows:
                w.writerow(
                    [
                        r["member"],
                        s.get("k", ""),
                        s.get("time_utc", ""),
                        s.get("t_s", ""),
                        _fmt(s.get("lat"), 6),
                        _fmt(s.get("lon"), 6),
                        _fmt(s.get("north_m"), 1),
                        _fmt(s.get("east_m"), 1),
                        _fmt(s.get("distance_m"), 1),
                        s.get("inside", ""),
                        r["status"],
                        r["end"],
                        r["reason"],
                    ]
                )


def _fmt(x, digits: int) -> str:
    return "" if x is None else f"{x:.{digits}f}"


def write_summary(path: Path, info: dict, table: list[dict], results: list[dict]) -> None:
    rows = []
    for row in table:
        row = dict(row)
        row.pop("time_utc")
        if row["ellipse"] is not None:
            row["ellipse"] = {k: v for k, v in row["ellipse"].items() if k != "cov_inv"}
        rows.append(row)
    failed = [
        {"member": r["member"], "end": r["end"], "reason": r["reason"]}
        for r in results
        if r["status"] != "ok"
    ]
    path.write_text(json.dumps({**info, "surfacings": rows, "failed_members": failed}, indent=1))


def plot_plan_view(
    path: Path,
    table: list[dict],
    results: list[dict],
    env,
    circle_centre: tuple[float, float],
    radius_m: float,
    title: str,
) -> None:
    """All member tracks over the bathymetry, with the watch circle, surfacings and 95 % ellipses (km)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cn, ce = circle_centre
    fig, ax = plt.subplots(figsize=(8, 7))
    tracks = [np.array(r["track"]) for r in results if r["track"] and not r.get("truth")]
    north = np.concatenate([t[:, 1] for t in tracks] + [np.array([-radius_m, radius_m])]) / 1e3
    east = np.concatenate([t[:, 2] for t in tracks] + [np.array([-radius_m, radius_m])]) / 1e3
    pad = 0.15 * max(np.ptp(north), np.ptp(east), 1.0)
    x0, x1, y0, y1 = east.min() - pad, east.max() + pad, north.min() - pad, north.max() + pad
    sb = env.seabed_tables()
    if sb["depth"].shape[0] > 1 and sb["depth"].shape[1] > 1:
        bn, be = (np.asarray(sb["north"]) - cn) / 1e3, (np.asarray(sb["east"]) - ce) / 1e3
        mn, me = (bn >= y0 - 1) & (bn <= y1 + 1), (be >= x0 - 1) & (be <= x1 + 1)
        if mn.sum() > 1 and me.sum() > 1:
            d = np.asarray(sb["depth"])[np.ix_(mn, me)]
            cf = ax.contourf(be[me], bn[mn], d, levels=12, cmap="Blues", alpha=0.8)
            cs = ax.contour(be[me], bn[mn], d, levels=cf.levels, colors="k", linewidths=0.3, alpha=0.5)
            ax.clabel(cs, fontsize=6, fmt="%d")
            fig.colorbar(cf, ax=ax, label="seabed depth [m]", shrink=0.8)
    for t in tracks:
        ax.plot(t[:, 2] / 1e3, t[:, 1] / 1e3, lw=0.5, color="0.35", alpha=0.5)
    for row in table:
        colour = COLOURS[(row["k"] - 1) % len(COLOURS)]
        pts = np.array(
            [
                [s["north_m"], s["east_m"]]
                for r in results
                if not r.get("truth")
                for s in r["surfacings"]
                if s["k"] == row["k"]
            ]
        )
        ax.plot(
            pts[:, 1] / 1e3,
            pts[:, 0] / 1e3,
            "o",
            ms=3,
            color=colour,
            label=f"surfacing {row['k']}: P(inside) {row['p_inside']:.2f} "
            f"({row['reached']}/{row['members']})",
        )
        if row["ellipse"] is not None:
            o = outline(row["ellipse"])
            ax.plot(o[:, 1] / 1e3, o[:, 0] / 1e3, color=colour, lw=1.2)
    for r in results:
        if r["status"] != "ok" and r["track"]:
            ax.plot(r["track"][-1][2] / 1e3, r["track"][-1][1] / 1e3, "x", color="k", ms=7)
    s = np.linspace(0, 2 * np.pi, 200)
    ax.plot(
        radius_m * np.sin(s) / 1e3, radius_m * np.cos(s) / 1e3, "--", color="tab:red", label="watch circle"
    )
    if tracks:
        ax.plot(tracks[0][0, 2] / 1e3, tracks[0][0, 1] / 1e3, "k*", ms=10, label="start")
    ax.set(
        xlim=(x0, x1),
        ylim=(y0, y1),
        xlabel="east of the watch-circle centre [km]",
        ylabel="north [km]",
        aspect="equal",
        title=title,
    )
    ax.legend(fontsize=7, loc="upper left")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
