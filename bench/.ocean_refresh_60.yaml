ocean:
  bathymetry:
    file: /work/wt-i25a/config/ocean/izu_gebco_sample.nc
  current_error:
    length_km: 25
    std_mps: 0.03
    time_h: 12
  currents:
    file: /work/wt-i25a/config/ocean/izu_cmems_sample.nc
  extent_km: 60
  refresh_s: 60.0
  start_time: 2025-03-01 00:00:00+00:00
