# anemometer node parameters for the default bridge (units in the descriptors: `ros2 param describe`;
# common ones: config/nodes/common.yaml).
anemometer:
  ros__parameters:
    source: simulated           # simulated (design storm) | measured (subscribe /skewwind/anemometer/<id>)
    block_size: 0               # samples per lockstep message (0 = twin.block_size; 1 in nonlinear mode)
    window: 4                   # lockstep blocks in flight
    late_timeout_s: 2.0         # [s] wall time before a late step is reported (WARN)
    gap_timeout_s: 5.0          # [s] wall time before a late step is given up (ERROR, gap) and the run goes on
    expected_nodes: [aero_forces, structure, flutter_monitor]
    duration_s: -1.0            # [s] -1 = spin-up + duration of the twin config, 0 = unbounded
    exit_when_done: false
    per_sample_topics: true     # /skewwind/anemometer/<id> one Vector3Stamped per sample
    per_sample_decimation: 1    # ... of every Nth sample; 1: every sample (these are the sensor stream a
                                #     recorded bag replays as measured input: never decimated by default)
    silent_timeout_s: 1.0       # [s] measured source: silence before a sensor is excluded
    measured_wait_s: 2.0        # [s] measured source, lockstep: wall time to wait for late sensors per block
    sensor_qos: sensor_data     # measured input QoS in live mode: sensor_data | reliable
    reconstruction: average     # measured source: average (immediate) | conditional (conditional simulation)
    conditional_hop_s: 60.0     # [s] conditional stream segment hop (field lags up to 2x this)
    conditional_long_hop_s: 3600.0   # [s] conditional low band: lowest frequency 1/(2x this)
    mean_window_s: 600.0        # [s] measured source: the field's mean wind is over the last 600 s (sliding)
    # plausibility gates (physical limits; sources in skewwind_ros/twin/gates.py, Limits)
    gate_wind_speed_mps: 113.2          # [m/s] total wind speed (highest 3-s gust on record, WMO)
    gate_wind_vertical_mps: 40.0        # [m/s] vertical component
    gate_spike_window_s: 2.0            # [s] spike rule: median/MAD (Hampel) over this sliding window
    gate_spike_k: 8.0                   # [-] robust z-score of a spike
    gate_spike_floor_mps: 10.0          # [m/s] smallest deviation from the window median that is a spike
