"""NetCDF ocean fields (glider_sim.ocean): CF files the tests write themselves with xarray, read back
through the Environment the engine samples; bad input gets an error that names the file and variable."""

from __future__ import annotations

import math
from pathlib import Path

import gsw
import numpy as np
import pytest
import xarray as xr

from glider_sim.config import ConfigError, Section
from glider_sim.engine import dynamics as dyn
from glider_sim.engine.environment import Environment
from glider_sim.engine.simulator import Simulator, kernel_profile
from glider_sim.engine.vehicle import config_path, load_vehicle
from glider_sim.ocean import OceanFieldError

ROOT = Path(__file__).resolve().parent.parent
LAT0, LON0 = 34.0, 139.5
T0 = np.datetime64("2025-03-01T00:00:00", "ns")
DEPTHS = np.array([0.5, 10.0, 50.0, 200.0, 1000.0, 3000.0])


def u_true(t_h, lat, lon, z):
    """A field linear in time, latitude, longitude and depth: linear interpolation must give it exactly."""
    return 0.20 + 0.01 * t_h + 0.3 * (lat - LAT0) - 0.2 * (lon - LON0) - 2e-5 * z


def v_true(t_h, lat, lon, z):
    return -0.05 - 0.005 * t_h + 0.1 * (lat - LAT0) + 0.4 * (lon - LON0) + 1e-5 * z


def grid(nt=5, step_h=6.0):
    times = T0 + (np.arange(nt) * step_h * 3600).astype("timedelta64[s]")
    lat = LAT0 - 0.25 + 0.125 * np.arange(5)
    lon = LON0 - 0.25 + 0.125 * np.arange(5)
    return times, lat, lon


def cmems_file(path: Path, nt=5, units="m s-1", names=("uo", "vo"), land=None, below=None, **kw) -> Path:
    """Currents in the CMEMS layout (uo/vo (time, depth, latitude, longitude), CF attributes)."""
    times, lat, lon = grid(nt)
    t_h = (times - times[0]) / np.timedelta64(1, "h")
    T, Z, Y, X = np.meshgrid(t_h, DEPTHS, lat, lon, indexing="ij")
    scale = 100.0 if units == "cm s-1" else 1.0
    u, v = u_true(T, Y, X, Z) * scale, v_true(T, Y, X, Z) * scale
    if land is not None:  # (ilat, ilon) cells that are land at every depth
        for i, j in land:
            u[:, :, i, j] = v[:, :, i, j] = np.nan
    if below is not None:  # levels below the seabed everywhere
        u[:, below:] = v[:, below:] = np.nan
    dims = ("time", "depth", "latitude", "longitude")
    ds = xr.Dataset(
        {
            names[0]: (
                dims,
                u.astype("float32"),
                {"standard_name": "eastward_sea_water_velocity", "units": units},
            ),
            names[1]: (
                dims,
                v.astype("float32"),
                {"standard_name": "northward_sea_water_velocity", "units": units},
            ),
        },
        coords={
            "time": ("time", times, {"standard_name": "time", "axis": "T"}),
            "depth": (
                "depth",
                DEPTHS,
                {"standard_name": "depth", "units": "m", "positive": "down", "axis": "Z"},
            ),
            "latitude": ("latitude", lat, {"standard_name": "latitude", "units": "degrees_north"}),
            "longitude": ("longitude", lon, {"standard_name": "longitude", "units": "degrees_east"}),
        },
        attrs={"Conventions": "CF-1.8"},
    )
    ds.to_netcdf(path, encoding={"time": {"units": "hours since 1950-01-01", "calendar": "gregorian"}})
    return path


def env_with(ocean: dict, source: Path) -> Environment:
    return Environment.from_config(
        Section({"origin_lat_deg": LAT0, "origin_lon_deg": LON0, "ocean": ocean}, source, "environment")
    )


def sample(env: Environment, north: float, east: float, t_s: float, max_depth=3800.0) -> np.ndarray:
    prof, dz = kernel_profile(env, max_depth)
    env.field.fill_profile(prof, prof.copy(), dz, north, east, t_s)
    return prof, dz


