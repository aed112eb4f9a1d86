"""`glider-sim forecast --slocum MI`: the Slocum mission flown as an ensemble on Dask; where the glider
will be in the next hours, as a bounding box of every member's track and a 95 % ellipse per surfacing,
written as GeoJSON (RFC 7946).

The start is the glider's last surfacing in a dbd file (`--from-dbd`: its last fix and time, its last
m_water_vx/vy as the current, as glidersim forecasts, its water depth and CTD density, the waypoint it
steers to and its surfacing timer), or an explicit fix, time and current. The members differ by the
current, drawn about the start current with `--current-std` per component (the glider's own estimate
stays the start current: it knows no better), and by the flight parameters when the vehicle carries a
posterior (glider_sim.forecast.posterior).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from glider_control.slocum.reader import ddmm_to_deg, read_mission
from glider_control.slocum.run import SlocumRun, Start, epoch_seconds
from glider_sim.engine.frames import latlon_from_local, local_from_latlon
from glider_sim.engine.vehicle import config_path, load_vehicle, parse_vehicle
from glider_sim.forecast.ensemble import dask_client
from glider_sim.forecast.posterior import draw_vehicle_raw, read_posterior
from glider_sim.forecast.stats import ellipse, outline
from glider_sim.gap.slocum_replay import UNDERWATER_M, density_table, last_trigger, real_table

TRACK_EVERY_S = 60.0           # track points kept per member
DEFAULT_CURRENT_STD = 0.1      # [estimate] m/s per component: the spread of the depth-averaged current


@dataclass
class Spec:
    mission: str
    vehicle: str
    start: Start
    hours: float
    current_std: float = DEFAULT_CURRENT_STD
    seed: int = 0


def start_from_dbd(mission_path: str, pattern: str) -> Start:
    """The start at the glider's last surfacing in the files `pattern`: the first fix after its last time
    underwater, its last m_water_vx/vy, the median water depth, the CTD density, the waypoint it steers
    to (c_wpt_lat/lon, else the nearest to the last m_dist_to_wpt) and its last surfacing trigger."""
    real = real_table(pattern)
    t, z = real["m_present_time"], np.nan_to_num(real["m_depth"])
    tf, lat, lon = real["fixes"]
    under = t[z > UNDERWATER_M]
    after = np.where(tf > under[-1])[0] if len(under) else np.arange(len(tf))
    if not len(after):
        raise ValueError(f"{pattern}: no GPS fix after the last dive")
    k = after[0]
    _, vx = real["raw_m_water_vx"]
    _, vy = real["raw_m_water_vy"]
    current = (float(vx[-1]), float(vy[-1])) if len(vx) else (0.0, 0.0)
    ta, alt = real["raw_m_altitude"]
    ok = (alt > 0.5) & (alt < 30.0)
    water = float(np.median(alt[ok] + np.interp(ta[ok], t, real["m_depth"]))) if ok.any() else None
    mission = read_mission(mission_path)
    goto = next((b for b in mission.behaviors if b.name == "goto_list"), None)
    wpt = None
    if goto is not None:
        _, wlat = real["raw_c_wpt_lat"]
        _, d = real["raw_m_dist_to_wpt"]
        if len(wlat):
            wpt = int(np.argmin([abs(w[0] - wlat[-1]) for w in goto.waypoints]))
        elif len(d):
            dist = [math.hypot(*local_from_latlon(w[0], w[1], lat[k], lon[k])) for w in goto.waypoints]
            wpt = int(np.argmin([abs(x - d[-1]) for x in dist]))
    return Start(t0=float(tf[k]), lat=float(lat[k]), lon=float(lon[k]), current=current, water_v=current,
                 water_depth_m=water, initial_wpt=wpt, cycle_start=last_trigger(real["files"][0]),
                 avg_speed=float(real["raw_m_avg_speed"][1][-1]) if len(real["raw_m_avg_speed"][1]) else 0.25,
                 density=density_table(real["ctd"], float(lat[k]), float(lon[k])))


def run_member(spec: Spec, member: int) -> dict:
    """One member: the mission flown for spec.hours; its track every TRACK_EVERY_S and its surfacings
    (the first fix after each time it came up from more than UNDERWATER_M)."""
    rng = np.random.default_rng([spec.seed, member])
    vehicle = load_vehicle(spec.vehicle)
    posterior = read_posterior(spec.vehicle)
    if posterior:
        raw, _ = draw_vehicle_raw(vehicle.raw, posterior, rng)
        vehicle = parse_vehicle(raw, spec.vehicle)
    cur = spec.start.current
    sea = (cur[0] + rng.normal(0.0, spec.current_std), cur[1] + rng.normal(0.0, spec.current_std)) \
        if member > 0 else cur                                 # member 0: the start current itself
    start = replace(spec.start, current=sea)
    run = SlocumRun(read_mission(spec.mission), vehicle, start).run(spec.hours)
    track, surfacings, next_t, was_under = [], [], -math.inf, False
    for r in run.rows:
        t = r["m_present_time"]
        if t >= next_t:
            track.append((t, ddmm_to_deg(r["x_true_lat"]), ddmm_to_deg(r["x_true_lon"])))
            next_t = t + TRACK_EVERY_S
        was_under |= r["m_depth"] > UNDERWATER_M
        if was_under and math.isfinite(r["m_gps_lat"]):
            surfacings.append((t, ddmm_to_deg(r["m_gps_lat"]), ddmm_to_deg(r["m_gps_lon"])))
            was_under = False
    return {"member": member, "current": sea, "track": track, "surfacings": surfacings}


def run_ensemble(spec: Spec, members: int, scheduler: str | None = None, workers: int | None = None):
    with dask_client(scheduler, workers) as client:
        futures = client.map(run_member, [spec] * members, range(members), pure=False)
        return client.gather(futures)


def summarise(spec: Spec, results: list[dict]) -> dict:
    """The bounding box of every track point and, per surfacing number, the members' fixes and their 95 %
    ellipse (glider_sim.forecast.stats) as a polygon."""
    s = spec.start
    pts = np.array([(la, lo) for r in results for _, la, lo in r["track"]])
    box = [float(pts[:, 1].min()), float(pts[:, 0].min()), float(pts[:, 1].max()), float(pts[:, 0].max())]
    surf = []
    for k in range(max(len(r["surfacings"]) for r in results)):
        fixes = [r["surfacings"][k] for r in results if len(r["surfacings"]) > k]
        ne = np.array([local_from_latlon(la, lo, s.lat, s.lon) for _, la, lo in fixes])
        ell = ellipse(ne) if len(ne) >= 4 else None
        ring = None
        if ell is not None:
            ring = [[round(lo, 6), round(la, 6)] for la, lo in
                    (latlon_from_local(n, e, s.lat, s.lon) for n, e in outline(ell))]
            ring[-1] = ring[0]
        surf.append({"number": k + 1, "members": len(fixes), "fixes": fixes, "ellipse": ring,
                     "mean_time": float(np.mean([f[0] for f in fixes]))})
    return {"bbox": box, "surfacings": surf}


def geojson(spec: Spec, summary: dict) -> dict:
    w, s_, e, n = summary["bbox"]
    hours = spec.hours
    feats = [{"type": "Feature", "properties": {"kind": "bounding_box", "hours": hours},
              "geometry": {"type": "Polygon",
                           "coordinates": [[[w, s_], [e, s_], [e, n], [w, n], [w, s_]]]}},
             {"type": "Feature", "properties": {"kind": "start", "time": spec.start.t0},
              "geometry": {"type": "Point", "coordinates": [spec.start.lon, spec.start.lat]}}]
    for su in summary["surfacings"]:
        if su["ellipse"]:
            props = {"kind": "ellipse_95", "surfacing": su["number"], "members": su["members"],
                     "time": su["mean_time"]}
            feats.append({"type": "Feature", "properties": props,
                          "geometry": {"type": "Polygon", "coordinates": [su["ellipse"]]}})
        points = [[lo, la] for _, la, lo in su["fixes"]]
        feats.append({"type": "Feature", "properties": {"kind": "member_fixes", "surfacing": su["number"]},
                      "geometry": {"type": "MultiPoint", "coordinates": points}})
    return {"type": "FeatureCollection", "bbox": summary["bbox"], "features": feats}


def run(args) -> int:
    """The CLI: start, ensemble, GeoJSON and summary in --out."""
    vehicle = args.vehicle or str(config_path("vehicles/slocum_g2_shallow.yaml"))
    if args.from_dbd:
        start = start_from_dbd(args.slocum, args.from_dbd)
    else:
        if args.start_lat is None or args.start_lon is None or args.start_time is None:
            print("error: forecast --slocum needs --from-dbd, or --start-lat, --start-lon and --start-time")
            return 2
        cur = tuple(args.current or (0.0, 0.0))
        start = Start(t0=epoch_seconds(args.start_time), lat=args.start_lat, lon=args.start_lon, current=cur,
                      water_v=cur, water_depth_m=args.water_depth)
    spec = Spec(str(Path(args.slocum).resolve()), str(Path(vehicle).resolve()), start, args.hours,
                DEFAULT_CURRENT_STD if args.current_std is None else args.current_std, args.seed)
    t0 = time.perf_counter()
    results = run_ensemble(spec, args.members, args.scheduler, args.workers)
    wall = time.perf_counter() - t0
    summary = summarise(spec, results)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "slocum_forecast.geojson").write_text(json.dumps(geojson(spec, summary)))
    info = {"members": args.members, "hours": args.hours, "wall_s": wall, "current_std_mps": spec.current_std,
            "start": {"t0": start.t0, "lat": start.lat, "lon": start.lon, "current": start.current,
                      "initial_wpt": start.initial_wpt, "cycle_start": start.cycle_start},
            "bbox": summary["bbox"],
            "surfacings": [{k: v for k, v in s.items() if k != "fixes"} for s in summary["surfacings"]]}
    (out / "slocum_forecast.json").write_text(json.dumps(info, indent=1))
    print(f"{args.members} members x {args.hours:g} h in {wall:.1f} s; bounding box (W S E N) "
          f"{', '.join(f'{v:.4f}' for v in summary['bbox'])}; {len(summary['surfacings'])} surfacings")
    print(f"geojson: {out / 'slocum_forecast.geojson'}")
    return 0
