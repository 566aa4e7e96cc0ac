"""The estimator's algebra against independent truths: quadrature, the time-varying filter, brute-force RTS,
the detectability limits of the augmented filter, and consistency on data drawn from the model itself."""

from __future__ import annotations

from estimation_draw import draw_from_model
import numpy as np
import pytest
from scipy.integrate import quad

from skewwind_ros.estimation import (
    CovarianceFilter,
    DetectabilityError,
    EstimatorModel,
    LoadModel,
    SteadyStateFilter,
    flat_load_model,
    score_channels,
    strain_rows,
    unknown_input_load_model,
)
from skewwind_ros.estimation.model import make_sensor
from skewwind_ros.structure import load_bridge, modal_model


@pytest.fixture(scope="module")
def section():
    return modal_model(load_bridge("section_3dof"))


def _model(modal, kinds=("accelerometer", "gnss"), load=None, dt=0.05, noise=None):
    br = modal.bridge
    sens = [make_sensor(br, f"{k[0]}{i}", k, br.length * f, (0.0, y, 0.0))
            for i, (f, y) in enumerate(((0.3, 3.0), (0.7, -3.0))) for k in kinds]
    noise = noise or {"accelerometer": 0.01, "gnss": 0.002, "displacement": 0.002}
    return EstimatorModel(modal, dt, load or flat_load_model(modal, 1e4), sens, noise)


def test_prior_covariance_matches_quadrature_of_the_load_spectrum(section):
    """Van Loan discretisation + Lyapunov = int S_p(f) |H(f)|^2 df of each (uncoupled) mode."""
    lm = LoadModel(a=np.array([0.3, 2.0, 5.0]), Qw=np.diag([2e3, 5e3, 1e4]), rule="test",
                   psd_at_modes=np.ones(3))
    m = _model(section, load=lm)
    P = m.prior_covariance()
    for i in range(3):
        w, z, a, Q = section.omega[i], section.zeta[i], lm.a[i], lm.Qw[i, i]
        def g(f, w=w, z=z, a=a, Q=Q):
            om = 2 * np.pi * f
            return 2 * Q / (om**2 + a**2) / ((w**2 - om**2) ** 2 + (2 * z * w * om) ** 2)
        fn = w / (2 * np.pi)
        f_int = quad(g, 0, 2 * fn, points=[fn], limit=400, epsrel=1e-10)[0] + quad(g, 2 * fn, np.inf)[0]
        assert P[i, i] == pytest.approx(f_int, rel=1e-6)


def test_steady_state_gain_is_the_limit_of_the_time_varying_filter(section):
    m = _model(section)
    kf = SteadyStateFilter(m)
    cf = CovarianceFilter(m)
    y = np.random.default_rng(0).normal(size=(2000, len(m.channels))) * 0.01
    X, D = cf.filter(y)
    np.testing.assert_allclose(D[-1], np.diag(kf.gain.Pf), rtol=1e-6)
    Xs = kf.filter(y).x
    np.testing.assert_allclose(Xs[-200:], X[-200:], rtol=1e-5, atol=1e-9 * np.abs(X).max())


