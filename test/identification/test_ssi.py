"""SSI-cov, its stabilisation and clustering, and the segment uncertainty, against truths: exact correlations
of a known state-space model, simulated 3-DOF records with known poles, and (when installed) koma-python."""

from __future__ import annotations

import numpy as np
from oma_sim import chain_modes, simulate
import pytest
from scipy.linalg import expm
from scipy.stats import binom
from scipy.stats import t as tdist

from skewwind_ros.identification.oma import identify_modes
from skewwind_ros.identification.ssi import (
    block_toeplitz,
    mac,
    mpc,
    mpd,
    output_correlations,
    poles_from_correlations,
    ssi_cov,
    stabilisation,
)

FS = 40.0
ZETA = np.array([0.02, 0.015, 0.01])
T_S = 300.0  # zeta w T = 169, 355, 342 for the three modes (>= 20)


def test_correlations_and_toeplitz_match_their_definitions():
    rng = np.random.default_rng(1)
    y = rng.standard_normal((500, 3))
    R = output_correlations(y, 7)
    z = y - y.mean(0)
    for k in (0, 3, 7):
        np.testing.assert_allclose(R[k], z[k:].T @ z[:500 - k] / (500 - k), rtol=1e-12)
    T = block_toeplitz(R, 4)
    for r in range(4):
        for c in range(4):
            np.testing.assert_array_equal(T[3 * r:3 * r + 3, 3 * c:3 * c + 3], R[4 + r - c])
    # gaps: only products of finite samples count (the same as computing on the masked record)
    yg = y.copy()
    yg[100:140, 1] = np.nan
    Rg = output_correlations(yg, 2)
    zg = np.where(np.isfinite(yg), yg - np.nanmean(yg, 0), 0.0)
    m = np.isfinite(yg).astype(float)
    np.testing.assert_allclose(Rg[2], (zg[2:].T @ zg[:-2]) / (m[2:].T @ m[:-2]), rtol=1e-12)
    assert np.all(np.isfinite(Rg))


def test_exact_correlations_give_the_eigenvalues_of_the_system():
    """The direct eigenvalue truth: correlations R_k = C A^(k-1) G of a known 2-mode system."""
    f0, z0 = np.array([0.7, 1.9]), np.array([0.03, 0.01])
    w = 2 * np.pi * f0
    Ac = np.zeros((4, 4))
    for j in range(2):
        Ac[2 * j:2 * j + 2, 2 * j:2 * j + 2] = [[0, 1], [-w[j] ** 2, -2 * z0[j] * w[j]]]
    fs = 10.0
    A = expm(Ac / fs)
    rng = np.random.default_rng(0)
    C = rng.standard_normal((3, 4))
    G = rng.standard_normal((4, 3))
    R = np.stack([np.eye(3)] + [C @ np.linalg.matrix_power(A, k - 1) @ G for k in range(1, 20)])
    p = poles_from_correlations(R, fs, 10, [4])
    order = np.argsort(p.f_hz)
    np.testing.assert_allclose(p.f_hz[order], f0, rtol=1e-8)
    np.testing.assert_allclose(p.zeta[order], z0, rtol=1e-6)
    # the shapes are C times the eigenvectors of A: compare by MAC with the true ones
    lam, psi = np.linalg.eig(A)
    true = C @ psi[:, lam.imag > 0]
    assert np.all(mac(true, p.phi).max(axis=1) > 1 - 1e-10)


@pytest.mark.parametrize("seed", range(6))
def test_three_dof_modes_within_the_tolerances(seed):
    f, phi = chain_modes()
    y, ft, zt = simulate(f, ZETA, phi, FS, T_S, seed)
    res = identify_modes(y, FS, max_order=30, segments=5)
    assert len(res.modes) == 3, [m.f_hz for m in res.modes]
    for j, m in enumerate(res.modes):
        assert abs(m.f_hz / ft[j] - 1) <= 0.005
        assert abs(m.zeta / zt[j] - 1) <= 0.25
        assert mac(phi[:, j:j + 1], m.phi[:, None])[0, 0] > 0.99
        assert m.mpc > 0.99 and m.mpd < np.radians(5)
        assert m.n_segments >= 3 and 0 < m.f_std_hz < 0.01 * m.f_hz and 0 < m.zeta_std < m.zeta


