# state_estimator node parameters (common ones: config/nodes/common.yaml); docs/estimation.md "Node".
state_estimator:
  ros__parameters:
    sensors: ""                 # measured sensor ids, comma-separated ('' = every accelerometer and GNSS)
    virtual_sensors: ""         # id@s_m[@y_m@z_m] comma-separated, e.g. "mid@2500.0" ('' = the measured ones)
    noise_acceleration_mps2: 0.002   # [m/s^2] accelerometer noise std (the sample bag's)
    noise_gnss_m: 0.01          # [m] GNSS noise std (the sample bag's)
    late_s: 1.0                 # [s] a grid row missing a live channel is processed this long after it
    dead_after_s: 5.0           # [s] a channel without a valid sample this long is dead (live again after
                                # as long with good samples); the filter re-solves without it (once per set)
    max_gap_s: 60.0             # [s] a stream gap up to this long is predicted through (longer: the rest)
    mean_tau_s: 600.0           # [s] running mean removed from every channel (gravity, offsets, the static
                                # displacement; the first mode of the default bridge is at 0.01 Hz)
    nis_window_s: 60.0          # [s] sliding window of the normalised-innovation-squared test
    nis_confidence: 0.999       # two-sided confidence of its chi-square band
    nis_tolerance: 0.5          # ... widened to a NIS per degree of freedom outside [1/1.5, 1.5] (model error:
                                # the default bridge's model gives 1.14 on the twin's own data)
    nodes_every: 20             # publish the girder-node table every this many samples (1 s at 20 Hz)
    wind_window_s: 600.0        # [s] window of the anemometers' mean wind
    wind_tolerance_mps: 2.0     # [m/s] re-solve the model (in a worker thread) beyond this mean-speed change
    wind_tolerance_deg: 10.0    # [deg] ... or this mean-direction change
    flush_period_s: 0.1         # [s] wall period of processing completed samples and publishing
    sensor_qos: sensor_data     # measured input QoS in live mode: sensor_data | reliable
    gate_acceleration_mps2: 50.0    # [m/s^2] plausibility gate: a larger |a| is a missing sample (5.1 g)
    gate_displacement_m: 100.0      # [m] plausibility gate of GNSS displacements
