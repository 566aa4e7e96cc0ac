# A small design study of the default bridge: 3D vs 2D+1D, 5 directions x 3 speeds (docs/studies.md).
study:
  name: demo
  seed: 1
  n_modes: 20
  duration_s: 600.0
  flutter: true
grid:
  bridge: [bjornafjorden_curved_5km]
  U_mps: [20.0, 30.0, 40.0]
  direction_deg: [0.0, 30.0, 60.0, 180.0, 300.0]
  I_u: [0.10]
  approach: [3d, 2d]
turbulence:
  ratio_vw: [0.75, 0.5]
  length_scale_m: [150.0, 50.0, 15.0]
  coherence_decay: [10.0, 6.5, 3.0]
climate:
  sectors:   # four 90-deg sectors around the study directions (an assumed climate, not a measured one)
    - {direction_deg: 0.0, width_deg: 90.0, probability: 0.4, k: 2.0, A_mps: 11.0}
    - {direction_deg: 90.0, width_deg: 90.0, probability: 0.2, k: 2.0, A_mps: 8.0}
    - {direction_deg: 180.0, width_deg: 90.0, probability: 0.3, k: 2.2, A_mps: 10.0}
    - {direction_deg: 270.0, width_deg: 90.0, probability: 0.1, k: 2.0, A_mps: 7.0}
longterm:
  return_period_yr: [50.0, 100.0]
  quantities: [y, z, rx]
