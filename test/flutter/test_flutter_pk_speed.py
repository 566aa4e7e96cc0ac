"""Issue 16, p-k solve speed: the leaner p-k path gives the numbers the solver gave before it.

References: the values of ``critical_speed_bridge`` and ``direction_sweep`` on main at d3e6c2e (before the
p-k speed-ups: a converged inverse iteration at every p-k iteration, the refinement started from the
bracket's ends, a fixed-point first frequency step), printed with ``repr``. U_cr and f_cr must agree to
1e-8 relative (the p-k tolerance of the refinement is 1e-8 in frequency; the new path lands within 1e-10),
the damping curves to their own tolerance (1e-5 relative frequency change per p-k point), static
divergence to 1e-10. Independent truth for the table evaluation: scipy's own PCHIP.
"""

import numpy as np
import pytest
from qep_cases import random_qep  # test/flutter helper
from scipy.interpolate import PchipInterpolator

from skewwind_ros import theory
from skewwind_ros.bench import iabse
from skewwind_ros.bench.flutter import suspension_bridge_12
from skewwind_ros.flutter import FlatPlateDerivatives, TabulatedDerivatives
from skewwind_ros.flutter import pk as pk_mod
from skewwind_ros.flutter.bridge import (
    DerivativeSE,
    ModalAero,
    ModalData,
    bridge_section_model,
    critical_speed_bridge,
    quasi_steady_3d,
    select_modes,
)
from skewwind_ros.flutter.derivatives import NAMES, force_power, stacked_derivatives
from skewwind_ros.flutter.model import SectionModel, qep_newton
from skewwind_ros.flutter.sweep import direction_sweep

REL = 1e-8


def _check(r, U_cr, f_cr, U_div, zeta_bracket=None, j=None):
    assert r.found and r.status == "flutter"
    assert r.U_cr == pytest.approx(U_cr, rel=REL)
    assert r.f_cr == pytest.approx(f_cr, rel=REL)
    if np.isnan(U_div):
        assert np.isnan(r.U_div)
    else:
        assert r.U_div == pytest.approx(U_div, rel=1e-10)
    if zeta_bracket is not None:
        # the damping of the critical mode on both sides of the crossing (grid speeds 68.75 and 75 m/s)
        np.testing.assert_allclose(r.zeta[10:12, j], zeta_bracket, rtol=1e-5, atol=1e-7)


@pytest.mark.skipif(not iabse.case_available(), reason=f"IABSE step-2a case not found at {iabse.CASE_FILE}")
def test_iabse_2a_flutter_is_the_solver_s_result_before_the_speed_ups():
    c = iabse.build()
    r = critical_speed_bridge(c.modal_data(), c.self_excited(), U_max=150.0)
    _check(r, 69.77627793552934, 0.2173459602164254, 110.22926334043467,
           [0.0026719008767180094, -0.018721657048199374], 8)
    assert r.kind == "single-mode torsional flutter"
    assert r.K_cr == pytest.approx(0.6067158425550091, rel=REL)


def test_suspension_bridge_flutter_is_the_solver_s_result_before_the_speed_ups(monkeypatch):
    """The 12-mode suspension bridge of ``bench flutter`` row [1], Theodorsen flat-plate derivatives; the
    whole damping curves equal those with the p-k shortcuts off (slope carried, refinement warm start,
    secant extrapolation, convergence constant carried) to the curves' tolerance."""
    md, B, T, _ = suspension_bridge_12()
    se = DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, 1.25)
    r = critical_speed_bridge(md, se, U_max=150.0)
    _check(r, 68.85047609321158, 0.23631716325272456, 78.89715450837208,
           [0.0010674376242766708, -0.06758630822352052], 8)
    assert r.kind == "coupled flutter"
    for flag in ("_SLOPE", "_WARM", "_EXTRAPOLATE", "_RATE"):
        monkeypatch.setattr(pk_mod, flag, False)
    off = critical_speed_bridge(md, se, U_max=150.0)
    assert off.U_cr == pytest.approx(r.U_cr, rel=REL) and off.f_cr == pytest.approx(r.f_cr, rel=REL)
    np.testing.assert_allclose(r.zeta, off.zeta, rtol=1e-4, atol=3e-5)
    np.testing.assert_allclose(r.freq, off.freq, rtol=5e-5)


