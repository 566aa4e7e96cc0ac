# skewwind zenoh bridge (docs/dashboard.md): republishes contract topics to zenoh, read-only.
# No secrets belong here: TLS keys and access-control rules go into the zenoh JSON5 file `zenoh.config_file`.
zenoh_bridge:
  bridge_id: default       # key prefix skewwind/<bridge_id>/...
  raw_topics:              # republished raw (CDR, encoding application/cdr;<ROS type>); [] = none
    - /skewwind/bridge/description
    - /skewwind/anemometer/batch          # batched tables (the twin's default output)
    - /skewwind/predicted/sensors
    - /skewwind/anemometer/*
    - /skewwind/accelerometer/*
    - /skewwind/predicted/accelerometer/*
    - /skewwind/gnss/*
    - /skewwind/predicted/gnss/*
    - /skewwind/flutter/status
    - /skewwind/flutter/polar
    - /skewwind/estimated/sensors         # state_estimator: estimate and std at its virtual sensors
    - /skewwind/flutter/measured_trend    # flutter_monitor: measured damping trend (JSON)
    - /diagnostics
  summaries: true          # JSON summaries under skewwind/<bridge_id>/summary/...
  summary_period_s: 1.0    # decimation of the summaries [s] (only changed summaries are re-sent)
  window_s: 600.0          # 10-minute wind statistics / response standard deviations [s]
  twin_timeout_s: 3.0      # withdraw the alive/twin liveliness token after this much silence [s]
  topic_poll_s: 1.0        # how often new contract topics are looked for [s]
  max_payload_bytes: 1000000
  congestion_control: block  # full zenoh queue: block (nothing lost in lockstep bursts) or drop
  zenoh:
    mode: peer
    listen: [tcp/127.0.0.1:7447]   # loopback only by default; remote peers connect here
    connect: []
    multicast_scouting: false      # off: explicit endpoints work on every network
    config_file: ""                # zenoh JSON5 (TLS certificates, access control) applied first
