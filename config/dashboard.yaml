# skewwind dashboard (docs/dashboard.md). Read-only web page; binds loopback unless you change `host`.
# No secrets belong here.
dashboard:
  host: 127.0.0.1          # bind address (IP). Opening it up: set the IP and list the DNS names in allowed_hosts.
  port: 8090               # 0 = any free port (the node prints the URL)
  allowed_hosts: []        # extra Host-header names accepted besides 127.0.0.1 / localhost / [::1]
  max_clients: 16          # concurrent browser event streams
  min_push_interval_s: 0.02  # at most 50 pushes per second to the browsers
  window_s: 600.0          # 10-minute wind statistics and response standard deviations [s]
  stale_after_s: 5.0       # a stream silent this long is greyed out [s]
  max_alarms: 20           # recent-alarm strip length
  source: ros              # ros: local ROS subscriptions; zenoh: a remote zenoh_bridge
  topic_poll_s: 1.0        # source ros: how often new contract topics are looked for [s]
  bridge_id: default       # source zenoh: which bridge's keys (skewwind/<bridge_id>/**)
  zenoh_mode: raw          # source zenoh: raw = decode CDR samples (needs ROS msgs); state = poll the bridge's state
  state_poll_s: 0.5        # zenoh_mode state: poll period [s]
  estimated_sensors: []    # items of /skewwind/estimated/sensors (state_estimator virtual_sensors); [] = its default
  zenoh:                   # source zenoh: explicit endpoints, multicast scouting off
    mode: peer
    connect: []            # e.g. [tcp/127.0.0.1:7447] or [tls/bridge.example.org:7447]
    listen: []
    multicast_scouting: false
    config_file: ""        # zenoh JSON5 file for TLS / access control (docs/dashboard.md, "Deployments")
