"""The ocean around the glider: water column profiles, current, seabed and the local map frame.

Depth is positive down (NED). Profiles are piecewise linear in depth and held at their end
values outside their tables; every method takes and returns plain floats.
"""
from __future__ import annotations

import math
from bisect import bisect_right

import gsw
import numpy as np

from glider_sim.config import Section
from glider_sim.engine.frames import latlon_from_local, local_from_latlon

G = 9.81                 # m/s^2, gravity for the hydrostatic pressure
GSW_GRID_STEP_M = 1.0    # m, spacing at which the TEOS-10 density is tabulated
GSW_GRID_MAX_M = 11000.0  # m, deepest tabulated TEOS-10 density (held below)
KERNEL_GRID_STEP_M = 5.0  # m, largest spacing of the profile_tables grid
NO_SEABED_M = 1e9        # depth used for "no seabed" in the kernel tables


def _check_numbers(value, error, min_len: int = 1, min: float | None = None) -> np.ndarray:
    """A list of at least `min_len` finite numbers (each >= `min` if given); `error(problem)` raises."""
    if not isinstance(value, (list, tuple)) or len(value) < min_len:
        raise error(f"must be a list of at least {min_len} numbers, got {value!r}")
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise error(f"element {i} must be a finite number, got {x!r}")
        if min is not None and x < min:
            raise error(f"element {i} must be >= {min}, got {x!r}")
    return np.array(value, dtype=float)


def _numbers(sec: Section, key: str, min_len: int = 1, min: float | None = None) -> np.ndarray:
    if not sec.has(key):
        raise sec.error(key, "is missing")
    return _check_numbers(sec.data[key], lambda problem: sec.error(key, problem), min_len, min)


def _axis(sec: Section, key: str, min_len: int = 1, min: float | None = None) -> np.ndarray:
    """A strictly increasing list of numbers (a table's depth or a grid's coordinate axis)."""
    axis = _numbers(sec, key, min_len, min)
    if np.any(np.diff(axis) <= 0):
        raise sec.error(key, f"must be strictly increasing, got {axis.tolist()!r}")
    return axis


def _column(sec: Section, key: str, length: int, min: float | None = None) -> np.ndarray:
    values = _numbers(sec, key, 1, min)
    if len(values) != length:
        raise sec.error(key, f"must have {length} values (one per depth_m), got {len(values)}")
    return values


class Linear:
    """A piecewise-linear function of depth, held constant beyond its knots."""

    def __init__(self, z, v):
        self.z, self.v = np.asarray(z, float), np.asarray(v, float)
        self._z, self._v = self.z.tolist(), self.v.tolist()

    def __call__(self, z: float) -> float:
        i = bisect_right(self._z, z) - 1
        if i < 0:
            return self._v[0]
        if i >= len(self._z) - 1:
            return self._v[-1]
        z0, z1 = self._z[i], self._z[i + 1]
        return self._v[i] + (self._v[i + 1] - self._v[i]) * (z - z0) / (z1 - z0)

    def at(self, z: np.ndarray) -> np.ndarray:
        return np.interp(z, self.z, self.v)


def _profile(sec: Section, name: str, const_kind: str, const_keys: tuple[str, ...],
             table_keys: tuple[str, ...], defaults: tuple[float, ...], extra_kinds: tuple[str, ...] = (),
             min: float | None = None):
    """Parse `{kind: <const_kind>, <const_keys>}` or `{kind: table, depth_m, <table_keys>}`.

    Returns (kind, [Linear per key]); kinds in `extra_kinds` return (kind, None).
    """
    if not sec.has(name):
        return const_kind, [Linear([0.0], [d]) for d in defaults]
    s = sec.section(name)
    kind = s.string("kind", choices=(const_kind, "table") + extra_kinds)
    if kind == const_kind:
        s.unknown_keys({"kind", *const_keys})
        return kind, [Linear([0.0], [s.number(k, min=min)]) for k in const_keys]
    if kind == "table":
        s.unknown_keys({"kind", "depth_m", *table_keys})
        z = _axis(s, "depth_m", min=0.0)
        return kind, [Linear(z, _column(s, k, len(z), min=min)) for k in table_keys]
    s.unknown_keys({"kind"})
    return kind, None


