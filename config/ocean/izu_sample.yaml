# Ocean fields for a forecast off the Izu ridge around the default watch circle (34.0 N, 139.5 E):
#   glider-sim forecast --mission config/missions/virtual_mooring.yaml --ocean config/ocean/izu_sample.yaml ...
# The same `ocean:` block may sit inside a scenario's or mission's `environment:` instead.
# Both files are SYNTHETIC values in real layouts (make_izu_sample.py says which and how).
ocean:
  start_time: 2025-03-01T00:00:00Z   # UTC at sim t = 0 (forecast --start-time overrides it)
  refresh_s: 300                     # the kernel's profiles are re-sampled at the vehicle every 300 s of sim time
  extent_km: 60                      # the part of the files read: +-60 km about the map origin
  currents:
    file: izu_cmems_sample.nc        # uo/vo found by standard_name; name others with eastward:/northward:
  bathymetry:
    file: izu_gebco_sample.nc        # GEBCO elevation(lat, lon), m, positive up
  # water: {file: izu_cmems_sample.nc}   # thetao/so -> in-situ density through gsw (off here: Tsukuyomi
  #                                      # is ballasted for the mission's constant 1025 kg/m^3)
  current_error:                     # the forecast's perturbation of the current (ignored by single runs)
    std_mps: 0.03                    # [assumption] per component; or from_dives: FILE.csv (the last dives' spread)
    length_km: 25                    # [assumption] spatial decorrelation (mesoscale)
    time_h: 12                       # [assumption] temporal decorrelation
