"""NetCDF ocean fields behind the Environment the engine samples.

The kernel samples its environment from depth-profile tables (density, temperature, pressure,
current north/east on a 5 m grid). An OceanField re-fills those tables from the fields at the
vehicle's position and time every `refresh_s` of sim time (Simulator.refresh_environment): the
vehicle moves ~0.5 m/s while CMEMS/HYCOM fields vary over kilometres and hours, so a table held for
300 s is within the interpolation error (measured in `make bench`). Bathymetry is converted once
into the kernel's seabed grid in the local map frame.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from pathlib import Path

import gsw
import numpy as np
from scipy.integrate import cumulative_trapezoid

from glider_sim.config import ConfigError, Section
from glider_sim.ocean.error import CurrentError, CurrentErrorModel, std_from_dives
from glider_sim.ocean.grid import ProfileGrid
from glider_sim.ocean.netcdf import (
    OceanFieldError,
    depth_axis,
    find_coord,
    find_variable,
    lat_axis,
    lon_axis,
    open_dataset,
    parse_time,
    salinity_kind,
    speed_factor,
    temperature_kind,
    temperature_offset,
    time_axis,
    wrap_lon,
)
from glider_sim.profile import PROF_CE, PROF_CN, PROF_PRES, PROF_RHO, PROF_TEMP

G = 9.81  # m/s^2, as glider_sim.engine.environment
DEFAULT_REFRESH_S = 300.0
DEFAULT_EXTENT_KM = 60.0
MAX_RANGE_M = 2.0e7  # farther than half the Earth's circumference from the origin: diverged
DEG_M = math.pi / 180.0 * 6371000.0  # m per degree of latitude on the environment's sphere
EASTWARD = (
    "eastward_sea_water_velocity",
    "sea_water_x_velocity",
    "eastward_sea_water_velocity_assuming_no_tide",
)
NORTHWARD = (
    "northward_sea_water_velocity",
    "sea_water_y_velocity",
    "northward_sea_water_velocity_assuming_no_tide",
)
TEMPERATURE = (
    "sea_water_potential_temperature",
    "sea_water_temperature",
    "sea_water_conservative_temperature",
)
SALINITY = ("sea_water_salinity", "sea_water_practical_salinity", "sea_water_absolute_salinity")
ELEVATION = (
    "height_above_mean_sea_level",
    "height_above_reference_ellipsoid",
    "sea_floor_depth_below_sea_level",
    "sea_floor_depth_below_geoid",
)


@dataclass(frozen=True)
class FileSpec:
    """One file of the `ocean:` block: its path, variable names (None: found from attributes) and
    coordinate names (None: found from CF attributes)."""

    path: str
    variables: tuple[str | None, ...]
    coords: tuple[tuple[str, str], ...] = ()

    def coord(self, kind: str) -> str | None:
        return dict(self.coords).get(kind)


@dataclass(frozen=True)
class Region:
    """The part of the files read: a box of half-width `extent_km` about the map origin."""

    lat0: float
    lon0: float
    extent_km: float

    def lat_bounds(self) -> tuple[float, float]:
        d = self.extent_km * 1e3 / DEG_M
        return self.lat0 - d, self.lat0 + d

    def lon_halfwidth(self) -> float:
        return self.extent_km * 1e3 / (DEG_M * math.cos(math.radians(self.lat0)))


def _subset_index(axis: np.ndarray, lo: float, hi: float) -> slice:
    """Index range of the axis points within [lo, hi], plus one neighbour each side."""
    inside = np.nonzero((axis >= lo) & (axis <= hi))[0]
    if len(inside) == 0:
        near = int(np.argmin(np.abs(axis - 0.5 * (lo + hi))))
        inside = np.array([near])
    return slice(max(int(inside[0]) - 1, 0), min(int(inside[-1]) + 2, len(axis)))


def _read_profiles(spec: FileSpec, region: Region, names: tuple[str, ...], factors) -> tuple:
    """(times, lat, lon, depth, values (nt, nlat, nlon, nvar, nz)) of the named variables in the region."""
    path = spec.path
    ds = open_dataset(path)
    try:
        cname = {k: find_coord(ds, k, path, spec.coord(k)) for k in ("time", "depth", "lat", "lon")}
        for kind in ("lat", "lon"):
            if not cname[kind]:
                raise OceanFieldError(path, names[0], f"no {kind} coordinate found (name it under coords:)")
        lat, lon = lat_axis(ds, path, cname["lat"]), lon_axis(ds, path, cname["lon"])
        lat_lo, lat_hi = region.lat_bounds()
        lon_c = wrap_lon(region.lon0, lon)
        if not (lat.min() <= region.lat0 <= lat.max() and lon.min() <= lon_c <= lon.max()):
            raise OceanFieldError(
                path,
                names[0],
                f"does not cover the map origin {region.lat0:.4f} N, "
                f"{region.lon0:.4f} E (file: {lat.min():.3f} to {lat.max():.3f} N, "
                f"{lon.min():.3f} to {lon.max():.3f} E)",
            )
        ilat = _subset_index(lat, lat_lo, lat_hi)
        ilon = _subset_index(lon, lon_c - region.lon_halfwidth(), lon_c + region.lon_halfwidth())
        first = ds[names[0]]
        times = time_axis(ds, path, cname["time"]) if cname["time"] and cname["time"] in first.dims else None
        has_depth = bool(cname["depth"]) and cname["depth"] in first.dims  # no depth: depth-uniform
        depth = depth_axis(ds, path, cname["depth"]) if has_depth else np.zeros(1)
        arrays = []
        for name, factor in zip(names, factors):
            var = ds[name]
            order = [cname[k] for k in ("time", "depth", "lat", "lon") if cname[k] and cname[k] in var.dims]
            extra = [d for d in var.dims if d not in order]
            if extra:
                raise OceanFieldError(
                    path,
                    name,
                    f"has dimensions {', '.join(map(str, extra))} besides time, depth, "
                    "latitude and longitude (name the coordinates under coords:)",
                )
            if cname["lat"] not in var.dims or cname["lon"] not in var.dims:
                raise OceanFieldError(
                    path, name, f"must have dimensions ({cname['lat']}, {cname['lon']}); has {var.dims}"
                )
            sub = var.transpose(*order).isel({cname["lat"]: ilat, cname["lon"]: ilon})
            a = np.asarray(sub.values, dtype=float)
            if (cname["depth"] in var.dims) != has_depth or (
                (cname["time"] in var.dims) != (times is not None)
            ):
                raise OceanFieldError(
                    path, name, f"has dimensions {var.dims}, unlike {names[0]} {first.dims}"
                )
            if not has_depth:
                a = a[..., None, :, :]
            if times is None:
                a = a[None]
            arrays.append(factor(var, name, a))
        values = np.stack(arrays, axis=-1)  # (nt, nz, nlat, nlon, nvar)
        values = np.moveaxis(values, 1, -1)  # (nt, nlat, nlon, nvar, nz)
        return times, lat[ilat], lon[ilon], depth, values
    finally:
        ds.close()


class CurrentField:
    """Eastward/northward current (m/s) from a CF file (CMEMS uo/vo, HYCOM water_u/water_v or u/v)."""

    def __init__(self, spec: FileSpec, region: Region):
        ds = open_dataset(spec.path)
        try:
            east = find_variable(
                ds,
                spec.path,
                spec.variables[0],
                EASTWARD,
                ("uo", "u", "water_u", "vozocrtx"),
                "eastward current",
            )
            north = find_variable(
                ds,
                spec.path,
                spec.variables[1],
                NORTHWARD,
                ("vo", "v", "water_v", "vomecrty"),
                "northward current",
            )
            for name in (east, north):
                speed_factor(ds[name], spec.path, name)
        finally:
            ds.close()

        def to_mps(var, name, a):
            return a * speed_factor(var, spec.path, name)

        times, lat, lon, depth, values = _read_profiles(spec, region, (east, north), (to_mps, to_mps))
        self.grid = ProfileGrid(spec.path, (east, north), times, lat, lon, depth, values)

    def sample(self, when, lat: float, lon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(depth levels, north, east) in m and m/s."""
        east, north = self.grid.sample(when, lat, lon)
        return self.grid.depth, north, east


