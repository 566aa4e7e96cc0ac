"""Fast field simulation: target spectra, coherence, std, Gaussianity, seeds, bad input.

Statistical bounds are derived, not tuned: with random phases, the full-record sample variance of point j
is ``sum_k a_k^2 |sum_r L_jr e^{i phi_r}|^2 / 2`` whose variance is ``sum_k a_k^4/4 [(sum_r L_jr^2)^2 -
sum_r L_jr^4]`` (a_k^2 = 2 S_k df); Welch estimates with K segments averaged over m bins have relative std
``~ 1/sqrt(K m)``. Each assertion uses ~4-5 of those standard deviations plus a stated leakage bias.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from skewwind_ros.wind.analysis import coherence_estimate, welch_spectra
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.simulate import FieldSimulator, _apply_interpolated, fft_frequencies, simulate_field

STORM = Storm(U=30.0, I=(0.14, 0.12, 0.08), L=(160.0, 40.0, 13.5), spectrum="n400", sample_rate=10.0)
N_T = 2**15


def _points(n=16, length=600.0, z=50.0):
    x = np.linspace(0, length, n)
    return np.stack([x, 0.02 * x, np.full(n, z) + 0.01 * x], axis=1)


@pytest.fixture(scope="module")
def sim():
    return FieldSimulator(_points(), STORM)


@pytest.fixture(scope="module")
def runs(sim):
    return [sim.simulate(N_T, rng=100 + k) for k in range(24)]


def _predicted_rel_std_of_variance(sim, n_t):
    f = fft_frequencies(n_t, sim.fs)
    df = sim.fs / n_t
    S = sim.target_spectra(f)
    out = np.empty((sim.n_points, 3))
    p = sim.perm  # the simulator factorises in this point order
    for c in range(3):
        L = np.linalg.cholesky(sim.model.coherence(f, c)[:, p][:, :, p])
        a2 = 2 * S[:, p, c] * df
        var = (a2**2 / 4 * (np.sum(L**2, 2) ** 2 - np.sum(L**4, 2))).sum(0)
        out[p, c] = np.sqrt(var) / (a2 / 2).sum(0)
    return out


def test_std_within_two_percent_and_bound_is_meaningful(sim, runs):
    rel_var = _predicted_rel_std_of_variance(sim, N_T)  # (n_p, 3)
    ratio = np.stack([r.uvw.std(axis=0) / r.info["target_std_discrete"] for r in runs])  # (M, n_p, 3)
    M = len(runs)
    # ensemble- and point-averaged std within 2 %; the 1-sigma error of this average is at most
    # max_j(rel_var_j / 2) / sqrt(M) (points fully correlated, worst case): 2 % must be >= 4 of those
    se = rel_var.max(axis=0) / 2 / np.sqrt(M)
    assert np.all(4 * se <= 0.02), se
    np.testing.assert_array_less(np.abs(ratio.mean(axis=(0, 1)) - 1), 0.02)
    # every single point and record within 4.5 of its own predicted standard deviations (+ 0.2 % interp.)
    assert np.all(np.abs(ratio - 1) <= 4.5 * rel_var[None] / 2 + 0.002)


def test_discrete_target_close_to_continuous_sigma(sim, runs):
    r = runs[0]
    lost = 1 - (r.info["target_std_discrete"] / r.mean.sigma) ** 2
    # what is lost is above Nyquist (fraction_above) plus below the first FFT bin (small for 55 min)
    assert np.all(lost >= sim.unresolved_fraction[None] - 1e-3)
    assert np.all(lost <= sim.unresolved_fraction[None] + 0.03)


def test_auto_spectra_match_target(sim, runs):
    nper = 1024
    f, S = welch_spectra(np.concatenate([r.uvw for r in runs[:8]], axis=0), sim.fs, nper)
    target = sim.target_spectra(f)
    K = 8 * N_T / nper
    edges = np.geomspace(0.05, 4.0, 9)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        m = max(1, sel.sum() // 2)  # Hann bins are ~2-correlated
        est = S[sel].mean(axis=0)  # (n_p, 3)
        tgt = target[sel].mean(axis=0)
        bound = 5.0 / np.sqrt(K * m) + 0.03  # 5 sigma + leakage bias allowance
        assert np.all(np.abs(est / tgt - 1) < bound), (lo, hi, np.abs(est / tgt - 1).max(), bound)


def test_coherence_matches_target(sim, runs):
    x = np.concatenate([r.uvw for r in runs[:8]], axis=0)
    nper = 512
    K = x.shape[0] / nper
    for i, j in [(0, 1), (3, 6), (5, 12)]:
        f, co, quad = coherence_estimate(x[:, i], x[:, j], sim.fs, nper)
        target = np.exp(-f[:, None] * sim.model.decay[:, i, j][None])  # (n_f, 3)
        edges = np.geomspace(0.02, 1.0, 6)
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (f >= lo) & (f < hi)
            m = max(1, sel.sum() // 2)
            g = target[sel].mean(axis=0)
            bound = 5.0 * (1 - g**2) / np.sqrt(K * m) + 0.04
            assert np.all(np.abs(co[sel].mean(axis=0) - g) < bound), (i, j, lo, co[sel].mean(0), g)
        assert np.all(np.abs(quad[(f > 0.02) & (f < 1)].mean(axis=0)) < 0.05)  # no quad-spectrum


def test_interpolated_factor_reproduces_coherence(sim):
    """L_int L_int^T vs exact coherence at every fine frequency (the fast path's only approximation)."""
    n_t = 4096
    f = fft_frequencies(n_t, sim.fs)
    fg, Lg, _ = sim.coarse_factors(f[0], f[-1])
    m = sim.n_points
    for c in range(3):
        cols = []
        for j in range(m):
            Z = np.zeros((2, f.size, m))
            Z[0, :, j] = 1.0
            cols.append(_apply_interpolated(fg, Lg[c], f, Z)[0])
        Lint = np.stack(cols, axis=-1)  # (n_f, m, m)
        coh = sim.model.coherence(f, c)[:, sim.perm][:, :, sim.perm]  # factorisation order
        err = np.abs(Lint @ np.swapaxes(Lint, 1, 2) - coh)
        assert err.max() < 2e-3, err.max()
        np.testing.assert_allclose(np.einsum("fij,fij->fi", Lint, Lint), 1.0, atol=1e-12)  # exact autos


def test_gaussian_marginals(sim, runs):
    # decimate by ~the integral time scale of w (S(0) = 9.4 sigma^2 L / U => T = 9.4 L / (4 U) ~ 1 s)
    z = np.concatenate([r.uvw[::20, :, 2] / r.info["target_std_discrete"][None, :, 2] for r in runs[:8]])
    z = z[:, ::5].ravel()  # points 5 apart (~200 m): nearly independent
    assert stats.kstest(z, "norm").pvalue > 1e-3
    n = z.size
    assert abs(stats.skew(z)) < 5 * np.sqrt(6 / n)
    assert abs(stats.kurtosis(z)) < 5 * np.sqrt(24 / n) + 0.02


def test_reproducible_from_seed_and_seeds_differ():
    pts = _points(6)
    a = simulate_field(pts, STORM, n_t=2048, rng=7)
    b = simulate_field(pts, STORM, n_t=2048, rng=np.random.default_rng(7))
    c = simulate_field(pts, STORM, n_t=2048, rng=8)
    np.testing.assert_array_equal(a.uvw, b.uvw)
    assert not np.allclose(a.uvw, c.uvw)
    assert a.uvw.shape == (2048, 6, 3) and np.isclose(a.t[1], 0.1)


def test_quad_spectra_reproduce_frozen_turbulence_delay():
    """With quad-spectra, the along-wind pair's cross-correlation peaks at the Taylor delay dx / U."""
    s = STORM.replace(quad_spectra=True, direction_from=np.radians(180.0), L=(160.0, 40.0, 20.0))
    # Gs X north: a southerly wind blows north = +X; points 30 m apart along X
    pts = np.array([[0.0, 0, 50], [30.0, 0, 50]])
    r = simulate_field(pts, s, n_t=2**16, rng=3)
    u0, u1 = r.uvw[:, 0, 0], r.uvw[:, 1, 0]
    lags = np.arange(-40, 41)
    xc = [np.dot(u0[40:-40], np.roll(u1, -k)[40:-40]) for k in lags]
    assert lags[int(np.argmax(xc))] == round(30.0 / 30.0 * 10)  # 1 s = 10 samples


def test_bad_inputs_named():
    pts = _points(4)
    with pytest.raises(ValueError, match="sample_rate = 0.5 Hz is too low.*w variance"):
        FieldSimulator(pts, STORM, sample_rate=0.5)
    p = pts.copy()
    p[2] = p[0]
    with pytest.raises(ValueError, match="coincident"):
        FieldSimulator(p, STORM)
    with pytest.raises(ValueError, match="sample_rate"):
        FieldSimulator(pts, STORM, sample_rate=float("nan"))
    with pytest.raises(ValueError, match="U = -1"):
        STORM.replace(U=-1.0)
    with pytest.raises(ValueError, match="wind.I"):
        STORM.replace(I=(0.1, float("nan"), 0.1))
    with pytest.raises(ValueError, match="wind.I"):
        STORM.replace(I=(-0.1, 0.1, 0.1))


def test_block_sparse_factors_and_point_order_bookkeeping():
    """Block-sparse products equal dense ones; shuffling the points only relabels the same field."""
    pts = _points(100, length=2000.0)
    shuffle = np.random.default_rng(5).permutation(100)
    sim_s = FieldSimulator(pts[shuffle], STORM)
    f = fft_frequencies(4096, STORM.sample_rate)
    fg, ops, _ = sim_s._coarse_ops(f[0], f[-1])
    p = sim_s.perm
    L_full = np.linalg.cholesky(sim_s.model.coherence(fg, 0)[:, p][:, :, p])  # dense, nothing dropped
    blocks = [g for g, o in enumerate(ops[0]) if o.kind == "blocks"]
    assert blocks, "the block-sparse path must be exercised"
    Z = np.random.default_rng(0).standard_normal((2, 7, 100))
    for g in blocks:
        o = ops[0][g]
        np.testing.assert_allclose(o.apply(Z), Z @ L_full[g].T, rtol=0, atol=100 * 1e-10 * np.abs(Z).max())
        np.testing.assert_allclose(o.L, L_full[g], rtol=0, atol=1e-10)
    a = FieldSimulator(pts, STORM).simulate(4096, rng=3).uvw
    b = sim_s.simulate(4096, rng=3).uvw
    np.testing.assert_allclose(b, a[:, shuffle], rtol=0, atol=1e-12)


def test_inhomogeneous_wind_field_follows_local_targets(tmp_path):
    """Speeds and directions varying along the bridge: every point gets its own target std and spectrum."""
    csv = tmp_path / "wind.csv"
    csv.write_text("X_m,Y_m,U_mps,direction_from_deg\n0,0,20,250\n600,0,35,280\n")
    s = STORM.replace(inhomogeneous_csv=str(csv))
    sim = FieldSimulator(_points(12), s)
    assert np.ptp(sim.mean.U) > 10 and np.ptp(sim.mean.direction_from) > 0.4
    runs = [sim.simulate(N_T, rng=k) for k in range(6)]
    ratio = np.stack([r.uvw.std(axis=0) / r.info["target_std_discrete"] for r in runs]).mean(axis=0)
    np.testing.assert_allclose(runs[0].info["target_std_discrete"] / runs[0].mean.sigma, 1, atol=0.08)
    # per point, 6 records: relative std of the std ~ 2.3 % / sqrt(6) ~ 1 % (u, worst case): 4 sigma
    np.testing.assert_array_less(np.abs(ratio - 1), 0.04)


def test_float32_output_and_the_coefficient_path_agree():
    """simulate(dtype=float32) is the float64 field rounded once; irfft of coefficients() (the streaming
    path) is the same field as simulate() from the same seed."""
    pts = _points(30)
    sim = FieldSimulator(pts, STORM)
    a = sim.simulate(3000, rng=4).uvw
    b = sim.simulate(3000, rng=4, dtype=np.float32).uvw
    assert b.dtype == np.float32
    np.testing.assert_array_equal(b, a.astype(np.float32))
    coef, _ = sim.coefficients(3000, np.random.default_rng(4))
    np.testing.assert_allclose(np.fft.irfft(coef, n=3000, axis=0), a, rtol=0, atol=1e-12)
