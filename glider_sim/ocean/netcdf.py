"""Reading CF NetCDF ocean fields with xarray: coordinates, variables and units from the attributes.

Coordinates are found as the CF conventions define them (CF 1.11 §4: `axis`, `standard_name`,
`units` such as degrees_north, `positive` for the vertical), and by the names the CMEMS
(time, depth, latitude, longitude), HYCOM (time, depth, lat, lon) and GEBCO (lat, lon) products
use. A scenario can name any of them instead. Every problem is reported with the file and the
variable (OceanFieldError).
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np

from glider_sim.config import ConfigError

COORD_NAMES = {
    "time": ("time", "ocean_time", "time_counter", "t"),
    "depth": ("depth", "deptht", "depthu", "depthv", "lev", "z"),
    "lat": ("latitude", "lat", "nav_lat", "y"),
    "lon": ("longitude", "lon", "nav_lon", "x"),
}
COORD_STANDARD_NAMES = {"time": ("time",), "depth": ("depth",), "lat": ("latitude",), "lon": ("longitude",)}
COORD_AXIS = {"time": "T", "depth": "Z", "lat": "Y", "lon": "X"}
LAT_UNITS = ("degrees_north", "degree_north", "degree_n", "degrees_n", "degreen", "degreesn")
LON_UNITS = ("degrees_east", "degree_east", "degree_e", "degrees_e", "degreee", "degreese")
METRE_UNITS = ("m", "meter", "meters", "metre", "metres")

# unit strings (lower case, spaces removed) -> factor to SI
SPEED_UNITS = {
    "ms-1": 1.0,
    "m/s": 1.0,
    "ms^-1": 1.0,
    "m.s-1": 1.0,
    "ms**-1": 1.0,
    "meter/second": 1.0,
    "meters/second": 1.0,
    "metre/second": 1.0,
    "metres/second": 1.0,
    "meterssecond-1": 1.0,
    "metersecond-1": 1.0,
    "msec-1": 1.0,
    "m/sec": 1.0,
    "cms-1": 0.01,
    "cm/s": 0.01,
    "cm.s-1": 0.01,
    "cms^-1": 0.01,
    "cm/sec": 0.01,
}
CELSIUS_UNITS = ("degrees_c", "degree_c", "degc", "celsius", "degreec", "degreesc", "°c", "c", "deg_c")
KELVIN_UNITS = ("k", "kelvin", "degrees_k", "degree_k")
PRACTICAL_SALINITY_UNITS = ("1e-3", "0.001", "psu", "pss-78", "pss", "1", "", "ppt", "10-3")
ABSOLUTE_SALINITY_UNITS = ("g/kg", "gkg-1", "g.kg-1", "gkg^-1")


class OceanFieldError(ConfigError):
    """A NetCDF ocean file or one of its variables cannot be used; names the file and the variable."""

    def __init__(self, path: str | Path, variable: str, problem: str):
        self.source, self.field, self.problem = str(path), f"variable '{variable}'", problem
        self.variable = variable
        ValueError.__init__(self, f"{path}: variable '{variable}': {problem}")

    def __reduce__(self):  # picklable, to travel back from a Dask worker
        return (type(self), (self.source, self.variable, self.problem))


def _unit_key(units) -> str:
    return str(units).strip().lower().replace(" ", "")


def open_dataset(path: str | Path):
    """The file opened lazily with xarray (CF decoding of times, scale factors and fill values)."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise OceanFieldError(path, "<file>", "does not exist")
    try:
        return xr.open_dataset(path, decode_times=True)
    except Exception as exc:  # netCDF4/h5 raise many types for a file that is not NetCDF
        raise OceanFieldError(path, "<file>", f"cannot be read as NetCDF: {exc}") from None