class WaterField:
    """Temperature and salinity from a CF file (CMEMS thetao/so, HYCOM water_temp/salinity), turned
    into in-situ density and temperature with TEOS-10 (gsw; IOC, SCOR and IAPSO 2010)."""

    def __init__(self, spec: FileSpec, region: Region):
        ds = open_dataset(spec.path)
        try:
            tname = find_variable(
                ds,
                spec.path,
                spec.variables[0],
                TEMPERATURE,
                ("thetao", "water_temp", "temp", "votemper"),
                "temperature",
            )
            sname = find_variable(
                ds, spec.path, spec.variables[1], SALINITY, ("so", "salinity", "salt", "vosaline"), "salinity"
            )
            self.t_kind = temperature_kind(ds[tname], spec.path, tname)
            self.s_kind = salinity_kind(ds[sname], spec.path, sname)
            offset = temperature_offset(ds[tname], spec.path, tname)
        finally:
            ds.close()
        times, lat, lon, depth, values = _read_profiles(
            spec, region, (tname, sname), (lambda v, n, a: a + offset, lambda v, n, a: a)
        )
        self.grid = ProfileGrid(spec.path, (tname, sname), times, lat, lon, depth, values)

    def sample(self, when, lat: float, lon: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(depth levels, in-situ density kg/m^3, in-situ temperature °C): p = gsw.p_from_z(−z), SA from SP
        (gsw.SA_from_SP), CT from potential (CT_from_pt) or in-situ (CT_from_t) temperature, ρ = gsw.rho."""
        temp, sal = self.grid.sample(when, lat, lon)
        z = self.grid.depth
        p = gsw.p_from_z(-z, lat)
        sa = gsw.SA_from_SP(sal, p, lon, lat) if self.s_kind == "practical" else sal
        ct = {
            "potential": lambda: gsw.CT_from_pt(sa, temp),
            "in_situ": lambda: gsw.CT_from_t(sa, temp, p),
            "conservative": lambda: temp,
        }[self.t_kind]()
        return z, gsw.rho(sa, ct, p), gsw.t_from_CT(sa, ct, p)


def read_bathymetry(spec: FileSpec, region: Region, origin_lat: float, origin_lon: float):
    """GEBCO `elevation(lat, lon)` (m, positive up) as the kernel's seabed grid: (north axis, east axis,
    `depth[north][east]`) in the local map frame. Land (elevation > 0) is a seabed at 0 m."""
    path = spec.path
    ds = open_dataset(path)
    try:
        name = find_variable(
            ds,
            path,
            spec.variables[0],
            ELEVATION,
            ("elevation", "z", "depth", "topo", "bathymetry"),
            "bathymetry",
        )
        var = ds[name]
        lat_n, lon_n = (
            find_coord(ds, "lat", path, spec.coord("lat")),
            find_coord(ds, "lon", path, spec.coord("lon")),
        )
        if set(var.dims) != {lat_n, lon_n}:
            raise OceanFieldError(path, name, f"must have dimensions ({lat_n}, {lon_n}) only; has {var.dims}")
        units = str(var.attrs.get("units", "m")).strip().lower()
        if units not in ("m", "meter", "meters", "metre", "metres"):
            raise OceanFieldError(path, name, f"units '{var.attrs.get('units')}' are not metres")
        down = (
            var.attrs.get("standard_name", "").startswith("sea_floor_depth")
            or str(var.attrs.get("positive", "up")).lower() == "down"
        )
        lat, lon = lat_axis(ds, path, lat_n), lon_axis(ds, path, lon_n)
        lon_c = wrap_lon(origin_lon, lon)
        if not (lat.min() <= origin_lat <= lat.max() and lon.min() <= lon_c <= lon.max()):
            raise OceanFieldError(
                path, name, f"does not cover the map origin {origin_lat:.4f} N, {origin_lon:.4f} E"
            )
        ilat = _subset_index(lat, *region.lat_bounds())
        ilon = _subset_index(lon, lon_c - region.lon_halfwidth(), lon_c + region.lon_halfwidth())
        height = np.asarray(var.transpose(lat_n, lon_n).isel({lat_n: ilat, lon_n: ilon}).values, dtype=float)
    finally:
        ds.close()
    lat, lon = lat[ilat], lon[ilon]
    if not np.all(np.isfinite(height)):
        raise OceanFieldError(
            path,
            name,
            f"has {int(np.sum(~np.isfinite(height)))} NaN or fill values in the "
            "region read: bathymetry must be complete",
        )
    if lat[0] > lat[-1]:
        lat, height = lat[::-1], height[::-1]
    if lon[0] > lon[-1]:
        lon, height = lon[::-1], height[:, ::-1]
    depth = np.maximum(height if down else -height, 0.0)
    north = np.radians(lat - origin_lat) * 6371000.0
    dlon = (lon - lon_c + 180.0) % 360.0 - 180.0
    east = np.radians(dlon) * 6371000.0 * math.cos(math.radians(origin_lat))
    return north.tolist(), east.tolist(), depth.tolist()


@dataclass(frozen=True)
class OceanSpec:
    """The parsed `ocean:` block (hashable: the data it names is read once per process)."""

    currents: FileSpec | None
    water: FileSpec | None
    bathymetry: FileSpec | None
    region: Region
    start_time: np.datetime64 | None
    refresh_s: float
    error: CurrentErrorModel | None
    source: str = ""


@functools.lru_cache(maxsize=8)
def load_currents(spec: FileSpec, region: Region) -> CurrentField:
    return CurrentField(spec, region)


@functools.lru_cache(maxsize=8)
def load_water(spec: FileSpec, region: Region) -> WaterField:
    return WaterField(spec, region)


@dataclass
class OceanField:
    """What the Simulator re-samples: the kernel's current (and, with T/S, density, temperature and
    pressure) rows at the vehicle's position and time, plus an optional forecast error realisation."""

    spec: OceanSpec
    env: object  # the Environment (its map frame)
    currents: CurrentField | None = None
    water: WaterField | None = None
    error: CurrentError | None = None
    start_time: np.datetime64 = field(default_factory=lambda: np.datetime64("1970-01-01T00:00:00", "ns"))
    refreshes: int = 0

    @property
    def refresh_s(self) -> float:
        return self.spec.refresh_s

    def time_at(self, t_s: float) -> np.datetime64:
        return self.start_time + np.timedelta64(int(round(t_s * 1e9)), "ns")

    def fill_profile(
        self, prof: np.ndarray, static: np.ndarray, dz: float, north_m: float, east_m: float, t_s: float
    ) -> None:
        """Re-fill the kernel's depth-profile rows in place at (north, east) and sim time t_s."""
        self.refreshes += 1
        if not (abs(north_m) < MAX_RANGE_M and abs(east_m) < MAX_RANGE_M):
            raise FloatingPointError(
                f"simulation diverged at t = {t_s:.1f} s: position {north_m:.3g}, {east_m:.3g} m"
            )
        lat, lon = self.env.to_latlon(north_m, east_m)
        when = self.time_at(t_s)
        z = np.arange(prof.shape[1]) * dz
        if self.currents is not None:
            levels, north, east = self.currents.sample(when, lat, lon)
            prof[PROF_CN] = np.interp(z, levels, north)
            prof[PROF_CE] = np.interp(z, levels, east)
        else:
            prof[PROF_CN] = static[PROF_CN]
            prof[PROF_CE] = static[PROF_CE]
        if self.error is not None:
            dn, de = self.error.at(north_m, east_m, t_s)
            prof[PROF_CN] += dn
            prof[PROF_CE] += de
        if self.water is not None:
            levels, rho, temp = self.water.sample(when, lat, lon)
            prof[PROF_RHO] = np.interp(z, levels, rho)
            prof[PROF_TEMP] = np.interp(z, levels, temp)
            prof[PROF_PRES] = cumulative_trapezoid(prof[PROF_RHO] * G, z, initial=0.0)

    def check_window(self, hours: float) -> None:
        """Refuse a run whose time window [start, start + hours] is not inside every time-varying file."""
        for part in (self.currents, self.water):
            if part is not None and part.grid.t_ref is not None:
                part.grid.check_time(self.start_time)
                part.grid.check_time(self.time_at(hours * 3600.0))

    def with_error(self, error: CurrentError | None, env=None) -> "OceanField":
        """A copy for one ensemble member (same data, its own error realisation and environment)."""
        return OceanField(
            self.spec, env if env is not None else self.env, self.currents, self.water, error, self.start_time
        )


