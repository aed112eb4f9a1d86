"""Replay (hindcast) of a real Slocum segment: fly the mission from the dbd file's first fix and time, for
its duration, in its water (depth, density from its CTD, its depth-averaged current), then compare the
simulated flight with the real one using the same analysis on both dbd-named tables.

What the glider knew at the start is taken from the file, as its own software state: the current estimate
m_water_vx/vy and m_avg_speed of the first record, the goto_list waypoint it was steering to, and when the
previous surfacing started (the every-when_secs timer), read from the newest earlier full-resolution file
of the same mission when there is one. The true sea current is the estimate the glider made at the end of
the segment (`hindcast`) or, for a forecast, the one it had at the start (`forecast`).
"""
from __future__ import annotations

import glob
import math
import re
from pathlib import Path

import gsw
import numpy as np

from glider_control.slocum.reader import Mission, ddmm_to_deg
from glider_control.slocum.run import Start
from glider_sim.engine.frames import local_from_latlon, wrap_pi
from glider_sim.gap.data import find_cache_dir

UNDERWATER_M = 1.0          # deeper than this counts as underwater (time underwater, surfacing)
TURN_PROMINENCE_M = 5.0     # an inflection: the depth turns by more than this before turning back
ALTIMETER_RANGE_M = 30.0    # altitudes beyond this are not used for the seabed (Slocum altimeter, ~30 m)
SEABED_GRID_M = 1000.0      # spacing of the seabed grid of a replay
SEABED_HALF_WIDTH_M = 20000.0   # its extent about the start fix (held beyond)
SURFACE_STAY_S = 60.0       # a top spent longer than this above UNDERWATER_M is a surfacing, not a turn
SEGMENT_RE = re.compile(r"(.*-)(\d+)-(\d+)-(\d+)\.[a-z]bd$")


def _dbd(files: list[str]):
    import dbdreader
    return dbdreader.MultiDBD(filenames=files, cacheDir=find_cache_dir(files))


