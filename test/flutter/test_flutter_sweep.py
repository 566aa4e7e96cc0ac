"""Direction sweep: cosine-rule closed form of the 2D approach, symmetry, 3D = 2D at normal wind, polar."""

import numpy as np
import pytest
from test_flutter_bridge import B_, eye_frames, girder

from skewwind_ros import theory
from skewwind_ros.flutter.bridge import (
    ModalData,
    critical_speed_bridge,
    critical_speed_fast,
    quasi_steady_3d,
    select_modes,
)
from skewwind_ros.flutter.sweep import direction_sweep

H_ = 4.0


@pytest.fixture(scope="module")
def straight():
    md, n = girder(vert=((1, 0.15), (2, 0.3)), tors=((1, 0.45), (2, 0.9)), zeta=0.005)
    return md, n


def test_flutter_sweep_2d_is_the_cosine_rule_and_3d_is_not(straight):
    """Modes with only z/rx motion: every 2D self-excited force comes from the normal component U cos(beta),
    so U_cr(beta) = U_cr(0) / cos(beta) and U_div likewise (the classical cosine rule). The 3D approach with
    C(beta, theta) = C(0, theta) cos^2(beta) of the same section agrees at beta = 0 but not under skew wind: a
    deck rotation changes the 3D inclination by rx cos(beta), the normal-wind angle by rx (the skew-wind
    paper's point that the 2D projection is not the 3D theory)."""
    md, n = straight
    betas = np.array([0.0, 15.0, 30.0, 45.0, 60.0, -30.0, 150.0, 210.0])
    normal = theory.example_box_girder_normal()
    cosine_3d = theory.CosineRuleCoefficients(normal, B_, H_)  # the same section as a 3D C(beta, theta)
    sw = direction_sweep(
        md, eye_frames(n), B_, H_, cosine_3d, normal, beta_G_deg=betas, U_max=400.0, xtol=1e-9
    )
    c = np.abs(np.cos(np.deg2rad(betas)))
    np.testing.assert_allclose(sw.U_flutter["2D"], sw.U_flutter["2D"][0] / c, rtol=1e-6)
    fin = np.isfinite(sw.U_div["2D"])
    np.testing.assert_allclose(sw.U_div["2D"][fin], sw.U_div["2D"][0] / c[fin], rtol=1e-6)
    assert sw.U_flutter["3D"][0] == pytest.approx(sw.U_flutter["2D"][0], rel=1e-6)
    assert abs(sw.U_flutter["3D"][2] / sw.U_flutter["2D"][2] - 1) > 0.02
    # mirror symmetry of a straight girder: beta and -beta (and 180 -/+ beta for the symmetric section)
    assert sw.U_flutter["3D"][5] == pytest.approx(sw.U_flutter["3D"][2], rel=1e-9)
    assert sw.U_flutter["3D"][6] == pytest.approx(sw.U_flutter["3D"][2], rel=1e-6)
    assert sw.U_flutter["3D"][7] == pytest.approx(sw.U_flutter["3D"][2], rel=1e-6)
    np.testing.assert_allclose(sw.critical("2D"), np.fmin(sw.U_flutter["2D"], sw.U_div["2D"]))


def test_flutter_sweep_fast_solver_equals_tracked_pk(straight):
    md, n = straight
    se = quasi_steady_3d(eye_frames(n), theory.example_box_girder_model(), 1.0, np.deg2rad(25.0), 0.0, B_)
    a = critical_speed_fast(md, se, U_max=300.0, xtol=1e-10)
    b = critical_speed_bridge(md, se, U_max=300.0, n_speeds=60, tol=1e-10)
    assert a.found and b.found
    assert a.U_cr == pytest.approx(b.U_cr, rel=1e-7)
    assert a.f_cr == pytest.approx(b.f_cr, rel=1e-7)
    assert a.U_div == pytest.approx(b.U_div, rel=1e-6)