# ---- the `ocean:` block -------------------------------------------------------------------------
def _file_spec(sec: Section, key: str, variables: tuple[str, ...]) -> FileSpec | None:
    if not sec.has(key):
        return None
    s = sec.section(key)
    s.unknown_keys({"file", "coords", *variables})
    path = Path(s.string("file")).expanduser()
    if not path.is_absolute():
        path = Path(sec.source).resolve().parent / path
    if not path.is_file():
        raise s.error("file", f"{path} does not exist")
    coords = s.section("coords", required=False)
    coords.unknown_keys({"time", "depth", "lat", "lon"})
    return FileSpec(
        str(path.resolve()),
        tuple(s.string(v) if s.has(v) else None for v in variables),
        tuple(sorted((k, coords.string(k)) for k in coords.data)),
    )


def _error_model(sec: Section) -> CurrentErrorModel | None:
    if not sec.has("current_error"):
        return None
    s = sec.section("current_error")
    s.unknown_keys(
        {
            "std_mps",
            "std_north_mps",
            "std_east_mps",
            "from_dives",
            "last_dives",
            "length_km",
            "time_h",
            "modes",
        }
    )
    if s.has("std_mps"):
        std_n = std_e = s.number("std_mps", min=0.0)
    elif s.has("std_north_mps") or s.has("std_east_mps"):
        std_n, std_e = s.number("std_north_mps", min=0.0), s.number("std_east_mps", min=0.0)
    elif s.has("from_dives"):
        path = Path(s.string("from_dives")).expanduser()
        if not path.is_absolute():
            path = Path(sec.source).resolve().parent / path
        std_n, std_e = std_from_dives(path, int(s.number("last_dives", 10, min=3)))
    else:
        raise s.error(
            "std_mps",
            "is missing: give std_mps, std_north_mps/std_east_mps, or from_dives (a CSV of "
            "the last dives' depth-averaged currents)",
        )
    return CurrentErrorModel(
        std_n,
        std_e,
        s.number("length_km", 25.0, positive=True) * 1e3,
        s.number("time_h", 12.0, positive=True) * 3600.0,
        int(s.number("modes", 64, min=8)),
    )