def test_the_batch_filter_starts_warm_like_the_time_varying_filter_from_the_prior(section):
    """The first filtered state is the stationary prior updated with the first sample: what the full
    time-varying filter started from the stationary covariance gives there (an independent computation),
    not ``K y[0]`` (the start from zero, whose error the steady-state gain amplifies before it decays);
    the first innovation is scored against the prior; ``warm_start=False`` keeps the start from zero."""
    m = _model(section)
    kf = SteadyStateFilter(m)
    rng = np.random.default_rng(3)
    _X, y = draw_from_model(m, 50, rng)
    Xc, _D = CovarianceFilter(m).filter(y)
    res = kf.filter(y)
    np.testing.assert_allclose(res.x[0], Xc[0], rtol=1e-8, atol=1e-10 * np.abs(Xc[0]).max())
    S0 = m.H @ m.prior_covariance() @ m.H.T + np.diag(m.R)
    assert res.nis[0] == pytest.approx(float(y[0] @ np.linalg.solve(S0, y[0])), rel=1e-8)
    F, K = kf.gain.F, kf.gain.K
    np.testing.assert_allclose(res.x[1], F @ res.x[0] + K @ y[1], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(kf.smooth(y).x[-1], res.x[-1], rtol=1e-12)  # the smoother from it
    cold = kf.filter(y, warm_start=False)
    np.testing.assert_allclose(cold.x[0], K @ y[0], rtol=1e-12, atol=1e-14)
    # the likelihood: the first sample against the prior, the others against the steady-state S
    c = len(m.channels) * np.log(2 * np.pi)
    rest = float(np.sum(res.nis[1:] + kf.gain.logdet_S + c))
    want = -0.5 * (res.nis[0] + np.linalg.slogdet(S0)[1] + c) - 0.5 * rest
    assert res.loglik == pytest.approx(want, rel=1e-10)
    # missing channels at the first sample: the update over the channels present
    y2 = y.copy()
    y2[0, 1] = np.nan
    p = np.isfinite(y2[0])
    Xc2, _D = CovarianceFilter(m).filter(y2)
    np.testing.assert_allclose(kf.filter(y2).x[0], Xc2[0], rtol=1e-8, atol=1e-10 * np.abs(Xc2[0]).max())
    assert p.sum() == len(m.channels) - 1
    # random-walk loads have no stationary covariance: the start from zero
    rw = _model(section, load=unknown_input_load_model(flat_load_model(section, 1e4), section))
    kr = SteadyStateFilter(rw)
    np.testing.assert_allclose(kr.filter(y).x[0], kr.gain.K @ y[0], rtol=1e-12, atol=1e-14)


def test_steady_state_smoother_equals_brute_force_rts_in_the_interior(section):
    m = _model(section)
    kf = SteadyStateFilter(m)
    Phi, Qd = m.discrete
    H, R = m.H, np.diag(m.R)
    rng = np.random.default_rng(1)
    y = rng.normal(size=(4000, len(m.channels))) * 0.01
    # brute force: time-varying filter storing every covariance, then the RTS recursion
    n = Phi.shape[0]
    P = m.prior_covariance()
    x = np.zeros(n)
    xf, Pf, xp, Pp = [], [], [], []
    for yk in y:
        x, P = Phi @ x, Phi @ P @ Phi.T + Qd
        xp.append(x)
        Pp.append(P)
        K = np.linalg.solve(H @ P @ H.T + R, H @ P).T
        x, P = x + K @ (yk - H @ x), P - K @ H @ P
        xf.append(x)
        Pf.append(P)
    xs, Ps = xf[-1], Pf[-1]
    out = [xs]
    for k in range(len(y) - 2, -1, -1):
        J = Pf[k] @ Phi.T @ np.linalg.inv(Pp[k + 1])
        xs = xf[k] + J @ (xs - xp[k + 1])
        Ps = Pf[k] + J @ (Ps - Pp[k + 1]) @ J.T
        out.append(xs)
        if k == len(y) // 2:
            P_mid = Ps
    Xs = np.array(out[::-1])
    got = kf.smooth(y).x
    sl = slice(1500, 2500)
    np.testing.assert_allclose(got[sl], Xs[sl], atol=1e-6 * np.abs(Xs).max())
    np.testing.assert_allclose(np.diag(kf.smoother_gain[1]), np.diag(P_mid), rtol=1e-5)


def test_consistent_on_data_drawn_from_the_model(section):
    """NIS mean = number of channels, +-2 sigma coverage ~ 95 % of the true states."""
    m = _model(section)
    X, y = draw_from_model(m, 20000, np.random.default_rng(2))
    kf = SteadyStateFilter(m)
    res = kf.filter(y)
    assert res.nis[500:].mean() == pytest.approx(len(m.channels), rel=0.05)
    rows = m.node_rows("displacement")[[1, 2, 3]]
    sc = score_channels(res.x[500:] @ rows.T, X[500:] @ rows.T, kf.std(rows))
    assert np.all((sc["coverage"] > 0.93) & (sc["coverage"] < 0.97)), sc["coverage"]
    sm = kf.smooth(y)
    sc = score_channels(sm.x[500:-500] @ rows.T, X[500:-500] @ rows.T, kf.std(rows, smoothed=True))
    assert np.all((sc["coverage"] > 0.93) & (sc["coverage"] < 0.97)), sc["coverage"]


def test_random_walk_loads_with_accelerometers_only_are_refused(section):
    """The augmented filter's known limit: K q = p is invisible to accelerometers (no steady state)."""
    base = flat_load_model(section, 1e4)
    rw = unknown_input_load_model(base, section)
    m = _model(section, kinds=("accelerometer",), load=rw)
    with pytest.raises(DetectabilityError, match="not detectable"):
        SteadyStateFilter(m)
    # displacement-type sensors see the static solution: accepted
    SteadyStateFilter(_model(section, kinds=("accelerometer", "gnss"), load=rw))
    # one GNSS receiver (3 channels) on the axis sees y and z but not the torsion: refused
    br = section.bridge
    one = EstimatorModel(section, 0.05, rw, [make_sensor(br, "a", "accelerometer", 1.0, (0, 3.0, 0)),
                                             make_sensor(br, "g", "gnss", 1.0)],
                         {"accelerometer": 0.01, "gnss": 0.002})
    with pytest.raises(DetectabilityError):
        SteadyStateFilter(one)
    # leaky random walk: accepted, with the warning that the quasi-static load reverts to the prior
    kf = SteadyStateFilter(_model(section, kinds=("accelerometer",),
                                  load=unknown_input_load_model(base, section, tau_s=1e4)))
    assert any("reverts to the prior" in w for w in kf.warnings)


def test_strain_rows_against_finite_differences():
    modal = modal_model(load_bridge("bergsoysund"), 6)
    br = modal.bridge
    e = 10
    row = strain_rows(modal, e, (0.0, 2.0))
    n0, n1 = br.conn[e]
    T = br.T_GsLs[e].T
    th0, th1 = T @ modal.phi[n0, 3:], T @ modal.phi[n1, 3:]
    u0, u1 = T @ modal.phi[n0, :3], T @ modal.phi[n1, :3]
    np.testing.assert_allclose(row, ((u1[0] - u0[0]) + 2.0 * (th1[1] - th0[1])) / br.L[e], rtol=1e-12)


def test_bad_inputs_are_named(section):
    with pytest.raises(ValueError, match="dt must be"):
        _model(section, dt=0.0)
    with pytest.raises(ValueError, match="noise_std"):
        _model(section, noise={"accelerometer": float("nan"), "gnss": 0.01})
    kf = SteadyStateFilter(_model(section))
    with pytest.raises(ValueError, match="expected"):
        kf.filter(np.zeros((10, 3)))
    with pytest.raises(ValueError, match="tau_s"):
        unknown_input_load_model(flat_load_model(section), section, tau_s=0.0)




def test_sporadic_missing_samples_cost_few_riccati_solutions(section):
    """Random NaNs in every channel (dozens of patterns): a handful of Riccati solutions, finite estimates
    that stay within their stated band of the true states (data drawn from the model)."""
    m = _model(section)
    rng = np.random.default_rng(8)
    X, y = draw_from_model(m, 6000, rng)
    y[rng.random(y.shape) < 0.02] = np.nan
    kf = SteadyStateFilter(m)
    res = kf.filter(y)
    assert len(kf._gains) <= 1 + 4  # the complete set + the most frequent patterns
    assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.nis))
    rows = m.node_rows("displacement")[[1, 2, 3]]
    sc = score_channels(res.x[500:] @ rows.T, X[500:] @ rows.T, kf.std(rows))
    assert np.all(sc["coverage"] > 0.9), sc["coverage"]
