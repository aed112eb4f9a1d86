"""Load measured data (measured-data CSV, the project's MCAP bags, Slocum .dbd/.ebd) and align it.

Everything becomes one `Measured`: the continuous channels resampled on a uniform time grid, and the
GPS fixes kept as they are (sparse fixes are never interpolated).
"""
from __future__ import annotations

import glob
import math
from dataclasses import dataclass, field
from pathlib import Path

import gsw
import numpy as np
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from glider_msgs_py.bag.definitions import message_definition
from glider_msgs_py.bag.reader import read_bag
from glider_sim.config import ConfigError
from glider_sim.engine.actuators import ACTUATOR_COLUMNS
from glider_sim.engine.frames import euler_from_quaternion, local_from_latlon, wrap_360
from glider_sim.gap.measured import COLUMNS, read_table

CONTINUOUS = tuple(c for c in COLUMNS if c not in ("time_s", "lat_deg", "lon_deg"))
MAX_GAP_S = 120.0            # gaps longer than this stay NaN after alignment


@dataclass
class Measured:
    t: np.ndarray                                   # uniform grid, s
    cols: dict[str, np.ndarray]                     # column -> values on the grid (NaN = not measured)
    fix_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    fix_north: np.ndarray = field(default_factory=lambda: np.zeros(0))   # m, local frame about the first fix
    fix_east: np.ndarray = field(default_factory=lambda: np.zeros(0))
    meta: dict = field(default_factory=dict)
    source: str = ""
    logged: dict = field(default_factory=dict)      # the logger's own estimates: name -> (t, values)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 1.0

    def has(self, name: str) -> bool:
        v = self.cols.get(name)
        return v is not None and bool(np.any(np.isfinite(v)))

    def col(self, name: str) -> np.ndarray:
        return self.cols.get(name, np.full(len(self.t), np.nan))

    def window(self, i0: int, i1: int) -> "Measured":
        """Rows i0..i1-1 (GPS fixes inside that time span)."""
        t0, t1 = self.t[i0], self.t[i1 - 1]
        keep = (self.fix_t >= t0) & (self.fix_t <= t1)
        return Measured(self.t[i0:i1], {k: v[i0:i1] for k, v in self.cols.items()}, self.fix_t[keep],
                        self.fix_north[keep], self.fix_east[keep], dict(self.meta), self.source,
                        {k: (t[(t >= t0) & (t <= t1)], v[(t >= t0) & (t <= t1)])
                         for k, (t, v) in self.logged.items()})


def _interp(t_grid: np.ndarray, t: np.ndarray, v: np.ndarray, angle: bool = False) -> np.ndarray:
    """Linear interpolation over finite samples; grid points further than MAX_GAP_S from data stay NaN."""
    ok = np.isfinite(t) & np.isfinite(v)
    out = np.full(len(t_grid), np.nan)
    if ok.sum() < 2:
        return out
    ts, vs = t[ok], v[ok]
    if angle:
        vs = np.degrees(np.unwrap(np.radians(vs)))
    out = np.interp(t_grid, ts, vs)
    j = np.clip(np.searchsorted(ts, t_grid), 1, len(ts) - 1)
    gap = np.minimum(np.abs(t_grid - ts[j - 1]), np.abs(ts[j] - t_grid))
    span = ts[j] - ts[j - 1]
    out[(span > MAX_GAP_S) & (gap > 0.5 * MAX_GAP_S)] = np.nan
    out[(t_grid < ts[0]) | (t_grid > ts[-1])] = np.nan
    if angle:
        out = wrap_360(out)
    return out