def parse_ocean(sec: Section, origin_lat: float, origin_lon: float) -> OceanSpec:
    """Validate an `ocean:` block (see config/ocean/izu_sample.yaml)."""
    sec.unknown_keys(
        {"start_time", "refresh_s", "extent_km", "currents", "water", "bathymetry", "current_error"}
    )
    start = (
        parse_time(sec.data["start_time"], sec.source, sec.field_name("start_time"))
        if sec.has("start_time")
        else None
    )
    return OceanSpec(
        currents=_file_spec(sec, "currents", ("eastward", "northward")),
        water=_file_spec(sec, "water", ("temperature", "salinity")),
        bathymetry=_file_spec(sec, "bathymetry", ("variable",)),
        region=Region(origin_lat, origin_lon, sec.number("extent_km", DEFAULT_EXTENT_KM, positive=True)),
        start_time=start,
        refresh_s=sec.number("refresh_s", DEFAULT_REFRESH_S, positive=True),
        error=_error_model(sec),
        source=sec.source,
    )


def attach_ocean(env, sec: Section) -> None:
    """Read the files an `ocean:` block names into `env`: bathymetry replaces its seabed; currents and
    T/S become env.field, which the Simulator re-samples along the track."""
    spec = parse_ocean(sec, env.origin_lat_deg, env.origin_lon_deg)
    attach_spec(env, spec)


