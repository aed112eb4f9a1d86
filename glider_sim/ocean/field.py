"""NetCDF ocean fields behind the Environment the engine samples.

The kernel samples its environment from depth-profile tables (density, temperature, pressure,
current north/east on a 5 m grid). An OceanField re-fills those tables from the fields at the
vehicle's position and time every `refresh_s` of sim time (Simulator.refresh_environment): the
vehicle moves ~0.5 m/s while CMEMS/HYCOM fields vary over kilometres and hours, so a table held for
300 s is within the interpolation error (measured in `make bench`). Bathymetry is converted once
into the kernel's seabed grid in the local map frame.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import cumulative_trapezoid

from glider_sim.ocean.error import CurrentError, CurrentErrorModel
from glider_sim.ocean.readers import (
    CurrentField,
    FileSpec,
    Region,
    WaterField,
    load_currents,
    load_water,
    read_bathymetry,
)
from glider_sim.profile import PROF_CE, PROF_CN, PROF_PRES, PROF_RHO, PROF_TEMP

G = 9.81  # m/s^2, as glider_sim.engine.environment
MAX_RANGE_M = 2.0e7  # farther than half the Earth's circumference from the origin: diverged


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
    return dataclasses.replace(spec, start_time=start)


__all__ = ["OceanField", "OceanSpec", "attach_spec", "with_start_time"]
