"""Writes the shipped sample fields (izu_cmems_sample.nc, izu_gebco_sample.nc): real file layouts,
synthetic values. Run from the repository root: `.venv/bin/python config/ocean/make_izu_sample.py`.

Layouts:
- izu_cmems_sample.nc follows CMEMS GLOBAL_ANALYSISFORECAST_PHY_001_024 (the Mercator 1/12° global
  analysis and forecast): variables uo, vo (m s-1), thetao (degrees_C, potential temperature) and
  so (1e-3, practical salinity) on (time, depth, latitude, longitude), the CF attributes of those
  files, the 1/12° grid, the 6-hourly instantaneous time step and the first 46 of the 50 NEMO depth
  levels (0.494 m to 3992 m). Cells below the local seabed are NaN, as in the product.
- izu_gebco_sample.nc follows the GEBCO_2023 Grid: elevation(lat, lon) int16 in m, positive up, on
  15 arc-second cell centres.
The values are made up (the machine that wrote them has no access to the real products): a
Kuroshio-like eastward current of 0.25 m/s at the surface, decaying to 40 % of that at depth, with a
drifting anticyclonic eddy to the south-west, and a 2990 m plateau under the default watch circle
(34.0 N, 139.5 E), shoaling toward a ridge in the north-west and deepening to the south-east.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

HERE = Path(__file__).resolve().parent
NEMO_LEVELS = [
    0.494025,
    1.541375,
    2.645669,
    3.819495,
    5.078224,
    6.440614,
    7.92956,
    9.572997,
    11.405,
    13.46714,
    15.81007,
    18.49556,
    21.59882,
    25.21141,
    29.44473,
    34.43415,
    40.34405,
    47.37369,
    55.76429,
    65.80727,
    77.85385,
    92.32607,
    109.7293,
    130.666,
    155.8507,
    186.1256,
    222.4752,
    266.0403,
    318.1274,
    380.213,
    453.9377,
    541.0889,
    643.5668,
    763.3331,
    902.3393,
    1062.44,
    1245.291,
    1452.251,
    1684.284,
    1941.893,
    2225.078,
    2533.336,
    2865.703,
    3220.82,
    3597.032,
    3992.484,
]
LAT0, LON0 = 34.0, 139.5
R_EARTH = 6371000.0


def local_km(lat, lon):
    """(north, east) km about the watch-circle centre (equirectangular, as the engine's map frame)."""
    north = np.radians(lat - LAT0) * R_EARTH / 1e3
    east = np.radians(lon - LON0) * R_EARTH * np.cos(np.radians(LAT0)) / 1e3
    return north, east


def seabed_depth_m(lat, lon):
    """2990 m plateau within ~8 km of the centre; shoaling 30 m/km to the NW, deepening 15 m/km to the SE."""
    north, east = local_km(lat, lon)
    s = (north - east) / np.sqrt(2.0)  # km toward the north-west
    depth = np.full(np.broadcast(north, east).shape, 2990.0)
    depth -= 30.0 * np.clip(s - 8.0, 0.0, None)
    depth += 15.0 * np.clip(-s - 8.0, 0.0, None)
    depth += 6.0 * np.sin(north / 3.1) * np.cos(east / 2.3)
    return np.clip(depth, 50.0, None)


def currents(t_h, lat, lon, depth):
    """(u, v) m/s: background jet + a Gaussian anticyclonic eddy drifting west at 3 km/day."""
    north, east = local_km(lat, lon)
    u_bg = 0.25 + 0.05 * np.sin(2 * np.pi * t_h / 72.0) + 0.002 * north
    v_bg = 0.02 * np.cos(2 * np.pi * t_h / 48.0)
    en, ee = -15.0, -20.0 - 3.0 * t_h / 24.0  # eddy centre, km
    radius_km, speed = 20.0, 0.15
    dn, de = north - en, east - ee
    g = np.exp(-(dn**2 + de**2) / (2 * radius_km**2))
    # anticyclonic (clockwise in the northern hemisphere) from ψ = ψ0 exp(-r²/2R²), ψ0 > 0
    amp = speed * np.exp(0.5) / radius_km
    u_e = amp * dn * g
    v_e = -amp * de * g
    shape = 0.4 + 0.6 * np.exp(-depth / 800.0)
    return (u_bg + u_e) * shape, (v_bg + v_e) * shape


def water(lat, lon, depth):
    """Potential temperature (°C) and practical salinity: a NW Pacific-like profile with NPIW."""
    north, _ = local_km(lat, lon)
    theta = 1.5 + 17.5 * np.exp(-depth / 450.0) - 0.02 * north * np.exp(-depth / 300.0)
    sal = 34.68 + 0.12 * np.exp(-depth / 150.0) - 0.30 * np.exp(-(((depth - 700.0) / 300.0) ** 2))
    return theta, sal


def main() -> None:
    step = 1.0 / 12.0
    lat = LAT0 - 0.5 + step * np.arange(13)
    lon = LON0 - 0.5 + step * np.arange(13)
    times = np.datetime64("2025-03-01T00:00:00", "ns") + np.arange(13) * np.timedelta64(6, "h")
    t_h = (times - times[0]) / np.timedelta64(1, "h")
    depth = np.array(NEMO_LEVELS)
    T, Z, Y, X = np.meshgrid(t_h, depth, lat, lon, indexing="ij")
    u, v = currents(T, Y, X, Z)
    theta, sal = water(Y, X, Z)
    below = Z > seabed_depth_m(Y, X)
    u, v, theta, sal = (np.where(below, np.nan, a).astype("float32") for a in (u, v, theta, sal))
    dims = ("time", "depth", "latitude", "longitude")
    ds = xr.Dataset(
        {
            "uo": (
                dims,
                u,
                {
                    "standard_name": "eastward_sea_water_velocity",
                    "long_name": "Eastward velocity",
                    "units": "m s-1",
                    "valid_min": -5.0,
                    "valid_max": 5.0,
                },
            ),
            "vo": (
                dims,
                v,
                {
                    "standard_name": "northward_sea_water_velocity",
                    "long_name": "Northward velocity",
                    "units": "m s-1",
                    "valid_min": -5.0,
                    "valid_max": 5.0,
                },
            ),
            "thetao": (
                dims,
                np.where(below, np.nan, theta).astype("float32"),
                {
                    "standard_name": "sea_water_potential_temperature",
                    "long_name": "Temperature",
                    "units": "degrees_C",
                },
            ),
            "so": (
                dims,
                np.where(below, np.nan, sal).astype("float32"),
                {"standard_name": "sea_water_salinity", "long_name": "Salinity", "units": "1e-3"},
            ),
        },
        coords={
            "time": ("time", times, {"standard_name": "time", "long_name": "Time", "axis": "T"}),
            "depth": (
                "depth",
                depth.astype("float32"),
                {
                    "standard_name": "depth",
                    "long_name": "Depth",
                    "units": "m",
                    "positive": "down",
                    "axis": "Z",
                },
            ),
            "latitude": (
                "latitude",
                lat.astype("float32"),
                {"standard_name": "latitude", "long_name": "Latitude", "units": "degrees_north", "axis": "Y"},
            ),
            "longitude": (
                "longitude",
                lon.astype("float32"),
                {
                    "standard_name": "longitude",
                    "long_name": "Longitude",
                    "units": "degrees_east",
                    "axis": "X",
                },
            ),
        },
        attrs={
            "Conventions": "CF-1.8",
            "title": "SYNTHETIC sample in the layout of CMEMS "
            "GLOBAL_ANALYSISFORECAST_PHY_001_024 (6-hourly instantaneous uo, vo, thetao, so)",
            "source": "glider_sim config/ocean/make_izu_sample.py: made-up values, not model output",
            "institution": "glider_sim (synthetic)",
        },
    )
    enc = {
        name: {"zlib": True, "complevel": 6, "_FillValue": np.float32(np.nan)}
        for name in ("uo", "vo", "thetao", "so")
    }
    enc["time"] = {"units": "hours since 1950-01-01 00:00:00", "calendar": "gregorian", "dtype": "float64"}
    ds.to_netcdf(HERE / "izu_cmems_sample.nc", encoding=enc, format="NETCDF4")

    arc = 1.0 / 240.0  # 15 arc-seconds
    blat = LAT0 - 0.5 + arc * (np.arange(240) + 0.5)
    blon = LON0 - 0.5 + arc * (np.arange(240) + 0.5)
    BY, BX = np.meshgrid(blat, blon, indexing="ij")
    elevation = np.round(-seabed_depth_m(BY, BX)).astype("int16")
    bathy = xr.Dataset(
        {
            "elevation": (
                ("lat", "lon"),
                elevation,
                {
                    "standard_name": "height_above_mean_sea_level",
                    "long_name": "Elevation relative to sea level",
                    "units": "m",
                    "sdn_parameter_name": "Sea floor height (above mean sea level) {bathymetric height}",
                },
            )
        },
        coords={
            "lat": (
                "lat",
                blat,
                {"standard_name": "latitude", "long_name": "latitude", "units": "degrees_north", "axis": "Y"},
            ),
            "lon": (
                "lon",
                blon,
                {
                    "standard_name": "longitude",
                    "long_name": "longitude",
                    "units": "degrees_east",
                    "axis": "X",
                },
            ),
        },
        attrs={
            "Conventions": "CF-1.6",
            "title": "SYNTHETIC sample in the layout of The GEBCO_2023 Grid (15 arc-second elevation)",
            "source": "glider_sim config/ocean/make_izu_sample.py: made-up values",
            "institution": "glider_sim (synthetic)",
        },
    )
    bathy.to_netcdf(
        HERE / "izu_gebco_sample.nc", encoding={"elevation": {"zlib": True, "complevel": 6}}, format="NETCDF4"
    )


if __name__ == "__main__":
    main()