@pytest.mark.timeout(300)
def test_stated_uncertainty_covers_the_truth_as_often_as_it_claims():
    """20 seeds x 3 modes: the 95 % t-interval f +- t(0.975, K-1) u covers the true pole as often as 95 %
    claims, within the binomial band (the count may fall below 95 % only by chance: P < 1 %)."""
    f, phi = chain_modes()
    n = hit_f = hit_z = 0
    for seed in range(100, 120):
        y, ft, zt = simulate(f, ZETA, phi, FS, T_S, seed)
        res = identify_modes(y, FS, max_order=30, segments=5)
        for j in range(3):
            m = min(res.modes, key=lambda m: abs(m.f_hz - ft[j]))
            k = tdist.ppf(0.975, m.n_segments - 1)
            n += 1
            hit_f += abs(m.f_hz - ft[j]) <= k * m.f_std_hz
            hit_z += abs(m.zeta - zt[j]) <= k * m.zeta_std
    low = binom.ppf(0.01, n, 0.95)
    assert hit_f >= low and hit_z >= low, (n, hit_f, hit_z, low)


def test_stabilisation_marks_only_poles_that_repeat():
    f, phi = chain_modes()
    y, _ft, _zt = simulate(f, ZETA, phi, FS, 120.0, 3)
    p = stabilisation(ssi_cov(y, FS, 20, range(2, 31, 2)))
    assert p.stable.any() and not p.stable[p.order == 2].any()  # the first order has nothing to repeat
    for k in np.flatnonzero(p.stable):
        prev = np.flatnonzero(p.order == p.orders[np.searchsorted(p.orders, p.order[k]) - 1])
        df = np.abs(p.f_hz[prev] - p.f_hz[k]) / p.f_hz[prev]
        assert (df <= 0.01).any()


def test_mpc_and_mpd_of_real_and_complex_shapes():
    real = np.array([1.0, -0.5, 0.3])
    assert mpc(real)[0] == pytest.approx(1.0) and mpd(real)[0] == pytest.approx(0.0, abs=1e-12)
    # a uniformly rotated real shape is still a normal mode
    assert mpc(real * np.exp(0.7j))[0] == pytest.approx(1.0) and mpd(real * np.exp(0.7j))[0] < 1e-9
    cplx = np.array([1.0, 1j, -1.0, -1j])  # travelling wave: no collinearity
    assert mpc(cplx)[0] == pytest.approx(0.0, abs=1e-12) and mpd(cplx)[0] > np.radians(40)


def test_bad_input_is_named_and_no_mode_is_made_up():
    rng = np.random.default_rng(4)
    f, phi = chain_modes()
    y, _ft, _zt = simulate(f, ZETA, phi, FS, 120.0, 5)
    y = np.column_stack([y, np.full(len(y), np.nan), np.full(len(y), 0.3)])
    y[1000:1400, 0] = np.nan  # a dropout: kept as a gap
    res = identify_modes(y, FS, names=["a", "b", "c", "dead", "flat"], max_order=30)
    assert res.channels == ["a", "b", "c"] and len(res.modes) == 3
    assert any("dead" in d and "dead channel" in d for d in res.diagnostics)
    assert any("flat" in d and "zero variance" in d for d in res.diagnostics)
    assert any(d.startswith("a: 400 missing samples kept as gaps") for d in res.diagnostics)
    # a wrong unit (g read as m/s^2) and a clipped channel are dropped and named; the modes are unchanged
    f, phi = chain_modes()
    y6, ft, _zt = simulate(f, ZETA, np.vstack([phi, phi]), FS, 120.0, 6)
    y6[:, 4] *= 9.81
    lim = np.quantile(np.abs(y6[:, 5]), 0.97)
    y6[:, 5] = np.clip(y6[:, 5], -lim, lim)
    names6 = [f"s{k}/z" for k in range(6)]
    r6 = identify_modes(y6, FS, names=names6, max_order=30, segments=0)
    assert any(d.startswith("s4/z: dropped: RMS") and "wrong unit" in d for d in r6.diagnostics), \
        r6.diagnostics
    assert any(d.startswith("s5/z: dropped: clipped") for d in r6.diagnostics), r6.diagnostics
    assert r6.channels == names6[:4]
    assert not any(d.startswith(("s0/", "s1/", "s2/", "s3/")) for d in r6.diagnostics)
    assert len(r6.modes) == 3 and all(abs(m.f_hz / t - 1) < 0.005 for m, t in zip(r6.modes, ft))
    # white noise has no resonance: no mode, and it is said
    wn = identify_modes(rng.standard_normal((4800, 3)), FS, max_order=30)
    assert wn.modes == [] and any("no stable mode" in d for d in wn.diagnostics)
    with pytest.raises(ValueError, match="too short"):
        identify_modes(y[:100, :3], FS, max_order=30)
    with pytest.raises(ValueError, match="no usable channel"):
        identify_modes(np.full((4800, 2), np.nan), FS)