def find_coord(ds, kind: str, path, given: str | None = None) -> str:
    """Name of the `kind` coordinate (time, depth, lat, lon): the given name, else CF attributes, else
    the usual product names."""
    names = list(ds.coords) + [d for d in ds.dims if d not in ds.coords]
    if given is not None:
        if given not in ds.variables and given not in ds.dims:
            raise OceanFieldError(
                path, given, f"is not in the file (its coordinates: {', '.join(map(str, names))})"
            )
        return given
    for name in names:
        var = ds[name] if name in ds.variables else None
        if var is None:
            continue
        attrs = var.attrs
        if (
            attrs.get("axis", "").upper() == COORD_AXIS[kind]
            or attrs.get("standard_name") in COORD_STANDARD_NAMES[kind]
        ):
            return str(name)
        units = _unit_key(attrs.get("units", ""))
        if (kind == "lat" and units in LAT_UNITS) or (kind == "lon" and units in LON_UNITS):
            return str(name)
        if kind == "time" and np.issubdtype(var.dtype, np.datetime64):
            return str(name)
    for name in COORD_NAMES[kind]:
        if name in names:
            return name
    return ""


def find_variable(
    ds, path, given: str | None, standard_names: tuple[str, ...], names: tuple[str, ...], what: str
) -> str:
    """Name of a data variable: the given name, else by CF standard_name, else by the usual names."""
    if given is not None:
        if given not in ds.data_vars:
            raise OceanFieldError(
                path, given, f"is missing (the file has: {', '.join(map(str, ds.data_vars))})"
            )
        return given
    for name, var in ds.data_vars.items():
        if var.attrs.get("standard_name") in standard_names:
            return str(name)
    for name in names:
        if name in ds.data_vars:
            return name
    raise OceanFieldError(
        path,
        names[0],
        f"no {what} variable found (looked for standard_name "
        f"{' or '.join(standard_names)}, or a variable named {', '.join(names)}; the file has: "
        f"{', '.join(map(str, ds.data_vars))}); name it in the scenario",
    )


def speed_factor(var, path, name: str) -> float:
    """Factor from the variable's units to m/s (m s-1 or cm s-1); other units are refused."""
    if "units" not in var.attrs:
        raise OceanFieldError(path, name, "has no units attribute (CF requires one; expected m s-1)")
    key = _unit_key(var.attrs["units"])
    if key not in SPEED_UNITS:
        raise OceanFieldError(path, name, f"units '{var.attrs['units']}' are not a speed in m s-1 or cm s-1")
    return SPEED_UNITS[key]


def temperature_offset(var, path, name: str) -> float:
    """Offset from the variable's units to °C (Celsius or kelvin); other units are refused."""
    key = _unit_key(var.attrs.get("units", ""))
    if key in CELSIUS_UNITS:
        return 0.0
    if key in KELVIN_UNITS:
        return -273.15
    raise OceanFieldError(path, name, f"units '{var.attrs.get('units', '<none>')}' are not degrees_C or K")


def salinity_kind(var, path, name: str) -> str:
    """'practical' (PSS-78) or 'absolute' (g/kg, TEOS-10) salinity, from the standard_name and units."""
    std = var.attrs.get("standard_name", "")
    key = _unit_key(var.attrs.get("units", ""))
    if std == "sea_water_absolute_salinity" or key in ABSOLUTE_SALINITY_UNITS:
        return "absolute"
    if key in PRACTICAL_SALINITY_UNITS:
        return "practical"
    raise OceanFieldError(
        path,
        name,
        f"units '{var.attrs.get('units')}' are not practical salinity (1e-3, psu) "
        "or absolute salinity (g/kg)",
    )


def temperature_kind(var, path, name: str) -> str:
    """'potential', 'in_situ' or 'conservative', from the CF standard_name (CMEMS thetao is potential)."""
    std = var.attrs.get("standard_name", "")
    kinds = {
        "sea_water_potential_temperature": "potential",
        "sea_water_temperature": "in_situ",
        "sea_water_conservative_temperature": "conservative",
    }
    if std in kinds:
        return kinds[std]
    if name == "thetao":
        return "potential"
    raise OceanFieldError(
        path,
        name,
        f"standard_name '{std or '<none>'}' does not say which temperature it is "
        "(sea_water_potential_temperature, sea_water_temperature or "
        "sea_water_conservative_temperature)",
    )