def align(streams: dict[str, tuple[np.ndarray, np.ndarray]], fixes: tuple[np.ndarray, np.ndarray, np.ndarray],
          meta: dict, source: str, dt: float | None = None) -> Measured:
    """Resample every (t, value) stream on one uniform grid (median sample interval, 1-10 s)."""
    times = np.concatenate([s[0][np.isfinite(s[1])] for s in streams.values() if len(s[0])] or [np.zeros(0)])
    if len(times) < 2:
        raise ConfigError(source, "time_s", "fewer than two time stamps with data")
    t0, t1 = float(np.min(times)), float(np.max(times))
    if dt is None:
        ref = streams.get("depth_m") or streams.get("pitch_deg") or next(iter(streams.values()))
        d = np.diff(np.unique(ref[0][np.isfinite(ref[1])]))
        dt = float(np.clip(np.median(d) if len(d) else 10.0, 1.0, 10.0))
    grid = t0 + np.arange(int(math.floor((t1 - t0) / dt + 1e-6)) + 1) * dt
    cols = {name: _interp(grid, t, v, angle=(name == "heading_deg")) for name, (t, v) in streams.items()}
    if "depth_m" not in cols and "pressure_dbar" in cols:
        cols["depth_m"] = cols["pressure_dbar"] * 1e4 / (1025.0 * 9.81)     # hydrostatic, p = ρ g z
    ft, lat, lon = (np.asarray(a, float) for a in fixes)
    ok = np.isfinite(ft) & np.isfinite(lat) & np.isfinite(lon)
    ft, lat, lon = ft[ok], lat[ok], lon[ok]
    north = east = np.zeros(0)
    if len(ft):
        lat0, lon0 = lat[0], lon[0]
        north, east = local_from_latlon(lat, lon, lat0, lon0)
        meta = dict(meta, fix_origin_lat_deg=float(lat0), fix_origin_lon_deg=float(lon0))
    return Measured(grid, cols, ft, north, east, meta, source)


# ---- CSV -------------------------------------------------------------------------------------

def load_csv(path: str | Path) -> Measured:
    """A measured-data table (glider_sim.gap.measured); any subset of columns, NaN = not measured."""
    data, meta = read_table(path)
    unknown = [c for c in data if c not in COLUMNS]
    if unknown:
        raise ConfigError(path, unknown[0], f"unknown column (known: {', '.join(COLUMNS)})")
    if "depth_m" not in data and "pressure_dbar" not in data:
        raise ConfigError(path, "depth_m", "needs depth_m or pressure_dbar")
    t = np.asarray(data["time_s"], float)
    streams = {c: (t, np.asarray(data[c], float)) for c in CONTINUOUS if c in data}
    fixes = (t, np.asarray(data.get("lat_deg", [math.nan] * len(t)), float),
             np.asarray(data.get("lon_deg", [math.nan] * len(t)), float))
    return align(streams, fixes, meta, str(path))


# ---- bags (no rclpy: mcap-ros2-support decoding) ---------------------------------------------

def _bag_messages(path: Path):
    """(topic, log_time_s, decoded message) of a bag, read by glider_msgs_py.bag.reader.read_bag (a recording
    cut short keeps its complete chunks) and decoded without rclpy by mcap_ros2's decoder from the
    installed message definitions."""
    factory, decoders = DecoderFactory(), {}
    for topic, type_name, log_time_ns, data in read_bag(path):
        if type_name not in decoders:
            schema = Schema(id=len(decoders) + 1, name=type_name, encoding="ros2msg",
                            data=message_definition(type_name).encode())
            decoders[type_name] = factory.decoder_for("cdr", schema)
        yield topic, log_time_ns * 1e-9, decoders[type_name](data)


def load_bag(path: str | Path) -> Measured:
    """A bag following the topic contract: depth, IMU attitude, actuators (JointState), GPS fixes."""
    path = Path(path)
    s: dict[str, tuple[list, list]] = {}

    def add(name, t, v):
        s.setdefault(name, ([], []))
        s[name][0].append(t)
        s[name][1].append(v)
    fixes = ([], [], [])
    for topic, t, msg in _bag_messages(path):
        if topic == "/glider/depth":
            add("depth_m", t, msg.data)
        elif topic == "/glider/imu":
            q = msg.orientation
            for name, angle in zip(("roll_deg", "pitch_deg", "heading_deg"),
                                   euler_from_quaternion(q.x, q.y, q.z, q.w)):
                add(name, t, math.degrees(angle))
        elif topic == "/glider/actuators":
            for name, pos in zip(msg.name, msg.position):
                if name in ACTUATOR_COLUMNS.values():   # reported positions: joints are named as the columns
                    add(name, t, pos)
        elif topic == "/glider/gps/fix":
            fixes[0].append(t)
            fixes[1].append(msg.latitude)
            fixes[2].append(msg.longitude)
        elif topic == "/glider/altimeter":
            add("altitude_m", t, msg.range if math.isfinite(msg.range) else math.nan)
    if "depth_m" not in s:
        raise ConfigError(path, "/glider/depth", "no depth messages in the bag")
    streams = {k: (np.array(v[0]), np.array(v[1], float)) for k, v in s.items()}
    return align(streams, fixes, {"source": "bag"}, str(path))


