"""The `ocean:` block of a scenario's `environment:` (config/ocean/izu_sample.yaml): validated into an
OceanSpec, then read into the Environment (attach_ocean)."""

from __future__ import annotations

from pathlib import Path

from glider_sim.config import Section
from glider_sim.ocean.error import CurrentErrorModel, std_from_dives
from glider_sim.ocean.field import OceanSpec, attach_spec
from glider_sim.ocean.netcdf import parse_time
from glider_sim.ocean.readers import FileSpec, Region

DEFAULT_REFRESH_S = 300.0
DEFAULT_EXTENT_KM = 60.0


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


