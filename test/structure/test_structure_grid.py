"""Converged frequency grids (structure/grid.py) against independent truths: the SDOF closed form and a dense
linear grid on the default bridge; the error estimate; the old linear grid's error shown."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from skewwind_ros.structure import buffeting_response_fd, load_bridge, modal_aero_matrices, modal_model
from skewwind_ros.structure.aeroelastic import wind_element_matrices
from skewwind_ros.structure.grid import cluster_peaks, in_wind_modes, peak_grid, response_grid

U = 30.0


def test_sdof_white_noise_closed_form():
    """One lightly damped mode (zeta = 0.5 %) under white noise: int_0^inf |H|^2 df = 1 / (8 zeta w^3)."""
    mm = modal_model("section_2dof")
    w, z = mm.omega[0], mm.zeta[0]
    assert z == pytest.approx(0.005)
    A = np.zeros((1, 6, 3))
    A[0, 2, 2] = 1.0e4
    S0 = 0.7  # (m/s)^2/Hz
    Wq = mm.bridge.L[0] * mm.phi_mid[0, 2, 0] * A[0, 2, 2]
    res = buffeting_response_fd(mm, A, lambda f: np.full((f.size, 3, 1, 1), S0))  # default grid
    g = res.convergence.grid
    tail = quad(lambda f: 1.0 / ((w**2 - (2 * np.pi * f) ** 2) ** 2 + (2 * z * w * 2 * np.pi * f) ** 2),
                g.f_max, np.inf, limit=200)[0]
    exact = Wq**2 * S0 * (1.0 / (8 * z * w**3) - tail)
    assert len(g) < 60
    err = abs(np.sqrt(res.cov_q[0, 0] / exact) - 1)  # of the std
    assert err < 5e-3
    # the estimate is an upper bound here and says "within 1 %" itself
    est = res.convergence.std_rel_err[0, 2]
    assert err / 2 <= est < 0.01
    # the old linear grid misses the peak (0.5 % damping, 100 points up to 0.5 Hz)
    f_lin = np.linspace(0.001, 0.5, 100)
    r_lin = buffeting_response_fd(mm, A, np.full((f_lin.size, 3, 1, 1), S0), f_lin)
    assert abs(r_lin.cov_q[0, 0] / exact - 1) > 0.2


def _bridge_case(n_modes: int):
    mm = modal_model(load_bridge(), n_modes)
    br = mm.bridge
    wm = wind_element_matrices(br, U, 0.0, 0.0)
    Kae, Cae = modal_aero_matrices(mm, wm.K_AE, wm.C_AE)
    d = np.linalg.norm(br.mid[:, None, :] - br.mid[None, :, :], axis=-1)
    # the uniformly divided arc: d depends on |i - j| only, so the coherence is evaluated on one row (fast)
    k = np.abs(np.arange(br.n_el)[:, None] - np.arange(br.n_el)[None])
    np.testing.assert_allclose(d, d[0][k], atol=1e-6)
    sig, Lx, C = (3.0, 2.4, 1.5), (150.0, 50.0, 15.0), (10.0, 6.5, 3.0)

    def S(f):
        out = np.empty((f.size, 3, br.n_el, br.n_el))
        for c in range(3):
            Sa = sig[c] ** 2 * 4 * Lx[c] / U / (1 + 6 * f * Lx[c] / U) ** (5 / 3)
            out[:, c] = (np.exp(-(C[c] / U) * f[:, None] * d[0][None]) * Sa[:, None])[:, k]
        return out

    return mm, wm.A_b, S, Kae, Cae


@pytest.mark.timeout(240)
def test_default_bridge_grid_matches_a_dense_linear_grid():
    """First 16 modes of the default bridge (first mode 0.0103 Hz, zeta 3 % in wind) up to 0.2 Hz: the default
    grid against the trapezoidal rule on 2001 linear frequencies (spacing below half the narrowest half-width:
    the trapezoidal rule's error on a Lorentzian is then ~exp(-2 pi gamma / h) < 1e-5), independent of the
    grid's mapping; the old 128-point linear grid is far off."""
    mm, A, S, Kae, Cae = _bridge_case(16)
    f_max = 0.2
    f_lin = np.linspace(0.0, f_max, 2001)
    ref = buffeting_response_fd(mm, A, S, f_lin, K_ae=Kae, C_ae=Cae, keep_spectra=False)
    g = response_grid(mm, Kae, Cae, f_max=f_max)
    assert f_lin[1] < g.peaks_gamma_hz.min() / 2
    res = buffeting_response_fd(mm, A, S, g, K_ae=Kae, C_ae=Cae, keep_spectra=False)
    cv = res.convergence
    m = cv.significant
    err_d = np.abs(res.std_nodes / np.where(m, ref.std_nodes, 1.0) - 1)[m]
    err_a = np.abs(res.std_nodes_acc / np.where(m, ref.std_nodes_acc, 1.0) - 1)[m]
    assert err_d.max() < 0.01 and err_a.max() < 0.01
    assert cv.max_err("displacement") < 0.01
    # the estimate is not below the actual error (by more than a factor 2) at the largest stds
    for c in range(6):
        i = int(np.argmax(ref.std_nodes[:, c]))
        assert cv.std_rel_err[i, c] >= 0.5 * abs(res.std_nodes[i, c] / ref.std_nodes[i, c] - 1)
    assert len(g) < 200
    old = buffeting_response_fd(mm, A, S, np.linspace(0.001, f_max, 128), K_ae=Kae, C_ae=Cae,
                                keep_spectra=False)
    assert abs(old.std_nodes[:, 1].max() / ref.std_nodes[:, 1].max() - 1) > 0.1


def test_in_wind_modes_and_peaks():
    mm, A, S, Kae, Cae = _bridge_case(16)
    f, z = in_wind_modes(mm, Kae, Cae)
    assert f.size == 16 and np.all(np.diff(f) >= 0)
    # aerodynamic damping raises the first (lateral) mode from 0.5 % to ~3 %
    assert mm.zeta[0] == pytest.approx(0.005) and 0.02 < z[0] < 0.04
    np.testing.assert_allclose(f[0], mm.freqs_hz[0], rtol=0.01)
    # frequency-dependent terms given as callables equal to the constants give the same roots
    f2, z2 = in_wind_modes(mm, lambda fr: np.broadcast_to(Kae, (fr.size, *Kae.shape)),
                           lambda fr: np.broadcast_to(Cae, (fr.size, *Cae.shape)))
    np.testing.assert_allclose(f2, f, rtol=1e-6)
    np.testing.assert_allclose(z2, z, rtol=1e-4)
    pk, gm = cluster_peaks([0.1, 0.10001, 0.2], [0.01, 0.01, 0.01])
    np.testing.assert_allclose(pk, [0.100005, 0.2])
    g = peak_grid(pk, gm, 0.5)
    assert np.all(np.diff(g.freqs_hz) > 0) and g.freqs_hz[0] > 0 and g.freqs_hz[-1] < 0.5
    np.testing.assert_allclose(g.weights.sum(), 0.5, rtol=1e-3)
    np.testing.assert_allclose(g.weights_check.sum(), 0.5, rtol=3e-2)  # the coarse rule
    assert np.count_nonzero(g.weights_check) == len(g) // 3
    # a smooth integrand is integrated to round-off-ish accuracy
    np.testing.assert_allclose(g.weights @ np.cos(g.freqs_hz), np.sin(0.5), rtol=1e-3)


def test_grid_bad_input():
    with pytest.raises(ValueError, match="f_max"):
        peak_grid([0.1], [0.001], -1.0)
    with pytest.raises(ValueError, match="peaks_hz"):
        peak_grid([np.nan], [0.001], 1.0)
    with pytest.raises(ValueError, match="points_per_peak"):
        peak_grid([0.1], [0.001], 1.0, points_per_peak=0)
    mm = modal_model("section_2dof")
    with pytest.raises(ValueError, match="K_ae"):
        response_grid(mm, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="K_ae"):
        response_grid(mm, lambda f: np.zeros((1, 2, 2)))


def test_frequency_dependent_self_excited_terms_shift_the_grid():
    """A stiffness that grows with frequency, K(f) = kappa f (heave mode): the grid's peak is the
    self-consistent root of (2 pi f)^2 = w0^2 + kappa f, and the FD std with the callable equals the one with
    the constant matrix evaluated at the chunk frequencies."""
    mm = modal_model("section_2dof")
    w0 = mm.omega[0]
    kappa = 0.6 * w0**2 / mm.freqs_hz[0]  # +60 % stiffness at the structural frequency

    def K_of_f(f):
        K = np.zeros((f.size, 2, 2))
        K[:, 0, 0] = kappa * f
        return K

    f_d, _ = in_wind_modes(mm, K_of_f)
    # self-consistent root (damping 0.5 %: the damped frequency is within 1e-5 of the undamped one)
    f_root = (kappa + np.sqrt(kappa**2 + 16 * np.pi**2 * w0**2)) / (8 * np.pi**2)
    np.testing.assert_allclose(f_d[0], f_root, rtol=2e-3)
    assert abs(f_d[0] - mm.freqs_hz[0]) > 10 * mm.zeta[0] * f_root  # far outside the structural peak
    g = response_grid(mm, K_of_f)
    np.testing.assert_allclose(g.peaks_hz[0], f_root, rtol=2e-3)
    A = np.zeros((1, 6, 3))
    A[0, 2, 2] = 1.0e4
    S = lambda f: np.full((f.size, 3, 1, 1), 0.7)  # noqa: E731
    r1 = buffeting_response_fd(mm, A, S, g, K_ae=K_of_f)
    r2 = buffeting_response_fd(mm, A, S, g, K_ae=K_of_f(g.freqs_hz))
    np.testing.assert_allclose(r1.cov_q, r2.cov_q, rtol=1e-12)
    f_lin = np.linspace(0.0, g.f_max, 40001)  # spacing < 1/20 of the half-width
    ref = buffeting_response_fd(mm, A, S(f_lin), f_lin, K_ae=K_of_f(f_lin))
    err = abs(r1.std_nodes[0, 2] / ref.std_nodes[0, 2] - 1)
    assert err < 0.01
    assert r1.convergence.std_rel_err[0, 2] >= err / 2
