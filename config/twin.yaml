# Default twin configuration: the 5 km curved floating bridge in a design storm (skewwind run).
# Schema: skewwind_ros/twin/config.py (docs/twin.md). Degrees only here, labelled _deg. SI units.
twin:
  bridge: bjornafjorden_curved_5km   # config/bridges/<id>.yaml (or a path)
  sample_rate_hz: 20.0               # twin step rate [Hz]
  duration_s: 1200.0                 # analysed storm after spin-up [s] (>= 20 min)
  spinup_s: 300.0                    # discarded spin-up [s] (first period of the bridge ~100 s)
  seed: 1
  block_size: 100                    # samples per lockstep message (5 s at 20 Hz)
  n_modes: 100                       # the first torsional mode of the default bridge is mode ~60 (0.33 Hz)
  aero:
    mode: linear                     # linear: K_AE/C_AE in the structure | nonlinear: per-step feedback
    model: 3d
  flutter:
    warn_margin: 1.5
    error_margin: 1.1
    min_speed_mps: 5.0
    window_s: 600.0
    measured_method: auto          # measured margin's regression (docs/flutter.md "Which regression")

# Design storm (wind package schema, skewwind_ros/wind/config.py). 10-min mean at deck level; N400 spectra.
wind:
  U: 30.0                            # [m/s]
  z_ref_m: 14.0                      # deck level [m]
  profile: uniform
  direction_from_deg: 270.0          # meteorological: from the west, across the mid-span
  inclination_deg: 0.0
  I: [0.14, 0.12, 0.08]
  L_m: [160.0, 40.0, 13.5]
  spectrum: n400
