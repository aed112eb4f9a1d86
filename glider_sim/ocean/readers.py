"""The NetCDF readers behind an `ocean:` block: CMEMS/HYCOM currents and T/S as profile grids in a
region about the map origin, GEBCO bathymetry as the kernel's seabed grid."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import gsw
import numpy as np

from glider_sim.ocean.grid import ProfileGrid
from glider_sim.ocean.netcdf import (
    OceanFieldError,
    depth_axis,
    find_coord,
    find_variable,
    lat_axis,
    lon_axis,
    open_dataset,
    salinity_kind,
    speed_factor,
    temperature_kind,
    temperature_offset,
    time_axis,
    wrap_lon,
)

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


@functools.lru_cache(maxsize=8)
def load_currents(spec: FileSpec, region: Region) -> CurrentField:
    return CurrentField(spec, region)


@functools.lru_cache(maxsize=8)
def load_water(spec: FileSpec, region: Region) -> WaterField:
    return WaterField(spec, region)


