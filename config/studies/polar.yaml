# sigma versus direction of the default bridge, 3D vs 2D+1D: 36 directions x 2 speeds (docs/studies.md figure).
study:
  name: polar
  seed: 1
  n_modes: 20
  duration_s: 600.0
  flutter: false
grid:
  bridge: [bjornafjorden_curved_5km]
  U_mps: [25.0, 35.0]
  direction_deg: [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0, 110.0, 120.0, 130.0, 140.0,
                  150.0, 160.0, 170.0, 180.0, 190.0, 200.0, 210.0, 220.0, 230.0, 240.0, 250.0, 260.0, 270.0,
                  280.0, 290.0, 300.0, 310.0, 320.0, 330.0, 340.0, 350.0]
  I_u: [0.10]
  approach: [3d, 2d]
climate:
  sectors:   # an assumed climate (twelve 30-deg sectors, the prevailing wind from 180-240 deg)
    - {direction_deg: 0.0, width_deg: 30.0, probability: 0.06, k: 2.0, A_mps: 8.0}
    - {direction_deg: 30.0, width_deg: 30.0, probability: 0.05, k: 2.0, A_mps: 7.5}
    - {direction_deg: 60.0, width_deg: 30.0, probability: 0.05, k: 2.0, A_mps: 7.0}
    - {direction_deg: 90.0, width_deg: 30.0, probability: 0.05, k: 2.0, A_mps: 7.0}
    - {direction_deg: 120.0, width_deg: 30.0, probability: 0.07, k: 2.0, A_mps: 8.0}
    - {direction_deg: 150.0, width_deg: 30.0, probability: 0.10, k: 2.1, A_mps: 9.5}
    - {direction_deg: 180.0, width_deg: 30.0, probability: 0.16, k: 2.2, A_mps: 11.0}
    - {direction_deg: 210.0, width_deg: 30.0, probability: 0.15, k: 2.2, A_mps: 11.5}
    - {direction_deg: 240.0, width_deg: 30.0, probability: 0.10, k: 2.1, A_mps: 10.0}
    - {direction_deg: 270.0, width_deg: 30.0, probability: 0.08, k: 2.0, A_mps: 9.0}
    - {direction_deg: 300.0, width_deg: 30.0, probability: 0.07, k: 2.0, A_mps: 8.5}
    - {direction_deg: 330.0, width_deg: 30.0, probability: 0.06, k: 2.0, A_mps: 8.0}
longterm:
  return_period_yr: [50.0, 100.0]