@pytest.mark.parametrize("layout", ["cmems", "hycom"])
def test_currents_are_interpolated_linearly_in_time_space_and_depth(tmp_path, layout):
    if layout == "cmems":
        path = cmems_file(tmp_path / "cur.nc")
    else:  # HYCOM GOFS 3.1 NetCDF: water_u/water_v on (time, depth, lat, lon), hours since 2000-01-01
        path = cmems_file(tmp_path / "cur.nc", names=("water_u", "water_v"))
        ds = xr.open_dataset(path).load().rename({"latitude": "lat", "longitude": "lon"})
        ds.close()
        ds.to_netcdf(tmp_path / "hycom.nc", encoding={"time": {"units": "hours since 2000-01-01 00:00:00"}})
        path = tmp_path / "hycom.nc"
    env = env_with(
        {"currents": {"file": str(path)}, "start_time": "2025-03-01T03:00:00Z"}, tmp_path / "s.yaml"
    )
    rng = np.random.default_rng(1)
    for _ in range(5):
        north, east = rng.uniform(-20e3, 20e3, 2)
        t_s = rng.uniform(0, 20 * 3600)
        prof, dz = sample(env, north, east, t_s)
        lat, lon = env.to_latlon(north, east)
        t_h = 3.0 + t_s / 3600
        for zz in (0.5, 37.0, 640.0, 2500.0, 3000.0):
            got_n = np.interp(zz, np.arange(prof.shape[1]) * dz, prof[dyn.PROF_CN])
            got_e = np.interp(zz, np.arange(prof.shape[1]) * dz, prof[dyn.PROF_CE])
            # float32 storage: 1e-6 m/s; the kernel's 5 m grid is linear between the file's levels too
            assert got_e == pytest.approx(u_true(t_h, lat, lon, zz), abs=1e-5)
            assert got_n == pytest.approx(v_true(t_h, lat, lon, zz), abs=1e-5)
    below = prof[:, int(3500 / dz)]  # held below the deepest level (3000 m)
    assert below[dyn.PROF_CE] == pytest.approx(u_true(t_h, lat, lon, 3000.0), abs=1e-5)


def test_cm_per_s_units_are_converted(tmp_path):
    env = env_with(
        {"currents": {"file": str(cmems_file(tmp_path / "c.nc", units="cm s-1"))}}, tmp_path / "s.yaml"
    )
    prof, dz = sample(env, 0.0, 0.0, 0.0)
    assert prof[dyn.PROF_CE][0] == pytest.approx(u_true(0, LAT0, LON0, 0.0), abs=1e-5)


def test_other_names_through_the_scenario_mapping(tmp_path):
    path = cmems_file(tmp_path / "c.nc", names=("EAST_VEL", "NORTH_VEL"))
    ds = xr.open_dataset(path).load()
    ds.close()
    for name in ("EAST_VEL", "NORTH_VEL"):
        ds[name].attrs.pop("standard_name")
    ds = ds.rename({"time": "ocean_time", "depth": "zlev", "latitude": "yc", "longitude": "xc"})
    for name in ("ocean_time", "zlev", "yc", "xc"):
        ds[name].attrs = {"units": "m"} if name == "zlev" else {}
    ds.to_netcdf(tmp_path / "other.nc")
    block = {
        "file": str(tmp_path / "other.nc"),
        "eastward": "EAST_VEL",
        "northward": "NORTH_VEL",
        "coords": {"time": "ocean_time", "depth": "zlev", "lat": "yc", "lon": "xc"},
    }
    env = env_with({"currents": block}, tmp_path / "s.yaml")
    prof, _ = sample(env, 5e3, -3e3, 3600.0)
    lat, lon = env.to_latlon(5e3, -3e3)
    assert prof[dyn.PROF_CN][0] == pytest.approx(v_true(1.0, lat, lon, 0.0), abs=1e-5)
    with pytest.raises(OceanFieldError) as err:  # without the mapping: the file and what it has
        env_with({"currents": {"file": str(tmp_path / "other.nc")}}, tmp_path / "s.yaml")
    assert "other.nc" in str(err.value) and "EAST_VEL" in str(err.value)