def attach_spec(env, spec: OceanSpec) -> None:
    currents = load_currents(spec.currents, spec.region) if spec.currents else None
    water = load_water(spec.water, spec.region) if spec.water else None
    start = spec.start_time
    if start is None:
        first = next(
            (p.grid.times for p in (currents, water) if p is not None and p.grid.t_ref is not None), None
        )
        start = first[0] if first is not None else np.datetime64("1970-01-01T00:00:00", "ns")
    env.field = OceanField(spec, env, currents, water, None, start)
    if spec.bathymetry is not None:
        env.set_seabed_grid(
            *read_bathymetry(spec.bathymetry, spec.region, env.origin_lat_deg, env.origin_lon_deg)
        )
    if water is not None:  # the 1-D water column (pressure sensor, tables) at the origin
        z, rho, temp = water.sample(start, env.origin_lat_deg, env.origin_lon_deg)
        env.set_water_column(z, rho, temp)


def with_start_time(spec: OceanSpec, start: np.datetime64) -> OceanSpec:
    import dataclasses

    return dataclasses.replace(spec, start_time=start)


__all__ = [
    "OceanField",
    "OceanSpec",
    "OceanFieldError",
    "ConfigError",
    "attach_ocean",
    "parse_ocean",
    "attach_spec",
    "with_start_time",
]