@pytest.fixture(scope="module")
def default_bridge():
    from skewwind_ros.structure import load_bridge, modal_model

    br = load_bridge()
    mm = modal_model(br, n_modes=100)
    md = ModalData.from_modal_model(mm, select_modes(mm.classes, mm.freqs_hz))
    coeffs = theory.load_coefficients(br.aero_section[0])
    return br, md, coeffs, theory.load_normal_coefficients(br.aero_section[0])


def test_default_bridge_sweep_and_tracked_solve_are_unchanged(default_bridge):
    br, md, coeffs, normal = default_bridge
    sw = direction_sweep(md, br.T_LsGs, br.B, br.H, coeffs, normal, U_max=150.0)
    i = [int(np.flatnonzero(sw.beta_G_deg == b)[0]) for b in (0.0, 45.0, 90.0, 180.0)]
    np.testing.assert_allclose(sw.critical("3D")[i], [72.25777048053232, 92.07222595599455, np.nan,
                                                      72.17892998989693], rtol=REL)
    np.testing.assert_allclose(sw.critical("2D")[i], [71.7153720369628, 85.01926101754644, np.nan,
                                                      71.6363985642582], rtol=REL)
    assert np.nanmin(sw.critical("3D")) == pytest.approx(72.17892998989693, rel=REL)
    assert np.nanmin(sw.critical("2D")) == pytest.approx(71.6363985642582, rel=REL)
    qs = quasi_steady_3d(br.T_LsGs, coeffs, 1.0, 0.0, 0.0, br.B, 1.25)
    r = critical_speed_bridge(md, qs, U_max=150.0)  # tracked p-k, frequency-independent forces
    _check(r, 72.2577181354746, 0.29855216012418684, float("nan"),
           [0.0008761803418611107, -0.0007915579204442807], 16)


@pytest.mark.parametrize("outside", ["quasi-steady", "hold"])
def test_table_evaluation_is_scipy_s_pchip_bit_for_bit(outside):
    """The table's PCHIP (of K X / K^2 X in V_r) evaluated from its coefficients equals scipy's evaluation,
    bit for bit, inside the table, at its points and (held / quasi-steady) outside it; a subset of the 18
    names in any order lands in the right columns."""
    rng = np.random.default_rng(7)
    Vr = np.array([1.0, 2.0, 3.5, 5.0, 8.0, 12.0, 20.0])
    names = ["H1", "A2", "P4", "A3", "H4"]
    vals = {n: rng.normal(size=Vr.size) for n in names}
    tab = TabulatedDerivatives(V_r=Vr, values=vals, outside=outside)
    K = np.concatenate([2 * np.pi / Vr, rng.uniform(2 * np.pi / 30, 2 * np.pi / 0.7, 500)])
    got = tab.stacked(K)
    p = np.array([force_power(n) for n in names], float)
    Y = np.stack([vals[n] for n in names], -1) * (2 * np.pi / Vr[:, None]) ** p
    Vq = np.clip(2 * np.pi / K, Vr[0], Vr[-1])
    X = PchipInterpolator(Vr, Y, axis=0, extrapolate=False)(Vq) / (2 * np.pi / Vq[:, None]) ** p
    if outside == "quasi-steady":
        beyond = (2 * np.pi / K > Vr[-1])[:, None]
        ends = np.array([vals[n][-1] for n in names])
        X = np.where(beyond, ends * (2 * np.pi / K / Vr[-1])[:, None] ** p, X)
    for k, n in enumerate(names):
        np.testing.assert_array_equal(got[:, NAMES.index(n)], X[:, k])
    others = [NAMES.index(n) for n in NAMES if n not in names]
    assert not got[:, others].any()
    assert tab.stacked(0.7).shape == (18,) and tab.stacked(np.full((2, 3), 0.7)).shape == (2, 3, 18)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="K = B omega / U must be finite and > 0"):
            tab.stacked(np.array([0.5, bad]))