# ---- Slocum dbd/ebd ---------------------------------------------------------------------------

DEG = 180.0 / math.pi
# column -> (channel, scale, offset): column = scale·(channel − offset); a vehicle's `logging:` block replaces
# entries (e.g. the G2's battery neutral in inches). m_fin is the rudder (rad, + turns to starboard).
SLOCUM_LOGGING = {"depth_m": ("m_depth", 1.0, 0.0), "pitch_deg": ("m_pitch", DEG, 0.0),
                  "roll_deg": ("m_roll", DEG, 0.0), "heading_deg": ("m_heading", DEG, 0.0),
                  "rudder_deg": ("m_fin", DEG, 0.0), "battery_mm": ("m_battpos", 25.4, 0.0),
                  "altitude_m": ("m_altitude", 1.0, 0.0)}
SLOCUM_PUMP = ("m_de_oil_vol", "m_ballast_pumped")       # deep and shallow buoyancy engines, cc
SLOCUM_CURRENT = ("m_water_vx", "m_water_vy", "m_initial_water_vx", "m_initial_water_vy",
                  "m_final_water_vx", "m_final_water_vy")  # the glider's own depth-averaged current, m/s


def _cache_ids(files: list[str]) -> set[str]:
    """The sensor-list cache ids (header `sensor_list_crc`) that the factored files among `files` need."""
    import dbdreader
    ids = set()
    for fn in files:
        header = dbdreader.DBDHeader()
        try:
            with open(fn, "rb") as fp:
                if header.read_header(fp) != 0:
                    continue                    # not a plain dbd file: dbdreader reports it below
        except (OSError, KeyError, ValueError):
            continue
        if header.factored == 1:
            ids.add(header.info["sensor_list_crc"].lower())
    return ids


def find_cache_dir(files: list[str], cache_dir: str | Path | None = None) -> str:
    """The folder of the sensor-list cache (.cac) files for `files`: `cache_dir` if given, else the first
    of cac/ beside the files, the files' own folder, ../cac and dbdreader's default folder that holds every
    id the files' headers name (dbdreader itself looks in exactly one folder)."""
    import dbdreader
    ids = _cache_ids(files)
    folder = Path(files[0]).resolve().parent
    if cache_dir is not None:
        candidates = [Path(cache_dir)]
    else:
        default = dbdreader.DBDCache.CACHEDIR or str(Path.home() / ".local" / "share" / "dbdreader")
        candidates = [folder / "cac", folder, folder.parent / "cac", Path(default)]
    for c in candidates:
        if c.is_dir() and all((c / f"{i}.cac").exists() for i in ids):
            return str(c)
    where = ", ".join(str(c) for c in candidates)
    raise ConfigError(files[0], "cache files",
                      f"sensor-list cache {', '.join(sorted(i + '.cac' for i in ids))} not found in {where}"
                      + ("" if cache_dir is None else " (--cache-dir)"))