class Hydrostatic:
    """Gauge pressure of a piecewise-linear density profile, and its inverse."""

    def __init__(self, rho: Linear):
        z, r = rho._z, rho._v
        if z[0] > 0.0:                       # density held from the surface down to the first knot
            z, r = [0.0] + z, [r[0]] + r
        self.z, self.rho = z, r
        self.slope = [(r[i + 1] - r[i]) / (z[i + 1] - z[i]) for i in range(len(z) - 1)] + [0.0]
        self.p = [0.0]
        for i in range(len(z) - 1):
            dz = z[i + 1] - z[i]
            self.p.append(self.p[-1] + G * dz * (r[i] + 0.5 * self.slope[i] * dz))

    def pressure_pa(self, depth_m: float) -> float:
        """Hydrostatic p = ∫0^z ρ g dz, exact for piecewise-linear ρ (surface ρ extended above z=0)."""
        if depth_m <= 0.0:
            return G * self.rho[0] * depth_m
        i = bisect_right(self.z, depth_m) - 1
        dz = depth_m - self.z[i]
        return self.p[i] + G * dz * (self.rho[i] + 0.5 * self.slope[i] * dz)

    def depth_m(self, pressure_pa: float) -> float:
        """Inverse of pressure_pa: root of g(ρ_i dz + s_i dz²/2) = p - p_i on the segment holding p."""
        if pressure_pa <= 0.0:
            return pressure_pa / (G * self.rho[0])
        i = bisect_right(self.p, pressure_pa) - 1
        q = (pressure_pa - self.p[i]) / G
        r = self.rho[i]
        return self.z[i] + 2.0 * q / (r + math.sqrt(r * r + 2.0 * self.slope[i] * q))