def _get(dbd, name: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        t, v = dbd.get(name)
    except Exception:                 # dbdreader raises when a channel is in the list but never logged
        return np.zeros(0), np.zeros(0)
    return np.asarray(t, float), np.asarray(v, float)


def real_table(pattern: str) -> dict[str, np.ndarray]:
    """The channels the comparison uses, from the dbd/ebd pair matching `pattern`, on the m_depth times;
    positions in decimal degrees (dbdreader converts DDMM.mmm)."""
    files = sorted(glob.glob(pattern))
    if not files:
        raise FileNotFoundError(f"{pattern}: no Slocum .dbd/.ebd files match")
    dbd = _dbd(files)
    t, z = _get(dbd, "m_depth")
    out = {"m_present_time": t, "m_depth": z}
    for name in ("m_heading", "c_heading", "m_altitude", "m_water_vx", "m_water_vy", "m_avg_speed",
                 "m_ballast_pumped", "m_battpos", "c_wpt_lat", "c_wpt_lon", "m_dist_to_wpt", "m_lat",
                 "m_lon"):
        tt, v = _get(dbd, name)
        out["raw_" + name] = (tt, v)
        if len(tt) < 2:
            out[name] = np.full(len(t), np.nan)
        elif name in ("c_heading", "c_wpt_lat", "c_wpt_lon"):       # a command holds until the next record
            idx = np.searchsorted(tt, t, side="right") - 1
            out[name] = np.where(idx >= 0, v[np.clip(idx, 0, None)], np.nan)
        else:
            out[name] = np.interp(t, tt, v, left=np.nan, right=np.nan)
    try:
        tg, lat, lon = dbd.get_sync("m_gps_lat", "m_gps_lon")
        ok = (np.abs(lat) <= 90) & (np.abs(lon) <= 180)
        out["fixes"] = (np.asarray(tg)[ok], np.asarray(lat)[ok], np.asarray(lon)[ok])
    except Exception:
        out["fixes"] = (np.zeros(0),) * 3
    try:
        tc, temp, cond, pres = dbd.get_sync("sci_water_temp", "sci_water_cond", "sci_water_pressure")
        out["ctd"] = (np.asarray(temp), np.asarray(cond), np.asarray(pres))
    except Exception:
        out["ctd"] = None
    dbd.close()
    out["files"] = files
    return out


def density_table(ctd, lat: float, lon: float) -> tuple[list, list] | None:
    """In-situ density (TEOS-10, gsw) of the segment's CTD casts, averaged in 1 m depth bins."""
    if ctd is None:
        return None
    temp, cond, pres = ctd
    ok = (cond > 0.1) & (pres > 0.05)
    p = pres[ok] * 10.0                                               # bar -> dbar
    sp = gsw.SP_from_C(cond[ok] * 10.0, temp[ok], p)
    sa = gsw.SA_from_SP(sp, p, lon, lat)
    rho = gsw.rho(sa, gsw.CT_from_t(sa, temp[ok], p), p)
    z = -gsw.z_from_p(p, lat)
    bins = np.floor(z).astype(int)
    depths, dens = [], []
    for b in np.unique(bins):
        sel = bins == b
        if sel.sum() >= 3:
            depths.append(float(b) + 0.5)
            dens.append(float(np.median(rho[sel])))
    return (depths, dens) if len(depths) >= 2 else None


def seabed_grid(t_alt: np.ndarray, water: np.ndarray, t0: float, lat0: float, lon0: float,
                end: tuple[float, float, float]):
    """The seabed under the segment as a slope along the track and level across it: depth = a + b s, s the
    distance along the line from the start fix to the surfacing fix `end` (t, lat, lon), where the glider
    is placed at a constant speed over ground between the two fixes (its dead reckoning carries the old
    current estimate and does not place it better); a least-squares fit of the water depths `water`
    (m_depth + m_altitude at the altimeter's times `t_alt`), clipped to the measured range, as a
    SEABED_GRID_M grid (north_m, east_m, depth_m[n][e]) about the start."""
    un, ue = local_from_latlon(end[1], end[2], lat0, lon0)
    length = math.hypot(un, ue)
    if len(water) < 10 or length < 100.0:
        return None
    un, ue = un / length, ue / length
    along = np.clip((t_alt - t0) / (end[0] - t0), 0.0, 1.0) * length
    depth = water
    (a, b), *_ = np.linalg.lstsq(np.column_stack([np.ones(len(water)), along]), depth, rcond=None)
    axis = np.arange(-SEABED_HALF_WIDTH_M, SEABED_HALF_WIDTH_M + 1.0, SEABED_GRID_M)
    rows = [[float(np.clip(a + b * (nn * un + ee * ue), depth.min(), depth.max())) for ee in axis]
            for nn in axis]
    return axis.tolist(), axis.tolist(), rows


def previous_trigger(path: str) -> float | None:
    """When the newest earlier full-resolution segment of the same mission started its last surfacing
    (x_surface_active rising above 0), or None."""
    m = SEGMENT_RE.match(Path(path).name)
    if m is None:
        return None
    prefix, day, mission, seg = m.groups()
    earlier = []
    for f in glob.glob(str(Path(path).parent / f"{prefix}{day}-{mission}-*.dbd")):
        mm = SEGMENT_RE.match(Path(f).name)
        if mm and int(mm.group(4)) < int(seg):
            earlier.append((int(mm.group(4)), f))
    for _, f in sorted(earlier, reverse=True):
        trigger = last_trigger(f)
        if trigger is not None:
            return trigger
    return None


def last_trigger(path: str) -> float | None:
    """The last surfacing trigger in the file (x_surface_active rising above 0), or None."""
    t, v = _get(_dbd([path]), "x_surface_active")
    rises = t[1:][(v[1:] > 0) & (v[:-1] <= 0)] if len(v) > 1 else []
    return float(rises[-1]) if len(rises) else None


def waypoint_index(mission: Mission, real: dict, lat: float, lon: float) -> int | None:
    """The goto_list waypoint the glider steered to at the start: the logged c_wpt_lat/lon, else the one
    whose distance from the first fix is nearest the first logged m_dist_to_wpt."""
    goto = next((b for b in mission.behaviors if b.name == "goto_list"), None)
    if goto is None:
        return None
    t, d = real["raw_m_dist_to_wpt"]
    if not len(d):
        return None
    dist = [math.hypot(*local_from_latlon(w[0], w[1], lat, lon)) for w in goto.waypoints]
    return int(np.argmin([abs(x - d[0]) for x in dist]))


def replay_start(mission: Mission, pattern: str, case: str = "hindcast") -> tuple[Start, dict, float]:
    """(Start, the real table, the duration in s) of a replay of the segment `pattern`."""
    real = real_table(pattern)
    t = real["m_present_time"]
    tf, lat, lon = real["fixes"]
    if not len(tf):
        raise ValueError(f"{pattern}: no GPS fix to start from")
    vx_t, vx = real["raw_m_water_vx"]
    _, vy = real["raw_m_water_vy"]
    own = (float(vx[0]), float(vy[0])) if len(vx) else (0.0, 0.0)
    sea = (float(vx[-1]), float(vy[-1])) if case == "hindcast" and len(vx) else own
    ta, alt = real["raw_m_altitude"]
    ok = np.isfinite(alt) & (alt > 0.5) & (alt < ALTIMETER_RANGE_M)
    ta, water_depths = ta[ok], alt[ok] + np.interp(ta[ok], t, real["m_depth"])
    water = float(np.median(water_depths)) if ok.any() else None
    after = np.where(tf > t[np.nan_to_num(real["m_depth"]) > UNDERWATER_M][-1])[0]
    k = after[0] if len(after) else len(tf) - 1
    end_fix = (float(tf[k]), float(lat[k]), float(lon[k]))
    seabed = seabed_grid(ta, water_depths, float(t[0]), float(lat[0]), float(lon[0]), end_fix)
    first = lambda name, default: (float(real["raw_" + name][1][0])            # noqa: E731
                                   if len(real["raw_" + name][1]) else default)
    start = Start(t0=float(t[0]), lat=float(lat[0]), lon=float(lon[0]), current=sea, water_v=own,
                  water_depth_m=water, seabed_grid=seabed,
                  initial_wpt=waypoint_index(mission, real, float(lat[0]), float(lon[0])),
                  cycle_start=previous_trigger(real["files"][0]),
                  heading_deg=math.degrees(float(np.nanmedian(real["m_heading"][:5]))),
                  avg_speed=first("m_avg_speed", 0.25),
                  density=density_table(real["ctd"], float(lat[0]), float(lon[0])))
    return start, real, float(t[-1] - t[0])


# ---- the comparison: one analysis for the real and the simulated table ----------------------------------

def inflections(t: np.ndarray, z: np.ndarray) -> list[tuple[float, float, str]]:
    """Turning points of the depth (time, depth, 'bottom'|'top'): a bottom is a maximum after which the
    glider rises by TURN_PROMINENCE_M, a top a minimum after which it sinks by as much; the surfacing at
    the end is not a turn (a top is a surfacing when the glider stays above UNDERWATER_M for
    SURFACE_STAY_S)."""
    ok = np.isfinite(z)
    t, z = t[ok], z[ok]
    out = []
    i_ext, going_down = 0, True
    for i in range(1, len(z)):
        if going_down:
            if z[i] > z[i_ext]:
                i_ext = i
            elif z[i_ext] - z[i] > TURN_PROMINENCE_M:
                out.append((t[i_ext], z[i_ext], "bottom"))
                i_ext, going_down = i, False
        else:
            if z[i] < z[i_ext]:
                i_ext = i
            elif z[i] - z[i_ext] > TURN_PROMINENCE_M:
                a = b = i_ext
                while a > 0 and z[a - 1] < UNDERWATER_M:
                    a -= 1
                while b < len(z) - 1 and z[b + 1] < UNDERWATER_M:
                    b += 1
                if z[i_ext] >= UNDERWATER_M or t[b] - t[a] < SURFACE_STAY_S:
                    out.append((t[i_ext], z[i_ext], "top"))
                i_ext, going_down = i, True
    return out


def metrics(table: dict, fixes: tuple[np.ndarray, np.ndarray, np.ndarray]) -> dict:
    """Turns, inflection depths, half-cycle periods, time underwater, heading minus c_heading below 3 m,
    and the surfacing fix (the first fix after the last time underwater)."""
    t, z = np.asarray(table["m_present_time"], float), np.asarray(table["m_depth"], float)
    turns = inflections(t, z)
    under = t[np.nan_to_num(z) > UNDERWATER_M]
    bottoms = [d for _, d, k in turns if k == "bottom"]
    tops = [d for _, d, k in turns if k == "top"]
    dives, climbs = [], []
    for (ta, _, ka), (tb, _, kb) in zip(turns, turns[1:]):
        (dives if ka == "top" else climbs).append(tb - ta)
    hd, ch = np.asarray(table["m_heading"], float), np.asarray(table["c_heading"], float)
    deep = (np.nan_to_num(z) > 3.0) & np.isfinite(ch) & np.isfinite(hd)
    err = np.degrees(np.array([wrap_pi(a - b) for a, b in zip(hd[deep], ch[deep])]))
    tf, lat, lon = fixes
    surf = None
    if len(under):
        after = np.where(tf > under[-1])[0]
        if len(after):
            surf = (float(tf[after[0]]), float(lat[after[0]]), float(lon[after[0]]))
    return {"turns": len(turns), "bottom_m": float(np.mean(bottoms)) if bottoms else math.nan,
            "top_m": float(np.mean(tops)) if tops else math.nan,
            "dive_s": float(np.mean(dives)) if dives else math.nan,
            "climb_s": float(np.mean(climbs)) if climbs else math.nan,
            "underwater_s": float(under[-1] - under[0]) if len(under) else 0.0,
            "dive_start_s": float(under[0] - t[0]) if len(under) else math.nan,
            "heading_err_deg": float(np.sqrt(np.mean(err ** 2))) if len(err) else math.nan,
            "heading_bias_deg": float(np.mean(err)) if len(err) else math.nan,
            "surfacing": surf}


def compare(real: dict, sim_rows: list[dict], start: Start) -> dict:
    """The real and simulated metrics, and the surfacing position error in m and as a fraction of the
    distance made good between the real start fix and the real surfacing fix."""
    sim = {k: np.array([r[k] for r in sim_rows], float) for k in ("m_present_time", "m_depth", "m_heading")}
    sim["c_heading"] = np.array([np.nan if r["c_heading"] is None else r["c_heading"] for r in sim_rows])
    fix = [(r["m_present_time"], ddmm_to_deg(r["m_gps_lat"]), ddmm_to_deg(r["m_gps_lon"])) for r in sim_rows
           if math.isfinite(r["m_gps_lat"])]
    sim_fixes = tuple(np.array(c, float) for c in zip(*fix)) if fix else (np.zeros(0),) * 3
    m_real, m_sim = metrics(real, real["fixes"]), metrics(sim, sim_fixes)
    out = {"real": m_real, "sim": m_sim}
    if m_real["surfacing"] and m_sim["surfacing"]:
        _, la, lo = m_real["surfacing"]
        _, sla, slo = m_sim["surfacing"]
        n, e = local_from_latlon(sla, slo, la, lo)
        made_good = math.hypot(*local_from_latlon(la, lo, start.lat, start.lon))
        out["surfacing_error_m"] = math.hypot(n, e)
        out["distance_made_good_m"] = made_good
        out["surfacing_error_fraction"] = math.hypot(n, e) / made_good if made_good > 0 else math.nan
    return out
