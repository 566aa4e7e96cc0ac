# flutter_monitor node parameters for the default bridge (common ones: config/nodes/common.yaml).
# The alarm thresholds warn_margin [-], error_margin [-] (<= warn_margin) and min_speed_mps [m/s] default to
# the twin config's flutter section (config/twin.yaml); set them here or with -p to override it.
flutter_monitor:
  ros__parameters:
    recompute_polar: false      # set true at run time to recompute and republish the U_cr polar
    niceness: 5                 # CPU priority offset of this process (margin solves never delay predictions)
    # plausibility gates (physical limits; sources in skewwind_ros/twin/gates.py, Limits)
    gate_wind_speed_mps: 113.2          # [m/s] total wind speed (highest 3-s gust on record, WMO)
    gate_wind_vertical_mps: 40.0        # [m/s] vertical component
    gate_wind_inclination_deg: 30.0     # [deg] |theta_G| of the mean wind
    # measured flutter margin (docs/flutter.md "Measured margin"): OMA windows of the modal tracker
    measured_modes: ""                  # model modes of the critical mode or pair ('' = a 2-mode section model's pair)
    measured_sector_deg: 30.0           # [deg] half width of the direction sector
    measured_min_speed_mps: 5.0         # [m/s] slower windows are left out
    measured_max_windows: 500           # sliding history
    measured_max_age_s: 2592000.0       # [s] 30 days
    measured_level: 0.95                # confidence level of the interval
    measured_rel_tolerance: 0.1         # relative band of the prediction in the agreement test
