"""Statistical uncertainty of a std from a finite record (structure/uncertainty.py) and the run summary."""

from __future__ import annotations

import io

import numpy as np
from scipy.signal import lfilter

from skewwind_ros.cli.run import print_summary, summary
from skewwind_ros.structure.uncertainty import duration_for, std_rel_uncertainty, std_uncertainty
from skewwind_ros.twin import RunRecord, load_twin_config


def _ar1(a: float, n: int, m: int, seed: int) -> np.ndarray:
    """m independent AR(1) records x_k = a x_{k-1} + e_k of n samples (after a burn-in), (n, m)."""
    e = np.random.default_rng(seed).standard_normal((n + 3000, m))
    return lfilter([1.0], [1.0, -a], e, axis=0)[3000:]


def test_ar1_closed_form():
    """AR(1): var(s) / sigma^2 = (1 + a^2) / (2 n (1 - a^2)) (Bartlett: 2/n sum_k rho_k^2, delta method)."""
    for a, n in ((0.9, 2000), (0.98, 4000)):
        x = _ar1(a, n, 400, seed=int(100 * a))
        closed = np.sqrt((1 + a**2) / (2 * n * (1 - a**2)))
        s = x.std(axis=0)
        np.testing.assert_allclose(s.std() / s.mean(), closed, rtol=0.12)  # 400 records: ~4 % sampling error
        est = std_rel_uncertainty(x)  # each record's own estimate
        np.testing.assert_allclose(est.mean(), closed, rtol=0.08)
        assert est.std() / est.mean() < 0.2  # one record suffices for the order of magnitude


def test_uncertainty_shapes_and_bad_records():
    x = _ar1(0.9, 1000, 3, seed=1)
    x3 = np.stack([x, 2 * x], axis=1)  # (n, 2, 3): scale does not matter
    e = std_rel_uncertainty(x3)
    assert e.shape == (2, 3)
    np.testing.assert_allclose(e[0], e[1])
    np.testing.assert_allclose(std_rel_uncertainty(x.T, axis=1), e[0])
    bad = x.copy()
    bad[5, 0] = np.nan
    bad[:, 1] = 1.0  # constant
    r = std_rel_uncertainty(bad)
    assert np.isnan(r[0]) and np.isnan(r[1]) and np.isfinite(r[2])
    assert np.all(np.isnan(std_rel_uncertainty(np.ones((3, 2)))))
    np.testing.assert_allclose(duration_for(0.2, 600.0, 0.1), 2400.0)


def test_unresolved_peak_is_a_lower_bound():
    """A record 5x shorter than its correlation time: the estimate saturates (~35 %) below the true scatter,
    and says so; a resolved record is not flagged."""
    a, n = 0.9998, 1000  # correlation time 5000 samples
    x = _ar1(a, n, 300, seed=9)
    e, lower = std_uncertainty(x)
    s = x.std(axis=0)
    assert np.mean(lower) > 0.9
    assert np.median(e) < s.std() / s.mean()  # the true scatter of the std is larger
    e2, lower2 = std_uncertainty(_ar1(0.98, 4000, 50, seed=10))
    assert not lower2.any()


def test_run_summary_reports_std_uncertainty_and_short_record():
    cfg = load_twin_config(None)
    n, k0 = 4000, 100
    rng = np.random.default_rng(3)
    sens = np.zeros((n, 2, 6))
    sens[:, 0, :3] = _ar1(0.5, n, 3, 4)  # broad-band: well within 10 %
    sens[:, 1, 3:6] = _ar1(0.999, n, 3, 5)  # long correlation: the record is too short
    rec = RunRecord(np.arange(n) * cfg.dt, sens, rng.normal(size=(n, 1, 3)), [], ["A1", "G1"],
                    ["accelerometer", "gnss"], ["W1"], k0)
    sm = summary(rec, cfg, std_accuracy=0.10)
    e_acc = np.array(sm["sensors"]["A1"]["std_rel_err"])
    e_gn = np.array(sm["sensors"]["G1"]["std_rel_err"])
    a = 0.5
    np.testing.assert_allclose(e_acc, np.sqrt((1 + a**2) / (2 * (n - k0) * (1 - a**2))), rtol=0.3)
    assert np.all(e_gn > 0.1)
    r = sm["record"]
    assert r["too_short"] and r["stds_over_accuracy"] == 3 and r["stds"] == 6
    assert r["needed_duration_s"] > sm["duration_s"]
    flags_a = sm["sensors"]["A1"]["std_rel_err_is_lower_bound"]
    flags_g = sm["sensors"]["G1"]["std_rel_err_is_lower_bound"]
    assert r["lower_bounds"] == sum(flags_g) and not any(flags_a)
    buf = io.StringIO()
    print_summary(sm, cfg, file=buf)
    text = buf.getvalue()
    assert "RECORD TOO SHORT" in text and "±" in text
    sm2 = summary(rec, cfg, std_accuracy=0.9)
    buf = io.StringIO()
    print_summary(sm2, cfg, file=buf)
    assert not sm2["record"]["too_short"] and "within the accuracy asked" in buf.getvalue()