def test_flutter_sweep_default_bridge_mirror_symmetry_and_polar(tmp_path):
    """The curved default bridge is symmetric about its mid-span plane: U_cr(beta_G) = U_cr(-beta_G)."""
    from skewwind_ros.structure import load_bridge, modal_model

    br = load_bridge()
    mm = modal_model(br, n_modes=90)
    md = ModalData.from_modal_model(mm, select_modes(mm.classes, mm.freqs_hz))
    coeffs = theory.load_coefficients(br.aero_section[0])
    normal = theory.load_normal_coefficients(br.aero_section[0])
    sw = direction_sweep(
        md, br.T_LsGs, br.B, br.H, coeffs, normal, beta_G_deg=[-40.0, 0.0, 40.0], U_max=150.0
    )
    for a in ("3D", "2D"):
        assert np.isfinite(sw.critical(a)).all()
        assert sw.critical(a)[0] == pytest.approx(sw.critical(a)[2], rel=1e-5)
    png = tmp_path / "polar.png"
    sw.plot_polar(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "beta_G" in sw.table().splitlines()[0]


def test_flutter_sweep_bad_input(straight):
    md, n = straight
    with pytest.raises(ValueError, match="coeffs .*and/or normal"):
        direction_sweep(md, eye_frames(n), B_)
    with pytest.raises(ValueError, match="needs the deck depth H"):
        direction_sweep(md, eye_frames(n), B_, normal=theory.example_box_girder_normal())
    with pytest.raises(ValueError, match="beta_G_deg"):
        direction_sweep(md, eye_frames(n), B_, coeffs=theory.example_box_girder_model(), beta_G_deg=[np.nan])


def test_flutter_sweep_equals_one_fast_solve_per_direction_and_reuses_mirror_images(monkeypatch):
    """The batched sweep gives each direction's critical_speed_fast result; on the symmetric default bridge
    the mirror image of a direction (K1' = S K1 S, C1' = S C1 S) is not solved again."""
    from skewwind_ros.flutter import bridge, sweep
    from skewwind_ros.structure import load_bridge, modal_model

    br = load_bridge()
    mm = modal_model(br, n_modes=90)
    md = ModalData.from_modal_model(mm, select_modes(mm.classes, mm.freqs_hz))
    coeffs = theory.load_coefficients(br.aero_section[0])
    betas = np.array([-40.0, 0.0, 40.0, 65.0])
    solves = []
    fast = bridge.fast_from_modal
    monkeypatch.setattr(sweep, "fast_from_modal", lambda *a, **k: solves.append(1) or fast(*a, **k))
    sw = direction_sweep(md, br.T_LsGs, br.B, coeffs=coeffs, beta_G_deg=betas, U_max=150.0)
    assert len(solves) == 3  # 40 deg is the mirror image of -40 deg
    assert sw.solved == {"3D": 3}
    every = direction_sweep(md, br.T_LsGs, br.B, coeffs=coeffs, beta_G_deg=betas, U_max=150.0,
                            reuse_mirror=False)
    assert len(solves) == 7 and every.solved == {"3D": 4}
    np.testing.assert_allclose(every.U_flutter["3D"], sw.U_flutter["3D"], rtol=1e-8)
    # the directions stacked in blocks (memory bound) give the same numbers
    monkeypatch.setattr(sweep, "STACK_ELEMENTS", 2 * br.n_el)
    blocks = direction_sweep(md, br.T_LsGs, br.B, coeffs=coeffs, beta_G_deg=betas, U_max=150.0)
    np.testing.assert_array_equal(blocks.U_flutter["3D"], sw.U_flutter["3D"])
    assert sw.U_flutter["3D"][2] == sw.U_flutter["3D"][0]
    for i, b in enumerate(betas):
        se = quasi_steady_3d(br.T_LsGs, coeffs, 1.0, np.deg2rad(b), 0.0, br.B)
        r = critical_speed_fast(md, se, U_max=150.0, n_speeds=12, xtol=1e-5)
        # bit for bit where solved; the mirror image within what its own solve gives (1e-10 measured)
        assert sw.U_flutter["3D"][i] == pytest.approx(r.U_cr, rel=0 if i != 2 else 1e-8)
        assert sw.f_cr["3D"][i] == pytest.approx(r.f_cr, rel=0 if i != 2 else 1e-8)
        assert sw.kind["3D"][i] == r.kind


def test_flutter_sweep_mirror_check_needs_a_sign_similarity():
    from skewwind_ros.flutter.sweep import _mirror_sources

    rng = np.random.default_rng(5)
    K, C = rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    s = np.array([1.0, -1.0, 1.0, 1.0, -1.0, -1.0])
    ss = s[:, None] * s[None, :]
    Kp = K.copy()
    Kp[2, 4] *= -1.0  # same magnitudes, but no diagonal S maps K to it
    Ks = np.stack([K, ss * K, Kp, 1.01 * K])
    Cs = np.stack([C, ss * C, C, C])
    np.testing.assert_array_equal(_mirror_sources(Ks, Cs), [-1, 0, -1, -1])