def lat_axis(ds, path, name: str) -> np.ndarray:
    return _axis(ds, path, name, "latitude", -90.0, 90.0)


def lon_axis(ds, path, name: str) -> np.ndarray:
    return _axis(ds, path, name, "longitude", -360.0, 360.0)


def _axis(ds, path, name: str, what: str, lo: float, hi: float) -> np.ndarray:
    values = np.asarray(ds[name].values, dtype=float)
    if values.ndim != 1:
        raise OceanFieldError(
            path, name, f"the {what} must be a 1-D axis of a regular grid, got shape {values.shape}"
        )
    if len(values) < 2:
        raise OceanFieldError(path, name, f"needs at least 2 {what} points to interpolate, got {len(values)}")
    if not np.all(np.isfinite(values)) or values.min() < lo or values.max() > hi:
        raise OceanFieldError(path, name, f"{what} values outside [{lo}, {hi}] or not finite")
    d = np.diff(values)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise OceanFieldError(path, name, f"the {what} axis must be strictly monotonic")
    return values


def depth_axis(ds, path, name: str) -> np.ndarray:
    """Depth in m, positive down (CF `positive` attribute; CMEMS and HYCOM store positive down)."""
    var = ds[name]
    units = _unit_key(var.attrs.get("units", "m"))
    if units not in METRE_UNITS:
        raise OceanFieldError(path, name, f"units '{var.attrs.get('units')}' are not metres")
    values = np.asarray(var.values, dtype=float)
    if str(var.attrs.get("positive", "down")).lower() == "up":
        values = -values
    if values.ndim != 1 or not np.all(np.isfinite(values)):
        raise OceanFieldError(path, name, "depth must be a 1-D axis of finite values")
    if len(values) > 1 and not np.all(np.diff(values) > 0):
        raise OceanFieldError(
            path, name, "depth levels must increase downward (check its 'positive' attribute)"
        )
    if values.min() < -1.0:
        raise OceanFieldError(
            path, name, f"depths above the sea surface ({values.min():.1f} m): is 'positive' set right?"
        )
    return values


def time_axis(ds, path, name: str) -> np.ndarray:
    """Times as numpy datetime64[ns] (CF time units decoded by xarray; only standard calendars)."""
    values = ds[name].values
    if not np.issubdtype(values.dtype, np.datetime64):
        raise OceanFieldError(
            path,
            name,
            f"times could not be decoded as dates (units "
            f"'{ds[name].attrs.get('units', ds[name].encoding.get('units', '<none>'))}', "
            f"calendar '{ds[name].encoding.get('calendar', '<none>')}'): a CF time axis with a "
            "standard calendar is needed",
        )
    values = values.astype("datetime64[ns]")
    if len(values) > 1 and not np.all(np.diff(values) > np.timedelta64(0, "ns")):
        raise OceanFieldError(path, name, "times must increase")
    return values


def parse_time(value, source: str, field: str) -> np.datetime64:
    """A UTC time from YAML or the command line (ISO 8601 string or a YAML timestamp)."""

    if isinstance(value, dt.datetime):
        if value.tzinfo is not None:
            value = value.astimezone(dt.timezone.utc).replace(tzinfo=None)
        return np.datetime64(value, "ns")
    if isinstance(value, dt.date):
        return np.datetime64(value, "ns")
    if not isinstance(value, str):
        raise ConfigError(
            source, field, f"must be an ISO 8601 time such as 2025-03-01T00:00:00Z, got {value!r}"
        )
    text = value.strip()
    if text.endswith("Z"):
        text = text[:-1]
    try:
        return np.datetime64(text, "ns")
    except ValueError:
        raise ConfigError(
            source, field, f"must be an ISO 8601 time such as 2025-03-01T00:00:00Z, got {value!r}"
        ) from None


def wrap_lon(lon: float, axis: np.ndarray) -> float:
    """Longitude moved by whole turns into the axis' convention (0..360 or -180..180)."""
    lo = float(min(axis[0], axis[-1]))
    return lo + (lon - lo) % 360.0
