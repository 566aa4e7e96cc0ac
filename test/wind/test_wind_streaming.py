"""Streaming: exact power complementarity, statistics at internal joins equal those inside, no jumps,
block-size invariance, target spectra. A naive concatenation of independent blocks fails the same checks."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.wind.analysis import welch_spectra
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.simulate import FieldSimulator
from skewwind_ros.wind.streaming import LowBand, WindStream, sine_window, taper

STORM = Storm(U=30.0, I=(0.14, 0.12, 0.08), L=(160.0, 40.0, 13.5), sample_rate=10.0, seed=11)
# 16 points 20 km apart: independent realisations of the same process (ensemble for the statistics)
PTS = np.stack([np.arange(16) * 20000.0, np.zeros(16), np.full(16, 50.0)], axis=1)
HOP_S = 20.0
N_HOPS = 400


@pytest.fixture(scope="module")
def stream_data():
    s = WindStream(PTS, STORM, hop_s=HOP_S)
    y = s.next_block(N_HOPS * s.B)
    return s, y


def test_window_is_power_complementary_exactly():
    for B in (8, 200, 6000):
        w = sine_window(B)
        np.testing.assert_allclose(w[:B] ** 2 + w[B:] ** 2, 1.0, atol=1e-15)


def test_taper_is_power_complementary_exactly():
    for V in (4, 150, 1500):
        rise, fall = taper(V)
        np.testing.assert_allclose(rise**2 + fall**2, 1.0, atol=1e-15)
        assert rise[0] <= np.pi / (4 * V) and fall[-1] <= np.pi / (4 * V)


def _phase_stats(y, B, near_phases, join_phases, mid_phase, half=10):
    """Variance near given hop phases vs mid-flat, and mean-square increments at join phases vs everywhere."""
    n = (y.shape[0] // B) * B
    ph = np.arange(n) % B
    near = np.zeros(n, dtype=bool)
    for p in near_phases:
        near |= np.abs(((ph - p + B // 2) % B) - B // 2) < half
    mid = np.abs(ph - mid_phase) < half
    var_ratio = np.mean(y[:n][near] ** 2, axis=(0, 1)) / np.mean(y[:n][mid] ** 2, axis=(0, 1))
    d = np.diff(y[:n], axis=0)
    at_join = np.isin(np.arange(1, n) % B, join_phases)
    inc_ratio = np.mean(d[at_join] ** 2, axis=(0, 1)) / np.mean(d ** 2, axis=(0, 1))
    return var_ratio, inc_ratio, int(at_join.sum())


def test_statistics_at_joins_equal_inside(stream_data):
    s, y = stream_data
    B, V = s.B, s.V
    # segment starts at hop phase 0, previous segment ends at phase V, both mixed equally at V/2
    var_ratio, inc_ratio, n_joins = _phase_stats(y, B, [0, V // 2, V], [0, V], (V + B) // 2)
    n_pts = PTS.shape[0]
    # variance bins: 20 samples per hop ~ >= 1 independent sample per hop and point (T_int(u) ~ 9 s,
    # so count one): relative std sqrt(2 / (N_HOPS n_pts)) for each bin, ratio of two bins sqrt(2) more
    se_var = np.sqrt(2.0) * np.sqrt(2.0 / (N_HOPS * n_pts))
    assert np.all(np.abs(var_ratio - 1) < 5 * se_var), (var_ratio, se_var)
    # increments across joins: one per join and point, independent -> chi2 relative std sqrt(2 / n)
    se_inc = np.sqrt(2.0 / (n_joins * n_pts))
    assert np.all(np.abs(inc_ratio - 1) < 5 * se_inc), (inc_ratio, se_inc)


def test_naive_block_concatenation_fails_the_same_checks():
    """Control: independent blocks glued end to end jump at every join (the test can fail)."""
    sim = FieldSimulator(PTS, STORM)
    B = int(HOP_S * sim.fs)
    y = np.concatenate([sim.simulate(B, rng=k).uvw for k in range(100)])
    _, inc_ratio, _ = _phase_stats(y, B, [0], [0], B // 2)
    assert np.all(inc_ratio > 3.0), inc_ratio


def test_target_variance_and_spectra(stream_data):
    s, y = stream_data
    sig = s.target_std()  # band-limited target over both frequency grids
    full = s.sim.simulate(2**16, rng=0).info["target_std_discrete"]
    # the low band restores the long-record variance, up to the midpoint rule of the main band's coarse
    # first bins (df = 1/(2 hop) = 1/40 Hz here; 1/600 Hz with the default hop)
    np.testing.assert_allclose(sig, full, rtol=0.02)
    ratio = y.std(axis=0) / sig
    # 8000 s per point, 16 independent points; T_int(u) ~ 9 s: relative std of the pooled std ~ 0.4 %
    np.testing.assert_array_less(np.abs(ratio.mean(axis=0) - 1), 0.02)
    f, S = welch_spectra(y, s.fs, 512)
    tgt = s.sim.target_spectra(f)
    K = y.shape[0] / 512
    edges = np.geomspace(0.1, 4.0, 7)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (f >= lo) & (f < hi)
        est = S[sel].mean(axis=(0, 1))
        t = tgt[sel].mean(axis=(0, 1))
        m = max(1, sel.sum() // 2)
        assert np.all(np.abs(est / t - 1) < 5 / np.sqrt(K * m * PTS.shape[0]) + 0.05), (lo, est / t)


def test_block_size_invariance_and_seed():
    a = WindStream(PTS[:3], STORM, hop_s=5.0)
    b = WindStream(PTS[:3], STORM, hop_s=5.0)
    one = a.next_block(523)
    parts = np.concatenate([b.next_block(k) for k in (1, 0, 37, 100, 49, 200, 136)])
    np.testing.assert_allclose(parts, one, rtol=0, atol=1e-12)
    assert b.samples_emitted == 523 and np.isclose(b.time, 52.3)
    c = WindStream(PTS[:3], STORM, hop_s=5.0, rng=99)
    assert not np.allclose(c.next_block(523), one)
    with pytest.raises(ValueError, match="n_samples"):
        a.next_block(-1)
    with pytest.raises(ValueError, match="hop_s"):
        WindStream(PTS[:3], STORM, hop_s=0.0)


def test_hops_made_ahead_give_the_same_stream_bit_for_bit():
    """``ahead``: the hops made in a background thread are the inline stream's, whatever the depth, the
    block sizes, a ``close`` midway (the hops already made are used first, then inline) or ``ahead_until``
    (no hop made ahead past it; asked for anyway, made inline)."""
    ref = WindStream(PTS[:3], STORM, hop_s=5.0).next_block(523)
    for depth in (1, 2, 3):
        s = WindStream(PTS[:3], STORM, hop_s=5.0, ahead=depth)
        parts = [s.next_block(k) for k in (1, 0, 37, 100, 49)]
        s.close()
        assert s._ahead is None
        parts.append(s.next_block(523 - 187))
        assert np.array_equal(np.concatenate(parts), ref)
    s = WindStream(PTS[:3], STORM, hop_s=5.0, ahead=1)
    s.ahead_until = 100  # hop 0 (samples 0..49) inline at construction, hop 1 by the worker, no hop 2 ahead
    s._ahead[0].join(timeout=30.0)
    assert not s._ahead[0].is_alive() and s._hop_index <= 2
    assert np.array_equal(np.concatenate([s.next_block(k) for k in (99, 1, 423)]), ref)
    assert s._ahead is None


def test_a_failed_hop_ahead_is_raised_to_the_caller():
    s = WindStream(PTS[:3], STORM, hop_s=5.0, ahead=1)
    s.close()
    made = len(s._ahead_left)  # the hops made before close() are still handed out first

    def broken():
        raise RuntimeError("hop failed in the worker")

    s._hop = broken
    s._start_ahead(1)
    assert s.next_block(made * s.B).shape == (made * s.B, 3, 3)
    with pytest.raises(RuntimeError, match="in the worker"):
        s.next_block(1)
    assert s._ahead is None  # no worker left behind


def test_an_abandoned_stream_is_freed_and_its_worker_ends():
    """The worker holds the stream only while it makes a hop: a stream nobody uses any more (never closed)
    is freed, with its hops, and the worker thread ends by itself."""
    import gc
    import weakref

    s = WindStream(PTS[:3], STORM, hop_s=5.0, ahead=1)
    s.next_block(10)
    ref, th = weakref.ref(s), s._ahead[0]
    del s
    gc.collect()
    th.join(timeout=30.0)
    assert ref() is None and not th.is_alive()


def test_low_band_is_the_windowed_cosine_sum_whatever_the_chunks():
    """LowBand.evaluate against a direct sum over segments and harmonics written here (module doc):
    y[t] = sum_m sin(pi (tau + 1/2) / (2 B_L)) sum_k Re(A_mk exp(2 pi i f_k tau / fs)), tau = t - (m - 1) B_L;
    the values do not depend on the row chunk or the split of samples into calls (bit-identical with this
    machine's OpenBLAS; checked to 1e-14 so another BLAS's edge kernels cannot fail it)."""
    sim = FieldSimulator(PTS[:3], STORM)
    make = lambda: LowBand(sim, 200, 100.0, np.random.default_rng(5))  # noqa: E731  B_L = 1000 samples
    ref_lb = make()
    assert ref_lb.K == 4
    amps = [ref_lb._segment_amplitudes(m).copy() for m in range(5)]
    t = np.arange(3500)
    want = np.zeros((t.size, 3, 3))
    for m, A in enumerate(amps):
        tau = t - (m - 1) * ref_lb.BL
        inside = (tau >= 0) & (tau < 2 * ref_lb.BL)
        w = np.where(inside, np.sin(np.pi * (tau + 0.5) / (2 * ref_lb.BL)), 0.0)
        for k, f in enumerate(ref_lb.f):
            ph = 2 * np.pi * f * tau / sim.fs
            c, si = np.cos(ph)[:, None, None], np.sin(ph)[:, None, None]
            want += w[:, None, None] * (A[k].real * c - A[k].imag * si)
    got = make().evaluate(0, t.size)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    small = make().evaluate(0, t.size, rows=7)
    lb = make()
    cuts = [(0, 0), (0, 999), (999, 1001), (1001, 3500)]  # an empty call, across segment edges
    split = np.concatenate([lb.evaluate(a, b - a, rows=33) for a, b in cuts])
    for other in (small, split):
        np.testing.assert_allclose(other, got, rtol=0, atol=1e-14 * np.abs(got).max())