def test_against_koma_python():
    """koma-python's covssi + find_stable_poles (an independent SSI-cov) finds our modes on the same data.

    koma-python's full install pulls plotting stacks (134 packages); its oma module needs only numpy and
    scipy, so it is installed with ``pip install --no-deps koma-python`` where this test runs."""
    koma = pytest.importorskip("koma.oma", reason="koma-python not installed (pip install --no-deps "
                                                  "koma-python)")
    f, phi = chain_modes()
    y, ft, zt = simulate(f, ZETA, phi, FS, T_S, 7)
    orders = np.arange(2, 32, 2)
    lam, phik, ords = koma.covssi(y, FS, 20, orders, showinfo=False)  # koma compares strings with `is`:
    # its defaults (literals) are used, never strings read from elsewhere
    ls, _ps, _os, _ix = koma.find_stable_poles(lam, phik, ords, 2)  # koma's default criteria
    fk = np.abs(ls) / (2 * np.pi)
    zk = -np.real(ls) / np.abs(ls)
    ours = identify_modes(y, FS, block_rows=20, max_order=30, segments=0)
    assert len(ours.modes) == 3
    for m in ours.modes:
        near = np.abs(fk / m.f_hz - 1) < 0.005
        assert near.sum() >= 2, m.f_hz  # koma finds a stable pole there at several orders
        assert abs(np.median(fk[near]) / m.f_hz - 1) < 0.002
        assert abs(np.median(zk[near]) / m.zeta - 1) < 0.15


def test_against_pyoma2_poles_and_uncertainty(monkeypatch):
    """pyOMA2's SSI-cov (``build_hank`` 'cov', ``SSI_fast``, ``SSI_poles``: an independent implementation,
    installed in CI from requirements/test.txt) on the same record: poles at each of our modes (median f
    within 0.1 %, zeta within 5 %), and its first-order variance propagation (Doehler and Mevel 2013) against
    our jackknife: the geometric mean of the six ratios u_ours / u_pyoma2 within 0.5 .. 2 (measured over
    seeds 7..12: per mode 0.16 .. 3.3, since a 5-block jackknife has 4 degrees of freedom; geometric mean
    1.03)."""
    monkeypatch.setenv("PYOMA_LOG_LEVEL", "WARNING")  # read by pyoma2's import: its INFO lines are noise
    monkeypatch.setenv("PYOMA_DISABLE_MATPLOTLIB_LOGGING", "0")  # and leave matplotlib's logger alone
    pssi = pytest.importorskip("pyoma2.functions.ssi", reason="pyoma-2 not installed (requirements/test.txt)")
    f, phi = chain_modes()
    y, _ft, _zt = simulate(f, ZETA, phi, FS, T_S, 7)
    H, T = pssi.build_hank(y.T, y.T, 20, "cov", calc_unc=True, nb=50)
    Obs, A, C, _G = pssi.SSI_fast(H, 20, 30, step=2)
    Fn, Xi, _Phi, _Lam, Fn_std, Xi_std = pssi.SSI_poles(Obs, A, C, 30, 1 / FS, step=2, HC=True, xi_max=0.1,
                                                        calc_unc=True, H=H, T=T)[:6]
    ours = identify_modes(y, FS, block_rows=20, max_order=30, segments=5)
    assert len(ours.modes) == 3
    ratios = []
    for m in ours.modes:
        near = np.abs(Fn / m.f_hz - 1) < 0.005
        assert near.sum() >= 5, m.f_hz  # pyOMA2 has the pole at several orders
        assert abs(np.nanmedian(Fn[near]) / m.f_hz - 1) < 0.001
        assert abs(np.nanmedian(Xi[near]) / m.zeta - 1) < 0.05
        ratios += [m.f_std_hz / np.nanmedian(Fn_std[near]), m.zeta_std / np.nanmedian(Xi_std[near])]
    gm = float(np.exp(np.mean(np.log(ratios))))
    assert 0.5 <= gm <= 2, ratios
