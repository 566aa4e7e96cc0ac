"""Issue 16 speed-ups of the flutter solvers keep their answers: inverse iteration = full eigen-solutions."""

import numpy as np
import pytest
from qep_cases import random_qep  # test/flutter helper

from skewwind_ros.bench.flutter import suspension_bridge_12
from skewwind_ros.flutter import FlatPlateDerivatives
from skewwind_ros.flutter import pk as pk_mod
from skewwind_ros.flutter.bridge import DerivativeSE, critical_speed_bridge
from skewwind_ros.flutter.model import qep_newton


def test_qep_newton_finds_the_eigenpair_near_its_start():
    rng = np.random.default_rng(3)
    n, m = 6, 5
    M, C, K, s_true, x_true = random_qep(rng, n, m)
    s0 = s_true * (1 + 0.01 * (1 + 1j))  # 1 % off
    x0 = x_true + 0.05 * rng.normal(size=(m, n))
    sn, xn, ok = qep_newton(M, C, K, s0, x0, tol=1e-13)
    assert ok.all()
    np.testing.assert_allclose(sn, s_true, rtol=1e-11)
    mac = np.abs(np.einsum("mi,mi->m", np.conj(xn), x_true)) ** 2
    np.testing.assert_allclose(mac, 1.0, atol=1e-10)
    res = np.einsum("mij,mj->mi", sn[:, None, None] ** 2 * M + sn[:, None, None] * C + K, xn)
    assert np.abs(res).max() < 1e-9 * np.abs(K).max()


def test_bridge_pk_with_inverse_iteration_equals_full_eigen_solutions(monkeypatch):
    """12-mode bridge, Theodorsen derivatives: the same U_cr, f_cr and damping curves either way."""
    md, B, T, _ = suspension_bridge_12(n_el=20)
    se = DerivativeSE(FlatPlateDerivatives(), B, np.ones(B.size), T, 1.25)
    fast = critical_speed_bridge(md, se, U_max=150.0)
    monkeypatch.setattr(pk_mod, "_NEWTON", False)
    full = critical_speed_bridge(md, se, U_max=150.0)
    assert fast.found and full.found
    assert fast.U_cr == pytest.approx(full.U_cr, rel=1e-9)
    assert fast.f_cr == pytest.approx(full.f_cr, rel=1e-9)
    np.testing.assert_allclose(fast.zeta, full.zeta, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fast.freq, full.freq, rtol=1e-6)
