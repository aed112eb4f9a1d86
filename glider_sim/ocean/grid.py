"""Profiles on a regular (time, latitude, longitude) grid, interpolated linearly with one
scipy RegularGridInterpolator built once per file.

Land and the cells below the model's seabed are NaN in CMEMS and HYCOM files. They are handled so:
- horizontally, only the ocean corners of the interpolation cell count (the weights of the valid
  corners are renormalised: the interpolator runs on the zero-filled values and on the 0/1 mask);
- vertically, the deepest valid level is held downward, and the shallowest upward;
- a point whose four corners are all land is refused with OceanFieldError.
A single time step is a steady field, valid at any time; otherwise a time outside the file's time
axis, or a point outside its latitude/longitude range, is refused.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from glider_sim.ocean.netcdf import OceanFieldError, wrap_lon


class ProfileGrid:
    """Variables (nvar) at depth levels (nz) on a (time, lat, lon) grid.

    values: (nt, nlat, nlon, nvar, nz), NaN where there is no water.
    """

    def __init__(
        self,
        path: str,
        names: tuple[str, ...],
        times: np.ndarray | None,
        lat: np.ndarray,
        lon: np.ndarray,
        depth: np.ndarray,
        values: np.ndarray,
    ):
        self.path, self.names = str(path), names
        if lat[0] > lat[-1]:
            lat, values = lat[::-1], values[:, ::-1]
        if lon[0] > lon[-1]:
            lon, values = lon[::-1], values[:, :, ::-1]
        self.lat, self.lon, self.depth = np.ascontiguousarray(lat), np.ascontiguousarray(lon), depth
        self.nvar = values.shape[3]
        valid = np.all(np.isfinite(values), axis=3, keepdims=True)
        if not valid.any():
            raise OceanFieldError(
                path, names[0], "has no finite value in the region read (all land or fill values)"
            )
        table = np.concatenate([np.where(valid, values, 0.0), valid.astype(float)], axis=3)
        self.times = times
        if times is None or len(times) == 1:
            self.t_ref = None
            self._interp = RegularGridInterpolator((self.lat, self.lon), table[0], method="linear")
        else:
            self.t_ref = times[0]
            t_s = (times - times[0]) / np.timedelta64(1, "s")
            self.t_end_s = float(t_s[-1])
            self._interp = RegularGridInterpolator((t_s, self.lat, self.lon), table, method="linear")

    # ---- extent ---------------------------------------------------------------------------------
    @property
    def time_range(self) -> tuple[np.datetime64, np.datetime64] | None:
        if self.t_ref is None:
            return None
        return self.times[0], self.times[-1]

    def check_time(self, when: np.datetime64) -> float:
        """Seconds since the first time in the file; outside the file's times raises OceanFieldError."""
        t_s = (when - self.t_ref) / np.timedelta64(1, "s")
        if not (0.0 <= t_s <= self.t_end_s):
            raise OceanFieldError(
                self.path,
                self.names[0],
                f"time {np.datetime_as_string(when, 's')}Z is outside "
                f"the file ({np.datetime_as_string(self.times[0], 's')}Z to "
                f"{np.datetime_as_string(self.times[-1], 's')}Z)",
            )
        return t_s

    def check_point(self, lat: float, lon: float) -> float:
        """The longitude in the file's convention; outside the grid raises OceanFieldError."""
        lon = wrap_lon(lon, self.lon)
        if not (self.lat[0] <= lat <= self.lat[-1] and self.lon[0] <= lon <= self.lon[-1]):
            raise OceanFieldError(
                self.path,
                self.names[0],
                f"position {lat:.4f} N, {lon:.4f} E is outside the "
                f"region read ({self.lat[0]:.3f} to {self.lat[-1]:.3f} N, {self.lon[0]:.3f} to "
                f"{self.lon[-1]:.3f} E)",
            )
        return lon

    # ---- sampling -------------------------------------------------------------------------------
    def sample(self, when: np.datetime64, lat: float, lon: float) -> np.ndarray:
        """(nvar, nz) at one point and time: linear in time, latitude and longitude over the ocean
        corners, the deepest valid level held below."""
        lon = self.check_point(lat, lon)
        point = [lat, lon] if self.t_ref is None else [self.check_time(when), lat, lon]
        out = self._interp(np.array([point]))[0]
        weight = out[self.nvar]
        wet = weight > 1e-9
        if not wet.any():
            raise OceanFieldError(
                self.path, self.names[0], f"is NaN (land) at every grid point around {lat:.4f} N, {lon:.4f} E"
            )
        values = out[: self.nvar] / np.where(wet, weight, 1.0)
        if not wet.all():
            idx = np.where(wet, np.arange(len(wet)), -1)
            idx = np.maximum.accumulate(idx)  # last wet level at or above each level
            first = int(np.argmax(wet))
            idx[idx < 0] = first  # above the shallowest wet level
            values = values[:, idx]
        return values
