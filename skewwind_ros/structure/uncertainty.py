"""Statistical uncertainty of a standard deviation estimated from a finite record.

For a stationary Gaussian record of duration T with one-sided spectrum S(f) (Bendat & Piersol, *Random Data*,
sec. 8.2; the "long-correlation" form of Bartlett's formula)::

    var(s^2) / sigma^4 = int_0^inf S(f)^2 df / (T (int_0^inf S(f) df)^2) = 1 / (T B_e)
    var(s)   / sigma^2 = var(s^2) / (4 sigma^4)                 (delta method)

with ``B_e = (int S df)^2 / int S^2 df`` the statistical bandwidth. A lightly damped mode of frequency f_r
and damping zeta under broad-band load has ``B_e = 2 pi zeta f_r`` (Lorentzian peak of half-width zeta f_r),
so a 20-minute record of a 97 s mode with zeta = 3 % gives a relative std error ``1/(2 sqrt(T B_e)) ~ 33 %``.

Estimate from the record itself: the periodogram ``P_k`` of the whole record (bin width ``1 / T``) has
``E[P_k^2] = 2 S(f_k)^2`` (chi-square with 2 degrees of freedom), so ``sum P_k^2 / 2 df`` estimates
``int S^2 df`` without bias; with ``p_k = P_k df`` (the variance in bin k)::

    var(s) / s^2 ~ sum_k p_k^2 / (8 s^4)

independent of the sample rate, no tuning (segment length, window) and no model of the spectrum.

Limit: a peak narrower than one bin (a record shorter than the correlation time ``1 / (2 pi zeta f_r)`` of its
dominant mode) puts its variance into one or two bins, and the estimate saturates near ``sqrt(1/8) = 35 %``
while the true error is larger: :func:`std_uncertainty` flags a std as a lower bound when three adjacent bins
hold more than ``UNRESOLVED_FRACTION`` of the variance (on AR(1) records the estimate is then 15-50 % low;
at 0.3 it is 8 % low).
"""

from __future__ import annotations

import numpy as np

#: default accuracy asked of a std: 1-sigma relative statistical error [-]
TARGET_REL_ERR = 0.10
#: three adjacent periodogram bins holding more than this fraction of the variance: the peak is not resolved
UNRESOLVED_FRACTION = 0.5


def std_rel_uncertainty(x, axis: int = 0) -> np.ndarray:
    """Relative 1-sigma statistical error of the sample std of ``x`` along ``axis`` (module docstring).

    Parameters
    ----------
    x : array_like, equally sampled record(s), any units; the mean is removed (as ``np.std`` does).
    axis : time axis.

    Returns
    -------
    ndarray of the other axes' shape: ``std(s) / s`` [-]; NaN where the record is constant or has fewer
    than 4 samples or non-finite values.
    """
    return std_uncertainty(x, axis)[0]


def std_uncertainty(x, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(:func:`std_rel_uncertainty`, lower_bound): ``lower_bound`` is True where three adjacent periodogram
    bins hold more than ``UNRESOLVED_FRACTION`` of the variance (the record is too short to resolve its
    dominant peak, and the true error is larger than the estimate)."""
    a = np.moveaxis(np.asarray(x, dtype=float), axis, 0)
    n = a.shape[0]
    out = np.full(a.shape[1:], np.nan)
    if n < 4:
        return out, np.zeros(out.shape, dtype=bool)
    ok = np.all(np.isfinite(a), axis=0)
    a = np.where(ok, a, 0.0)
    a = a - a.mean(axis=0)
    X = np.fft.rfft(a, axis=0)
    p = np.abs(X) ** 2 / n**2  # two-sided bin variance; one-sided: doubled except DC and Nyquist
    p[1:(n + 1) // 2] *= 2.0
    var = p.sum(axis=0)  # = mean(a^2) (Parseval)
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.sqrt((p**2).sum(axis=0) / 8.0) / var
        c = np.cumsum(p, axis=0)
        three = np.concatenate([c[2:3], c[3:] - c[:-3]]) if c.shape[0] > 3 else c[-1:]
        lower = ok & (var > 0) & (three.max(axis=0) > UNRESOLVED_FRACTION * var)
    return np.where(ok & (var > 0), e, out), lower


def duration_for(rel_err, duration_s: float, target: float = TARGET_REL_ERR):
    """Record duration [s] for which the relative std error would be ``target`` (it falls as 1 / sqrt(T))."""
    return duration_s * (np.asarray(rel_err, dtype=float) / float(target)) ** 2