def test_stiffness_at_speeds_is_the_stiffness_at_each_speed():
    """The divergence scan's batched K_a equals ``real_matrices`` at each speed (table derivatives: one
    reduced frequency for the girder; quasi-steady forces: frequency independent)."""
    md, B, T, _ = suspension_bridge_12(n_el=20)
    tab = TabulatedDerivatives(V_r=np.array([1.0, 4.0, 10.0, 20.0]),
                               values={"H1": [-0.5, -2.0, -6.0, -12.0], "A2": [0.1, -0.2, -0.6, -1.0],
                                       "A3": [0.05, 0.4, 2.0, 8.0], "H4": [0.2, 0.1, -0.3, -1.0]},
                               outside="quasi-steady")
    lams = np.array([5.0, 30.0, 80.0])
    for se in (DerivativeSE(tab, B, np.ones(B.size), T, 1.25),
               DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, 1.25)):
        aero = ModalAero(md, se)
        many = aero.stiffness_at_speeds(lams, 1e-4)
        for k, lam in enumerate(lams):
            np.testing.assert_allclose(many[k], aero.real_matrices(lam, 1e-4)[2], rtol=1e-12, atol=1e-300)
    # stacked_derivatives of a table is the table's own stacked
    np.testing.assert_array_equal(stacked_derivatives(tab, np.array([0.3, 1.0])), tab.stacked([0.3, 1.0]))


def test_qep_newton_rate_carries_the_convergence_constant_and_keeps_the_answer():
    """With the convergence constant of an earlier solve (``rate``), the eigenpairs near a slightly
    different start are the same eigenpairs (to the tolerance), and the constant is written back."""
    rng = np.random.default_rng(5)
    n, m = 6, 4
    M, C, K, s_true, x_true = random_qep(rng, n, m)
    rate = np.full(m, np.nan)
    s1, x1, ok1 = qep_newton(M, C, K, s_true * (1 + 1e-2), x_true, tol=1e-12, rate=rate)
    assert ok1.all() and np.all(np.isfinite(rate)) and np.all(rate > 0)
    s2, x2, ok2 = qep_newton(M, C, K, s_true * (1 + 1e-7), x_true, tol=1e-10, rate=rate)
    assert ok2.all()
    np.testing.assert_allclose(s1, s_true, rtol=1e-11)
    np.testing.assert_allclose(s2, s_true, rtol=1e-10)


def test_still_air_closed_form_is_the_eigen_solution():
    """Uncoupled DOFs: the closed-form still-air eigenpairs are those of the full eigen-solution (same
    eigenvalues, eigenvectors equal up to phase); coupled or overdamped DOFs take the full solution."""
    md, B, T, _ = suspension_bridge_12(n_el=20)
    model = bridge_section_model(md, DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, 1.25))
    s, X = pk_mod._still_air_eig(model)
    s_ref, X_ref = model.eig(0.0, 1.0)
    np.testing.assert_allclose(np.sort_complex(s), np.sort_complex(s_ref), rtol=1e-12)
    for i in range(s.size):
        j = int(np.argmin(np.abs(s_ref - s[i])))
        assert abs(np.vdot(X[:, i], X_ref[:, j])) == pytest.approx(1.0, abs=1e-10)
    for M, C in ((np.diag([1.0, 2.0]), np.array([[0.1, 0.05], [0.05, 0.2]])),  # coupled damping
                 (np.diag([1.0, 2.0]), np.diag([3.0, 0.1]))):  # first DOF overdamped
        sec = SectionModel(M, C, np.diag([1.0, 4.0]), model.aero, ("a", "b"))
        s2, X2 = pk_mod._still_air_eig(sec)
        s2_ref, X2_ref = sec.eig(0.0, 1.0)
        np.testing.assert_array_equal(s2, s2_ref)
        np.testing.assert_array_equal(X2, X2_ref)
