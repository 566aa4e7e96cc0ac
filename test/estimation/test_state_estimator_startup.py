"""The streaming estimator's start (and restart after a reset): the running mean is the plain average of
the samples until it spans ``mean_tau_s``, and a cold state starts from the stationary prior updated with
the sample, not from zero (ROS-free; docs/estimation.md "Start-up and resets": on the default bridge at 20 Hz
the old start reset the state for 15 % of the samples of a twin-made bag)."""

from __future__ import annotations

from estimation_draw import small_streaming_model
import numpy as np
import scipy.linalg as sla

from skewwind_ros.estimation.stream import StreamingEstimator


def _prior_update(model, y):
    """x = P0 H^T (H P0 H^T + R)^-1 y with P0 the stationary covariance (solved here, independently)."""
    Phi, Qd = model.discrete
    P0 = sla.solve_discrete_lyapunov(Phi, Qd)
    H = model.H
    return P0 @ H.T @ np.linalg.solve(H @ P0 @ H.T + np.diag(model.R), y)


def test_the_running_mean_is_the_plain_average_until_it_spans_mean_tau_s():
    model = small_streaming_model()
    est = StreamingEstimator(model, mean_tau_s=600.0)
    rng = np.random.default_rng(1)
    m = len(model.channels)
    offset = np.linspace(-2.0, 2.0, m)
    ys = offset + rng.normal(size=(200, m))  # 10 s of samples, far below mean_tau_s
    ys[50:60, 0] = np.nan  # a gap: the average is over the samples that came
    for y in ys:
        est.step(y)
    np.testing.assert_allclose(est.mean, np.nanmean(ys, axis=0), rtol=1e-12, atol=1e-12)
    # beyond mean_tau_s of samples: the exponential mean of the time constant
    est2 = StreamingEstimator(model, mean_tau_s=1.0)  # 20 samples
    for _ in range(40):
        est2.step(np.zeros(m))
    est2.step(np.ones(m))
    np.testing.assert_allclose(est2.mean, 0.05)


def test_a_cold_state_starts_from_the_prior_updated_with_the_sample():
    model = small_streaming_model()
    m = len(model.channels)
    sd = np.sqrt(np.maximum(np.diag(model.H @ model.prior_covariance() @ model.H.T), 0.0)) + 1e-3
    y = np.random.default_rng(2).normal(size=m) * sd
    est = StreamingEstimator(model, mean_tau_s=0.0)
    x, st = est.step(y)  # the first sample
    assert st.ok
    np.testing.assert_allclose(x, _prior_update(model, y), rtol=1e-8, atol=1e-12)
    x2, _ = est.step(y)  # then the steady-state filter
    np.testing.assert_allclose(x2, model.discrete[0] @ x + est.kf.gain_for(~est.dead).K
                               @ (y - est.kf.gain_for(~est.dead).HPhi @ x), rtol=1e-10, atol=1e-12)
    x3, st3 = est.step(np.full(m, 1e12))  # far beyond the bound: a reset
    assert x3 is None and st3.reset and not st3.ok
    x4, st4 = est.step(y)  # restarted from the prior updated with this sample, not from zero
    assert st4.ok
    np.testing.assert_allclose(x4, _prior_update(model, y), rtol=1e-8, atol=1e-12)


def test_a_cold_start_uses_the_channels_present_and_zero_without_a_stationary_covariance():
    model = small_streaming_model()
    m = len(model.channels)
    y = np.full(m, 0.01)
    y[1] = np.nan
    est = StreamingEstimator(model, mean_tau_s=0.0)
    x, _ = est.step(y)
    keep = np.isfinite(y)
    Phi, Qd = model.discrete
    P0 = sla.solve_discrete_lyapunov(Phi, Qd)
    H = model.H[keep]
    want = P0 @ H.T @ np.linalg.solve(H @ P0 @ H.T + np.diag(model.R[keep]), y[keep])
    np.testing.assert_allclose(x, want, rtol=1e-8, atol=1e-12)
    est._P0 = None  # e.g. random-walk loads: no stationary covariance, the old start from zero
    est._cold = True
    assert np.array_equal(est._warm_start(y, ~est.dead), np.zeros(model.n))
