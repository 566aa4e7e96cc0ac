# The FD screening checked by TD runs of the in-process twin: the default bridge, 2 directions x 1 speed,
# each case in FD and TD (docs/studies.md, "TD cases"). The report lists TD / FD with the TD statistical error.
study:
  name: td_check
  seed: 3
  n_modes: 20
  duration_s: 600.0
  flutter: false
  td_duration_s: 1200.0
  td_spinup_s: 300.0
  td_sample_rate_hz: 10.0
  td_aero: linear
grid:
  bridge: [bjornafjorden_curved_5km]
  U_mps: [30.0]
  direction_deg: [0.0, 40.0]
  I_u: [0.10]
  approach: [3d]
  domain: [fd, td]
climate:
  sectors:   # one sector over all directions (an assumed climate; one speed: no long-term value)
    - {direction_deg: 0.0, width_deg: 360.0, probability: 1.0, k: 2.0, A_mps: 10.0}
