"""Ocean environment sources from CF NetCDF files: CMEMS/HYCOM currents and T/S, GEBCO bathymetry.

An `ocean:` block in a scenario's `environment:` names the files (see config/ocean/izu_sample.yaml);
glider_sim.engine.environment.Environment reads it through `attach_ocean`, and the Simulator re-samples
the fields at the vehicle's position and time.
"""

from glider_sim.ocean.field import OceanField, OceanSpec
from glider_sim.ocean.netcdf import OceanFieldError
from glider_sim.ocean.parse import attach_ocean, parse_ocean

__all__ = ["OceanField", "OceanSpec", "OceanFieldError", "attach_ocean", "parse_ocean"]
