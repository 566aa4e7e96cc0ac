# modal_tracker node parameters (common ones: config/nodes/common.yaml); docs/identification.md "Tracking".
# 0 in window_s / hop_s / f_min_hz / f_max_hz: from the twin bridge's model (the rule: windows of 18 first
# periods, hop a sixth; on the default bridge, first period ~100 s: 30 min windows every 5 min).
modal_tracker:
  ros__parameters:
    input: "measured"           # measured: /skewwind/accelerometer/<id> Imu topics (sensor axes); predicted:
                                # the structure node's /skewwind/predicted/sensors table (Gs axes, batched)
    sensors: ""                 # accelerometer ids, comma-separated ('' = the twin bridge's accelerometers)
    axes: "xyz"                 # sensor axes tracked (letters of xyz)
    sample_rate_hz: 0.0         # [Hz] rate of the accelerometer topics (0 = the twin config's sample_rate_hz)
    window_s: 0.0               # [s] window length (0 = 18 first periods of the model, whole minutes, >= 600)
    hop_s: 0.0                  # [s] hop (0 = window_s / 6)
    late_s: 10.0                # [s] a window closes this long after its end (slower topics' last samples;
                                # at 50x replay 10 s of stream are 0.2 s of wall time, two flushes)
    wind_wait_s: 0.0            # [s] a closed window waits at most this long for its wind (stream time past
                                # late_s; 0 = a hop): anemometers may lag the accelerations
    f_min_hz: 0.0               # [Hz] band low end (0 = half the model's first frequency)
    f_max_hz: 0.0               # [Hz] band high end (0 = 1.2 x the model's highest, <= 0.4 x the rate)
    max_order: 40               # largest SSI model order
    max_toeplitz_rows: 600      # cap on channels x block rows (one SVD of that size per SSI run)
    segments: 5                 # segments per window for the uncertainty (docs/identification.md)
    drift_k: 4.0                # drift: beyond this many combined standard uncertainties ...
    drift_min_rel_f: 0.01       # ... and beyond this relative frequency change
    confirm_windows: 3          # drifting windows that re-base a track on its new value
    pair_with_model: true       # pair identified modes with the twin bridge's model modes (MAC + df)
    flush_period_s: 0.1         # [s] wall period of handing samples to the tracker and publishing results
    niceness: 5                 # CPU priority offset of this process (the OMA never delays the twin)
    gate_acceleration_mps2: 50.0        # [m/s^2] plausibility gate: a larger |a| is a gap (dropped, named; 5.1 g)