def load_slocum(pattern: str, cache_dir: str | Path | None = None, logging: dict | None = None) -> Measured:
    """Slocum flight (.dbd) and science (.ebd) files via dbdreader, the channels mapped onto columns by
    SLOCUM_LOGGING and the vehicle's `logging:` block (m_battpos inches -> mm about the battery's neutral,
    m_fin rad -> rudder_deg), buoyancy from m_de_oil_vol or m_ballast_pumped (cc), in-situ density from the
    CTD with TEOS-10 (gsw: SA_from_SP, CT_from_t, rho), and the glider's own current estimates."""
    import dbdreader
    files = sorted(glob.glob(pattern))
    if not files:
        raise ConfigError(pattern, "<file>", "no Slocum .dbd/.ebd files match")
    cache = find_cache_dir(files, cache_dir)
    try:
        dbd = dbdreader.MultiDBD(filenames=files, cacheDir=cache)
    except Exception as exc:
        raise ConfigError(pattern, "<file>", f"dbdreader cannot read: {exc}") from None
    have = set(dbd.parameterNames.get("eng", [])) | set(dbd.parameterNames.get("sci", []))
    mapping = dict(SLOCUM_LOGGING, **(logging or {}))
    pump = mapping.pop("pump_cc", None)
    pumps = [pump] if pump else [(n, 1.0, 0.0) for n in SLOCUM_PUMP]
    # every channel in one read: dbdreader passes over each file once per call, not once per channel
    wanted = [n for n in dict.fromkeys([c[0] for c in mapping.values()] + [c[0] for c in pumps]
                                        + list(SLOCUM_CURRENT)) if n in have]
    got = dbd.get(*wanted) if wanted else []
    got = dict(zip(wanted, [got] if len(wanted) == 1 else got))     # one name: get returns (t, v) alone
    streams = {}
    for col, (name, scale, offset) in mapping.items():
        if name in have:
            t, v = got[name]
            v = scale * (np.asarray(v, float) - offset)
            streams[col] = (np.asarray(t, float), wrap_360(v) if col == "heading_deg" else v)
    for name, scale, offset in pumps:
        if name in have:
            t, v = got[name]
            if np.any(np.isfinite(v)) and len(v) > 1:
                streams["pump_cc"] = (np.asarray(t, float), scale * (np.asarray(v, float) - offset))
                break
    if "depth_m" not in streams:
        raise ConfigError(pattern, mapping["depth_m"][0], "not in the files")
    fixes = (np.zeros(0), np.zeros(0), np.zeros(0))
    if {"m_gps_lat", "m_gps_lon"} <= have:
        t, lat, lon = dbd.get_sync("m_gps_lat", "m_gps_lon")
        fixes = (t, _slocum_deg(lat), _slocum_deg(lon))
    lat0 = float(np.nanmedian(fixes[1])) if len(fixes[1]) else 45.0
    if {"sci_water_temp", "sci_water_cond", "sci_water_pressure"} <= have:
        t, temp, cond, pres = dbd.get_sync("sci_water_temp", "sci_water_cond", "sci_water_pressure")
        ok = (cond > 0.1) & (pres > 0.05)
        t, temp, cond, p_dbar = t[ok], temp[ok], cond[ok], pres[ok] * 10.0     # bar -> dbar
        sp = gsw.SP_from_C(cond * 10.0, temp, p_dbar)                           # S/m -> mS/cm
        sa = gsw.SA_from_SP(sp, p_dbar, 0.0, lat0)
        ct = gsw.CT_from_t(sa, temp, p_dbar)
        streams["temperature_c"] = (t, temp)
        streams["salinity_psu"] = (t, sp)
        streams["density_kgm3"] = (t, gsw.rho(sa, ct, p_dbar))
    meta = {"source": "slocum", "files": ", ".join(Path(f).name for f in files), "cache_dir": cache}
    m = align(streams, fixes, meta, pattern)
    m.logged = {n: tuple(np.asarray(a, float) for a in got[n]) for n in SLOCUM_CURRENT if n in have}
    dbd.close()
    return m


def _slocum_deg(v: np.ndarray) -> np.ndarray:
    """dbdreader already converts NMEA DDMM.mmmm to decimal degrees; 'no fix' markers -> NaN."""
    v = np.asarray(v, float)
    return np.where(np.abs(v) > 180.0, np.nan, v)


def load_measured(path: str | Path, vehicle=None, cache_dir: str | Path | None = None) -> Measured:
    """Dispatch on what PATH is: a bag directory or .mcap, a CSV, or Slocum .dbd/.ebd (file or glob; the
    vehicle's `logging:` block maps the channels, `cache_dir` holds the .cac files, see find_cache_dir)."""
    p = Path(path)
    s = str(path)
    if s.endswith((".dbd", ".ebd", ".sbd", ".tbd", "bd")) or any(ch in s for ch in "*?["):
        if s.endswith((".dbd", ".ebd")) and p.exists():
            s = str(p.with_suffix("")) + ".[de]bd"
        return load_slocum(s, cache_dir, vehicle.logging if vehicle is not None else None)
    if p.is_dir() or s.endswith(".mcap"):
        return load_bag(p)
    if not p.exists():
        raise ConfigError(path, "<file>", "no such file")
    return load_csv(p)