def test_bad_input_names_the_file_and_the_variable(tmp_path):
    path = cmems_file(tmp_path / "c.nc")
    with pytest.raises(OceanFieldError, match=r"c\.nc: variable 'u_missing': is missing"):
        env_with({"currents": {"file": str(path), "eastward": "u_missing"}}, tmp_path / "s.yaml")
    knots = cmems_file(tmp_path / "knots.nc", units="knots")
    with pytest.raises(OceanFieldError, match=r"knots\.nc: variable 'uo': units 'knots' are not a speed"):
        env_with({"currents": {"file": str(knots)}}, tmp_path / "s.yaml")
    with pytest.raises(ConfigError, match="nowhere.nc does not exist"):
        env_with({"currents": {"file": "nowhere.nc"}}, tmp_path / "s.yaml")
    (tmp_path / "text.nc").write_text("not netcdf")
    with pytest.raises(OceanFieldError, match=r"text\.nc: variable '<file>': cannot be read as NetCDF"):
        env_with({"currents": {"file": str(tmp_path / "text.nc")}}, tmp_path / "s.yaml")
    with pytest.raises(ConfigError, match="ocean.currents.variable"):
        env_with({"currents": {"file": str(path), "variable": "uo"}}, tmp_path / "s.yaml")


def test_time_outside_the_file_is_refused(tmp_path):
    env = env_with(
        {"currents": {"file": str(cmems_file(tmp_path / "c.nc"))}, "start_time": "2025-03-01T20:00:00Z"},
        tmp_path / "s.yaml",
    )
    env.field.check_window(4.0)  # 20 h .. 24 h: the file's last time
    with pytest.raises(
        OceanFieldError,
        match=r"c\.nc: variable 'uo': time 2025-03-02T01:00:00Z is outside the "
        r"file \(2025-03-01T00:00:00Z to 2025-03-02T00:00:00Z\)",
    ):
        env.field.check_window(5.0)
    with pytest.raises(OceanFieldError, match="outside the file"):
        sample(env, 0.0, 0.0, 5 * 3600.0)
    with pytest.raises(OceanFieldError, match="2024-12-31T23:00:00Z is outside"):
        env_with(
            {"currents": {"file": str(tmp_path / "c.nc")}, "start_time": "2024-12-31T23:00:00Z"},
            tmp_path / "s.yaml",
        ).field.check_window(1.0)


def test_a_position_outside_the_grid_is_refused(tmp_path):
    env = env_with({"currents": {"file": str(cmems_file(tmp_path / "c.nc"))}}, tmp_path / "s.yaml")
    with pytest.raises(OceanFieldError, match="is outside the region read"):
        sample(env, 40e3, 0.0, 0.0)  # 0.36 deg north of a grid that ends at +0.25 deg


def test_nan_over_land_uses_the_ocean_corners_and_refuses_all_land(tmp_path):
    # land in the two western columns of the cell around the origin's north-west
    times, lat, lon = grid()
    path = cmems_file(tmp_path / "c.nc", land=[(2, 1), (3, 1)], below=5)
    env = env_with({"currents": {"file": str(path)}}, tmp_path / "s.yaml")
    # a point inside the cell lat[2..3] x lon[1..2]: only the eastern corners (lon[2]) are water, so the
    # value is the linear interpolation in latitude along lon[2]
    lat_q, lon_q = lat[2] + 0.05, lon[1] + 0.06
    north, east = env.to_local(lat_q, lon_q)
    prof, dz = sample(env, north, east, 0.0)
    assert prof[dyn.PROF_CE][0] == pytest.approx(u_true(0, lat_q, lon[2], 0.0), abs=1e-5)
    # every corner is water further east: the full bilinear value, and the 1000 m level held below
    # (levels 5 = 3000 m and deeper are NaN, as below a model's seabed)
    north, east = env.to_local(LAT0 + 0.01, LON0 + 0.02)
    prof, dz = sample(env, north, east, 0.0)
    assert prof[dyn.PROF_CE][int(2000 / dz)] == pytest.approx(
        u_true(0, LAT0 + 0.01, LON0 + 0.02, 1000.0), abs=1e-5
    )
    # an all-land cell
    land = cmems_file(tmp_path / "land.nc", land=[(i, j) for i in (0, 1) for j in (0, 1)])
    env = env_with({"currents": {"file": str(land)}}, tmp_path / "s.yaml")
    north, east = env.to_local(lat[0] + 0.06, lon[0] + 0.06)
    with pytest.raises(
        OceanFieldError, match=r"land\.nc: variable 'uo': is NaN \(land\) at every grid point"
    ):
        sample(env, north, east, 0.0)