class Environment:
    """Water column (density, temperature, salinity, pressure), current, seabed and map origin."""

    def __init__(self, density_kind: str, rho: Linear, temp: Linear, sal: Linear,
                 cur_north: Linear, cur_east: Linear, seabed, latitude_deg: float,
                 origin_lat_deg: float, origin_lon_deg: float):
        self.density_kind = density_kind
        self._rho, self._temp, self._sal = rho, temp, sal
        self._cur_n, self._cur_e = cur_north, cur_east
        self._hydro = Hydrostatic(rho)
        self._seabed = seabed   # None, a float, or (north axis, east axis, depth[n][e])
        self.latitude_deg = latitude_deg
        self.origin_lat_deg, self.origin_lon_deg = origin_lat_deg, origin_lon_deg
        self.field = None       # a horizontally and time-varying source (glider_sim.ocean.OceanField)

    @classmethod
    def from_config(cls, section: Section) -> "Environment":
        section.unknown_keys({"density", "temperature", "salinity", "current", "seabed",
                              "latitude_deg", "origin_lat_deg", "origin_lon_deg", "ocean"})
        lat0 = section.number("origin_lat_deg", 0.0, min=-89.0, max=89.0)
        lon0 = section.number("origin_lon_deg", 0.0, min=-180.0, max=360.0)
        lat = section.number("latitude_deg", lat0, min=-90.0, max=90.0)
        _, (temp,) = _profile(section, "temperature", "constant", ("value_c",), ("temperature_c",), (10.0,))
        _, (sal,) = _profile(section, "salinity", "constant", ("value_psu",), ("salinity_psu",), (35.0,),
                             min=0.0)
        _, (cn, ce) = _profile(section, "current", "uniform", ("north_mps", "east_mps"),
                               ("north_mps", "east_mps"), (0.0, 0.0))
        kind, rho = _profile(section, "density", "constant", ("value_kgm3",), ("density_kgm3",), (1025.0,),
                             extra_kinds=("gsw",), min=1.0)
        rho = _gsw_density(temp, sal, lat, lon0) if kind == "gsw" else rho[0]
        env = cls(kind, rho, temp, sal, cn, ce, _seabed(section), lat, lat0, lon0)
        if section.has("ocean"):            # NetCDF currents, T/S and bathymetry (glider_sim.ocean)
            from glider_sim.ocean.parse import attach_ocean  # lazy: the NetCDF readers load only when used
            attach_ocean(env, section.section("ocean"))
        return env

    def set_seabed_grid(self, north_m: list, east_m: list, depth_m: list) -> None:
        """Replace the seabed by a grid (north axis, east axis, `depth[north][east]`) in the map frame."""
        self._seabed = (list(north_m), list(east_m), [list(row) for row in depth_m])

    def set_water_column(self, depth_m, density_kgm3, temperature_c) -> None:
        """Replace the 1-D density and temperature profiles (and the hydrostatic pressure they give)."""
        self.density_kind = "field"
        self._rho, self._temp = Linear(depth_m, density_kgm3), Linear(depth_m, temperature_c)
        self._hydro = Hydrostatic(self._rho)

    # --- water column -------------------------------------------------------------------------
    def density(self, depth_m: float) -> float:
        """In-situ density, kg/m^3 (kind gsw: TEOS-10 gsw.rho tabulated every 1 m)."""
        return self._rho(depth_m)

    def temperature(self, depth_m: float) -> float:
        """In-situ temperature, °C."""
        return self._temp(depth_m)

    def salinity(self, depth_m: float) -> float:
        """Practical salinity, PSS-78."""
        return self._sal(depth_m)

    def pressure_pa(self, depth_m: float) -> float:
        """Gauge (sea) pressure, Pa: hydrostatic p = ∫0^z ρ g dz with g = 9.81."""
        return self._hydro.pressure_pa(depth_m)

    def depth_from_pressure(self, pressure_pa: float) -> float:
        """Depth, m, whose hydrostatic gauge pressure is `pressure_pa` (inverse of pressure_pa)."""
        return self._hydro.depth_m(pressure_pa)

    def current_ned(self, depth_m: float) -> tuple[float, float, float]:
        """Water velocity over ground (north, east, down), m/s; no vertical current."""
        return self._cur_n(depth_m), self._cur_e(depth_m), 0.0

    # --- seabed -------------------------------------------------------------------------------
    def seabed_depth(self, north_m: float, east_m: float) -> float:
        """Seabed depth, m (inf if none); grid kind: bilinear interpolation, clamped at the edges."""
        sb = self._seabed
        if sb is None:
            return math.inf
        if isinstance(sb, float):
            return sb
        (i, fy), (j, fx), d = _cell(sb[0], north_m), _cell(sb[1], east_m), sb[2]
        return ((1 - fy) * ((1 - fx) * d[i][j] + fx * d[i][j + 1])
                + fy * ((1 - fx) * d[i + 1][j] + fx * d[i + 1][j + 1]))

    # --- kernel tables ------------------------------------------------------------------------
    def profile_tables(self, max_depth_m: float) -> dict[str, np.ndarray]:
        """Profiles on a depth grid 0..max_depth_m (spacing <= 5 m, table knots merged in)."""
        if not max_depth_m > 0:
            raise ValueError(f"max_depth_m must be > 0, got {max_depth_m!r}")
        n = int(math.ceil(max_depth_m / KERNEL_GRID_STEP_M)) + 1
        knots = [f.z for f in (self._temp, self._sal, self._cur_n, self._cur_e)]
        if self.density_kind != "gsw":      # the gsw table is 1 m dense; the 5 m grid is enough
            knots.append(self._rho.z)
        z = np.unique(np.concatenate([np.linspace(0.0, max_depth_m, n), *knots]))
        z = z[(z >= 0.0) & (z <= max_depth_m)]
        return {"z": z, "rho": self._rho.at(z), "temp_c": self._temp.at(z),
                "pressure_pa": np.array([self.pressure_pa(x) for x in z]),
                "cur_north": self._cur_n.at(z), "cur_east": self._cur_e.at(z)}

    def seabed_tables(self) -> dict[str, np.ndarray]:
        """Seabed grid: north (n,), east (m,), depth (n, m); 1x1 for constant or none (1e9 m)."""
        sb = self._seabed
        if sb is None or isinstance(sb, float):
            d = NO_SEABED_M if sb is None else sb
            return {"north": np.zeros(1), "east": np.zeros(1), "depth": np.full((1, 1), d)}
        return {"north": np.array(sb[0]), "east": np.array(sb[1]), "depth": np.array(sb[2])}

    # --- map frame ----------------------------------------------------------------------------
    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(north, east) m about the origin."""
        return local_from_latlon(lat_deg, lon_deg, self.origin_lat_deg, self.origin_lon_deg)

    def to_latlon(self, north_m: float, east_m: float) -> tuple[float, float]:
        """(lat, lon) deg of a local point (inverse of to_local)."""
        return latlon_from_local(north_m, east_m, self.origin_lat_deg, self.origin_lon_deg)


def _gsw_density(temp: Linear, sal: Linear, lat: float, lon: float) -> Linear:
    """TEOS-10: SA = gsw.SA_from_SP, CT = gsw.CT_from_t, ρ = gsw.rho(SA, CT, p), p = gsw.p_from_z(-z)."""
    z = np.unique(np.concatenate([np.arange(0.0, GSW_GRID_MAX_M + 0.5, GSW_GRID_STEP_M), temp.z, sal.z]))
    p = gsw.p_from_z(-z, lat)
    sa = gsw.SA_from_SP(sal.at(z), p, lon, lat)
    ct = gsw.CT_from_t(sa, temp.at(z), p)
    return Linear(z, gsw.rho(sa, ct, p))


def _seabed(section: Section):
    """None (no seabed), a constant depth, or (north axis, east axis, depth[north][east])."""
    if not section.has("seabed"):
        return None
    s = section.section("seabed")
    kind = s.string("kind", choices=("constant", "grid"))
    if kind == "constant":
        s.unknown_keys({"kind", "depth_m"})
        return s.number("depth_m")
    s.unknown_keys({"kind", "east_m", "north_m", "depth_m"})
    east, north = _axis(s, "east_m", 2), _axis(s, "north_m", 2)
    rows = s.data.get("depth_m")
    if not isinstance(rows, (list, tuple)) or len(rows) != len(north):
        raise s.error("depth_m", f"must be a list of {len(north)} rows (one per north_m), got {rows!r}")
    depth = []
    for i, row in enumerate(rows):
        def error(problem, key=f"depth_m[{i}]"):
            return s.error(key, problem)
        values = _check_numbers(row, error)
        if len(values) != len(east):
            raise error(f"must have {len(east)} values (one per east_m), got {len(values)}")
        depth.append(values.tolist())
    return north.tolist(), east.tolist(), depth


def _cell(axis: list[float], x: float) -> tuple[int, float]:
    """Index of the grid cell holding x and the fraction across it, clamped to the grid."""
    i = min(max(bisect_right(axis, x) - 1, 0), len(axis) - 2)
    return i, min(max((x - axis[i]) / (axis[i + 1] - axis[i]), 0.0), 1.0)
