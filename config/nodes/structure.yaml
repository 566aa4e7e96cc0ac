# structure node parameters for the default bridge (common ones: config/nodes/common.yaml).
structure:
  ros__parameters:
    per_sample_topics: true     # /skewwind/predicted/{accelerometer,gnss}/<id>, one sample per message
    per_sample_decimation: 5    # ... of every 5th sample (4 Hz at 20 Hz: plotting; the batched tables hold all)
    nodes_decimation: 1         # publish /skewwind/predicted/nodes every N-th block (0 = never)
    latency_warn_s: 0.050       # [s] live: WARN when the p99 sample -> prediction age (60 s) exceeds the machine
                                # floor by this (the pipeline's own work: 3 hops, BENCHMARKS.md ## twin)
    gather_rows: true           # lockstep: gather one-step results into blocks of twin.block_size
    latency_floor_s: 0.0        # [s] live: the site's machine floor of the latency (0 = measured by the node)
    # plausibility gates (physical limits; sources in skewwind_ros/twin/gates.py, Limits)
    gate_force_npm: 2.0e+6              # [N/m] each force component per unit length: never integrated beyond
    gate_moment_nmpm: 1.0e+8            # [N m/m] each moment component per unit length
    gate_acceleration_mps2: 50.0        # [m/s^2] predicted dynamic acceleration (5.1 g)
    gate_displacement_m: 100.0          # [m] predicted total displacement