def test_temperature_and_salinity_give_teos10_density(tmp_path):
    times, lat, lon = grid(nt=1)
    z = np.array([0.0, 100.0, 500.0, 1500.0, 3000.0])
    theta = 2.0 + 18.0 * np.exp(-z / 400.0)  # potential temperature, °C
    sal = 34.6 + 0.3 * np.exp(-z / 200.0)
    shape = (1, len(z), len(lat), len(lon))
    dims = ("time", "depth", "lat", "lon")
    ds = xr.Dataset(
        {
            "thetao": (
                dims,
                np.broadcast_to((theta + 273.15)[None, :, None, None], shape).copy(),
                {"standard_name": "sea_water_potential_temperature", "units": "K"},
            ),
            "so": (
                dims,
                np.broadcast_to(sal[None, :, None, None], shape).copy(),
                {"standard_name": "sea_water_salinity", "units": "1e-3"},
            ),
        },
        coords={
            "time": times,
            "depth": ("depth", z, {"units": "m", "positive": "down"}),
            "lat": ("lat", lat, {"units": "degrees_north"}),
            "lon": ("lon", lon, {"units": "degrees_east"}),
        },
    )
    ds.to_netcdf(tmp_path / "ts.nc")
    env = env_with({"water": {"file": str(tmp_path / "ts.nc")}}, tmp_path / "s.yaml")
    prof, dz = sample(env, 0.0, 0.0, 0.0)
    p = gsw.p_from_z(-z, LAT0)
    sa = gsw.SA_from_SP(sal, p, LON0, LAT0)
    ct = gsw.CT_from_pt(sa, theta)
    for i, depth in enumerate(z):
        k = int(depth / dz)
        assert prof[dyn.PROF_RHO][k] == pytest.approx(gsw.rho(sa[i], ct[i], p[i]), abs=1e-6)
        assert prof[dyn.PROF_TEMP][k] == pytest.approx(gsw.t_from_CT(sa[i], ct[i], p[i]), abs=1e-6)
    # the hydrostatic pressure at 3000 m against TEOS-10's own p(z) (gsw.p_from_z), within 0.5 %
    assert prof[dyn.PROF_PRES][int(3000 / dz)] == pytest.approx(gsw.p_from_z(-3000.0, LAT0) * 1e4, rel=5e-3)
    # the Environment's 1-D column (pressure sensor) is the field at the origin
    assert env.density(1500.0) == pytest.approx(gsw.rho(sa[3], ct[3], p[3]), abs=1e-6)


def test_gebco_bathymetry_becomes_the_seabed_grid(tmp_path):
    lat = LAT0 - 0.1 + (np.arange(48) + 0.5) / 240.0  # 15 arc-second cell centres
    lon = LON0 - 0.1 + (np.arange(48) + 0.5) / 240.0
    elevation = (-3000 + 10 * np.arange(48)[:, None] - 5 * np.arange(48)[None, :]).astype("int16")
    elevation[0, 0] = 120  # a rock: land is a seabed at 0 m
    xr.Dataset(
        {
            "elevation": (
                ("lat", "lon"),
                elevation,
                {"standard_name": "height_above_mean_sea_level", "units": "m"},
            )
        },
        coords={
            "lat": ("lat", lat, {"units": "degrees_north"}),
            "lon": ("lon", lon, {"units": "degrees_east"}),
        },
    ).to_netcdf(tmp_path / "gebco.nc")
    env = env_with({"bathymetry": {"file": str(tmp_path / "gebco.nc")}}, tmp_path / "s.yaml")
    for i, j in ((3, 7), (20, 30), (47, 0)):
        north, east = env.to_local(lat[i], lon[j])
        assert env.seabed_depth(north, east) == pytest.approx(-float(elevation[i, j]), abs=1e-6)
        tables = env.seabed_tables()
        assert dyn.seabed_at(tables["north"], tables["east"], tables["depth"], north, east) == pytest.approx(
            -float(elevation[i, j]), abs=1e-6
        )
    assert env.seabed_depth(*env.to_local(lat[0], lon[0])) == 0.0
    elevation = elevation.astype(float)
    elevation[5, 5] = np.nan
    xr.Dataset(
        {"elevation": (("lat", "lon"), elevation, {"units": "m"})}, coords={"lat": lat, "lon": lon}
    ).to_netcdf(tmp_path / "holes.nc")
    with pytest.raises(OceanFieldError, match=r"holes\.nc: variable 'elevation': has 1 NaN"):
        env_with({"bathymetry": {"file": str(tmp_path / "holes.nc")}}, tmp_path / "s.yaml")


def test_a_drifting_vehicle_follows_the_field_current_in_the_engine(tmp_path):
    """A vehicle floating at the surface moves with the water (irrotational-current form, Fossen 2011
    §10.3): its displacement over 2 h is the integral of the field along its drift."""
    env = env_with(
        {"currents": {"file": str(cmems_file(tmp_path / "c.nc"))}, "refresh_s": 60.0}, tmp_path / "s.yaml"
    )
    vehicle = load_vehicle(config_path("vehicles/tsukuyomi.yaml"))
    sim = Simulator(vehicle, env)
    sim.reset(actuators={"pump": 1000.0, "battery": -12.0})
    pos, dt = np.zeros(2), 10.0
    for k in range(720):  # the expected drift: RK2 on the analytic field
        lat, lon = env.to_latlon(*pos)
        t_h = k * dt / 3600
        mid = pos + 0.5 * dt * np.array([v_true(t_h, lat, lon, 0.0), u_true(t_h, lat, lon, 0.0)])
        lat, lon = env.to_latlon(*mid)
        pos = pos + dt * np.array(
            [v_true(t_h + dt / 7200, lat, lon, 0.0), u_true(t_h + dt / 7200, lat, lon, 0.0)]
        )
    sim.run(7200.0, dt=1.0)
    assert sim.field.refreshes >= 120
    drift = math.hypot(*pos)
    assert drift > 1000.0
    # held for 60 s at a time, the sampled current lags the field by ~30 s of drift: ~1 m
    assert math.hypot(sim.x[0] - pos[0], sim.x[1] - pos[1]) < 0.002 * drift


def test_the_shipped_sample_is_cf_and_covers_the_default_watch_circle():
    env = env_with(
        {
            "currents": {"file": str(ROOT / "config/ocean/izu_cmems_sample.nc")},
            "water": {"file": str(ROOT / "config/ocean/izu_cmems_sample.nc")},
            "bathymetry": {"file": str(ROOT / "config/ocean/izu_gebco_sample.nc")},
        },
        ROOT / "s.yaml",
    )
    assert env.field.start_time == np.datetime64("2025-03-01T00:00:00", "ns")
    env.field.check_window(72.0)
    assert env.seabed_depth(0.0, 0.0) == pytest.approx(2990.0, abs=10.0)
    prof, dz = sample(env, 0.0, 0.0, 0.0)
    assert 0.1 < prof[dyn.PROF_CE][0] < 0.5 and 1020 < prof[dyn.PROF_RHO][0] < 1030
    assert 1035 < prof[dyn.PROF_RHO][int(3000 / dz)] < 1045  # in situ at 3000 m (compression)
