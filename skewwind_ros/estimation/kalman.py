"""Steady-state Kalman filter and Rauch-Tung-Striebel smoother on an :class:`EstimatorModel`.

Filter algebra: scipy and numpy only. The steady-state predicted covariance is the stabilising solution of
the discrete algebraic Riccati equation (``scipy.linalg.solve_discrete_are`` on the dual pair
``(Phi^T, H^T)``), the smoothed one that of a Stein equation (``scipy.linalg.solve_discrete_lyapunov``).
Neither filterpy nor pykalman is used: both propagate the full covariance every step in Python (``O(n^3)``
per step, what :class:`CovarianceFilter` does here as the baseline), neither has a steady-state form, and
pykalman's smoother keeps every covariance (``n_t n^2`` floats: tens of GB for 1 h at 20 Hz with 300
states). BENCHMARKS.md ``## estimation`` has the measured ratio.

Steady-state forms (``P`` predicted, ``Pf`` filtered covariance; ``S = H P H^T + R``)::

    K  = P H^T S^-1,           Pf = P - K S K^T
    x_f[k] = F x_f[k-1] + K y[k],   F = (I - K H) Phi        (filter; innovation e = y - H Phi x_f[k-1])
    J  = Pf Phi^T P^-1,        Ps - J Ps J^T = Pf - J P J^T    (smoother gain, smoothed covariance)
    x_s[k] = x_f[k] + J (x_s[k+1] - Phi x_f[k])

The smoother stores only the filtered states (``n_t x n`` floats) and the constant gains. The stated
covariances are the steady-state ones: exact once the filter has run for a few of its time constants;
near the start (filter) and the end (smoother) the true ones are larger.

Missing samples (NaN) select the gain of the channels present at that step (one Riccati solution per
pattern of present channels, cached, for the ``MAX_EXACT_PATTERNS`` most frequent patterns of a batch; a
rarer pattern uses the gain of all channels with a zero innovation where one is missing): an approximation
of the time-varying filter during a gap.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from skewwind_ros.estimation.model import EstimatorModel, check_detectability

__all__ = ["SteadyStateGain", "steady_state_gain", "solve_gain", "SteadyStateFilter", "FilterResult",
           "CovarianceFilter", "fit_load_scale", "nis_band", "prior_update", "START_UP_S", "NIS_TOLERANCE",
           "WARN_TAU_S"]

#: Patterns of present channels that get their own Riccati solution in a batch (the most frequent ones);
#: the rarer ones use the zero-innovation gain (SteadyStateFilter._zero_innovation_gain).
MAX_EXACT_PATTERNS = 4
#: Start-up of the warm-started steady-state filter and smoother [s], measured (docs/estimation.md,
#: "Start-up of the batch filter"): on the default bridge at 20 Hz (twin data, 145 girder nodes) the RMS
#: error / stated sigma from here to 100 s is within the largest of the stationary 5 s windows'; before,
#: the steady-state gain's non-normal error dynamics still amplify the warm start's error (up to 37 stated
#: sigma in the first second, lateral). From x = 0 (the old start) up to 816 sigma, and 100 s were needed.
START_UP_S = 35.0
#: Model error tolerated by the innovation tests: NIS per degree of freedom outside
#: ``[1 / (1 + tol), 1 + tol]`` (besides a chi-square band) means the model and the data disagree; on the
#: twin's own data the default bridge's model gives 1.16-1.17 (docs/estimation.md, "Consistency"), a wrong
#: sign several.
NIS_TOLERANCE = 0.5
#: Time constant [s] beyond which an unseen (stable) state direction is reported by the detectability test.
WARN_TAU_S = 60.0


@dataclass(frozen=True)
class SteadyStateGain:
    """Constant gains of one set of present channels ``keep`` (indices into the model's channels)."""

    keep: np.ndarray
    K: np.ndarray
    F: np.ndarray
    HPhi: np.ndarray
    S_inv: np.ndarray
    logdet_S: float
    P: np.ndarray
    Pf: np.ndarray
    warnings: tuple


def steady_state_gain(model: EstimatorModel, keep: Sequence[int] | None = None) -> SteadyStateGain:
    """Solve the Riccati equation for the channels ``keep`` (default all) of ``model``.

    Raises :class:`~skewwind_ros.estimation.model.DetectabilityError` (or ValueError) when no stabilising
    steady-state filter exists, and ValueError if the resulting filter would not be stable.
    """
    Phi, Qd = model.discrete
    idx = np.arange(len(model.channels)) if keep is None else np.asarray(keep, int)
    H, R = model.H[idx], np.diag(model.R[idx])
    # a state direction decaying slower than WARN_TAU_S that no sensor sees is worth a warning
    warn = tuple(check_detectability(Phi, H, warn_rate=-np.expm1(-model.dt / WARN_TAU_S))) if idx.size else ()
    n = Phi.shape[0]
    if idx.size == 0:
        P = model.prior_covariance()
        K = np.zeros((n, 0))
    else:
        try:
            P = sla.solve_discrete_are(Phi.T, H.T, Qd, R, balanced=True)
        except (np.linalg.LinAlgError, ValueError) as e:
            raise ValueError(f"no steady-state Kalman filter for channels {idx.tolist()}: {e}") from None
        P = 0.5 * (P + P.T)
        S = H @ P @ H.T + R
        K = sla.solve(S, H @ P, assume_a="pos").T
    S = H @ P @ H.T + R
    Pf = P - K @ S @ K.T
    Pf = 0.5 * (Pf + Pf.T)
    F = (np.eye(n) - K @ H) @ Phi
    rho = float(np.abs(np.linalg.eigvals(F)).max())
    if not rho < 1.0:
        raise ValueError(f"the steady-state filter is not stable (spectral radius {rho:.6f} >= 1)")
    S_inv = np.linalg.inv(S) if idx.size else np.zeros((0, 0))
    logdet = float(np.linalg.slogdet(S)[1]) if idx.size else 0.0
    return SteadyStateGain(idx, K, np.ascontiguousarray(F), H @ Phi, S_inv, logdet, P, Pf, warn)


def solve_gain(model: EstimatorModel, keep: Sequence[int], progress=None) -> SteadyStateGain:
    """:func:`steady_state_gain` with a ``progress(stage)`` hook (what a solver process runs)."""
    if progress is not None:
        progress(f"Riccati equation ({model.n} states, {len(keep)} channels)")
    return steady_state_gain(model, keep)


def prior_update(model: EstimatorModel, y: np.ndarray, channels: np.ndarray,
                 P0: np.ndarray | None = None) -> tuple[np.ndarray, float, float] | None:
    """The warm start of a cold filter: the stationary prior (mean 0, covariance ``P0``) updated with one
    sample, ``x = P0 H^T (H P0 H^T + R)^-1 y`` of the channels ``channels`` (the present ones).

    What the time-varying Kalman filter started from the stationary prior gives at its first sample
    (:class:`CovarianceFilter`): the steady-state gain is made for an error of the steady-state size, and
    started at ``x = 0`` (an error of the stationary size) its error dynamics ``(I - K H) Phi``, far from
    normal on the default bridge at 20 Hz (the closely spaced pontoon modes), grow it about 100-fold in the
    first 2.5 s before it decays (docs/estimation.md, "Start-up and resets"). One home for the batch filter
    (:meth:`SteadyStateFilter.filter`) and the streaming one (``StreamingEstimator``).

    Parameters
    ----------
    model : EstimatorModel
    y : (c,) array
        One sample of the channels ``channels`` (model units: m/s^2, m), record or running mean removed.
    channels : (c,) int array
        Indices into the model's channels (present and live at that sample).
    P0 : (n, n) array, optional
        The stationary covariance (default ``model.prior_covariance()``).

    Returns
    -------
    ``(x (n,), nis, logdet_S)`` (the normalised innovation squared of ``y`` against the prior and
    ``log det (H P0 H^T + R)``), or None when the model has no stationary covariance (random-walk loads,
    beyond flutter): then a caller starts from zero.
    """
    if P0 is None:
        try:
            P0 = model.prior_covariance()
        except ValueError:
            return None
    idx = np.asarray(channels, int)
    if idx.size == 0:
        return np.zeros(model.n), 0.0, 0.0
    H = model.H[idx]
    PHt = P0 @ H.T
    S = H @ PHt + np.diag(model.R[idx])
    yk = np.asarray(y, float).reshape(idx.size)
    c, low = sla.cho_factor(S)
    w = sla.cho_solve((c, low), yk)
    return PHt @ w, float(yk @ w), float(2.0 * np.log(np.abs(np.diag(c))).sum())


def nis_band(dof: int, confidence: float = 0.99) -> tuple[float, float]:
    """Two-sided chi-square band of a sum of normalised innovations squared with ``dof`` degrees of
    freedom (window length x channels): ``(lo, hi)``."""
    from scipy.stats import chi2  # lazy: 0.3 s at the import of every node and CLI; one call per band
    a = 0.5 * (1.0 - confidence)
    return float(chi2.ppf(a, dof)), float(chi2.ppf(1.0 - a, dof))


@dataclass
class FilterResult:
    """States ``x (n_t, n)`` (filtered or smoothed), innovations ``e (n_t, m)`` (NaN where missing),
    normalised innovations squared ``nis (n_t,)``, channels present ``m_k (n_t,)``, log-likelihood."""

    x: np.ndarray
    e: np.ndarray
    nis: np.ndarray
    m_k: np.ndarray
    loglik: float


class SteadyStateFilter:
    """Steady-state Kalman filter and RTS smoother (module docstring) of ``model``.

    Parameters
    ----------
    model : EstimatorModel
    keep : sequence of int, optional
        Channels used (default all; a held-out sensor is left out here).
    """

    def __init__(self, model: EstimatorModel, keep: Sequence[int] | None = None):
        self.model = model
        self.keep = np.arange(len(model.channels)) if keep is None else np.asarray(keep, int)
        self._gains: dict[bytes, SteadyStateGain] = {}
        self.gain = self.gain_for(np.ones(self.keep.size, bool))
        self._J = None

    def gain_for(self, present: np.ndarray) -> SteadyStateGain:
        """The gain for the subset ``present`` (bool over ``keep``) of the channels (cached)."""
        key = np.asarray(present, bool).tobytes()
        if key not in self._gains:
            self._gains[key] = steady_state_gain(self.model, self.keep[np.asarray(present, bool)])
        return self._gains[key]

    def cached_gain(self, present: np.ndarray) -> SteadyStateGain | None:
        """The gain for ``present`` if it has been solved (no Riccati solution here), else None."""
        return self._gains.get(np.asarray(present, bool).tobytes())

    def add_gain(self, present: np.ndarray, gain: SteadyStateGain) -> None:
        """Cache a gain for ``present`` solved elsewhere (:func:`solve_gain` in a solver process)."""
        self._gains[np.asarray(present, bool).tobytes()] = gain

    def interim_gain(self, present: np.ndarray) -> SteadyStateGain:
        """Without a Riccati solution: the gain of all kept channels with a zero innovation where a channel
        is not ``present`` (its stated covariance is that of all channels: optimistic)."""
        return self._zero_innovation_gain(present)

    @property
    def warnings(self) -> tuple:
        return self.gain.warnings

    # ------------------------------------------------------------------ filter
    def filter(self, y: np.ndarray, x0: np.ndarray | None = None, warm_start: bool = True) -> FilterResult:
        """Filter ``y (n_t, len(keep))`` (columns = the kept channels; NaN = missing).

        The first state is the stationary prior updated with the first sample (:func:`prior_update`, the
        streaming filter's warm start) unless ``x0`` is given (the state before the first sample) or
        ``warm_start`` is False (``x0 = 0``, the earlier start: an error of the stationary size that the
        steady-state gain's non-normal error dynamics amplify before they decay); the first innovation is
        then scored against the prior (``H P0 H^T + R``). A model without a stationary covariance
        (random-walk loads) starts from ``x0 = 0``.

        Cost per step: one ``n x n`` matrix-vector product (``F x``); ``K y`` and the innovations are
        computed for all steps at once.
        """
        y = np.asarray(y, float)
        m = self.keep.size
        if y.ndim != 2 or y.shape[1] != m:
            raise ValueError(f"y: expected (n_t, {m}), got {y.shape}")
        n_t, n = y.shape[0], self.model.n
        present = np.isfinite(y)
        if present.all():  # the common case: one pattern (np.unique over rows costs a sort)
            pat, inv = np.ones((1, m), bool), np.zeros(n_t, np.intp)
        else:
            pat, inv = np.unique(present, axis=0, return_inverse=True)
            inv = np.asarray(inv).reshape(-1)
        X = np.empty((n_t, n))
        Fs = []
        counts = np.bincount(inv, minlength=len(pat))
        exact = set(np.argsort(-counts)[:MAX_EXACT_PATTERNS].tolist())
        self._pattern_gains = {}
        for j, p in enumerate(pat):
            g = self.gain_for(p) if j in exact or p.all() else self._zero_innovation_gain(p)
            self._pattern_gains[j] = g
            rows = inv == j
            X[rows] = y[rows][:, p] @ g.K.T
            Fs.append(g.F)
        warm = None
        if x0 is None and warm_start and n_t:
            warm = prior_update(self.model, y[0, present[0]], self.keep[present[0]])
        if warm is not None:
            X[0] = warm[0]
        else:
            x = np.zeros(n) if x0 is None else np.asarray(x0, float)
            X[0] += Fs[inv[0]] @ x
        _recursion(Fs if len(Fs) > 1 else Fs[0], inv, X, 1, n_t)
        res = self._innovations(y, X, present, pat, inv, x0)
        if warm is not None:  # the first innovation is y[0] against the prior, not the steady state
            g = self._pattern_gains[int(inv[0])]
            res.loglik += 0.5 * (res.nis[0] + g.logdet_S) - 0.5 * (warm[1] + warm[2])
            res.nis[0] = warm[1]
        return res

    def _zero_innovation_gain(self, present: np.ndarray) -> SteadyStateGain:
        """The gain of all kept channels with a zero innovation where a channel is missing (the prediction
        stands in): no Riccati solution, for patterns too rare to deserve one (their covariance is that of
        all channels: optimistic during such a step)."""
        g0 = self.gain
        p = np.asarray(present, bool)
        K = g0.K[:, p]
        F = (np.eye(g0.F.shape[0]) - K @ self.model.H[self.keep[p]]) @ self.model.discrete[0]
        S = np.linalg.inv(g0.S_inv)[np.ix_(p, p)]
        return SteadyStateGain(self.keep[p], K, F, g0.HPhi[p], np.linalg.inv(S),
                               float(np.linalg.slogdet(S)[1]), g0.P, g0.Pf, g0.warnings)

    def _innovations(self, y, X, present, pat, inv, x0) -> FilterResult:
        n_t = y.shape[0]
        Xp = np.vstack([np.zeros((1, X.shape[1])) if x0 is None else np.asarray(x0, float)[None], X[:-1]])
        e = np.full(y.shape, np.nan)
        nis = np.zeros(n_t)
        ll = 0.0
        for j, p in enumerate(pat):
            g = self._pattern_gains[j]
            if len(pat) == 1:
                ej = y - Xp @ g.HPhi.T
                e, rows = ej, slice(None)
            else:
                rows = inv == j
                ej = y[rows][:, p] - Xp[rows] @ g.HPhi.T
                e[np.ix_(rows, p)] = ej
            nis[rows] = ((ej @ g.S_inv) * ej).sum(axis=1)
            n_rows = n_t if len(pat) == 1 else int(rows.sum())
            ll += -0.5 * float(nis[rows].sum() + n_rows * (g.logdet_S + p.sum() * np.log(2 * np.pi)))
        return FilterResult(X, e, nis, present.sum(1), ll)

    # ---------------------------------------------------------------- smoother
    @property
    def smoother_gain(self) -> tuple[np.ndarray, np.ndarray]:
        """``J`` and the smoothed steady-state covariance ``Ps`` (all kept channels present)."""
        if self._J is None:
            g = self.gain
            Phi, _ = self.model.discrete
            J = sla.solve(g.P, Phi @ g.Pf, assume_a="sym").T  # Pf Phi^T P^-1 (P, Pf symmetric)
            Ps = sla.solve_discrete_lyapunov(J, g.Pf - J @ g.P @ J.T)
            self._J = (np.ascontiguousarray(J), 0.5 * (Ps + Ps.T))
        return self._J

    def smooth(self, y: np.ndarray, warm_start: bool = True) -> FilterResult:
        """Filter (:meth:`filter`, its start), then the steady-state RTS pass backwards; returns the smoothed
        states (innovations and likelihood of the filter). Memory: two ``n_t x n`` arrays."""
        res = self.filter(y, warm_start=warm_start)
        J, _ = self.smoother_gain
        Phi, _ = self.model.discrete
        X = res.x
        xs = X[-1].copy()  # x_s[n-1] = x_f[n-1]
        X -= X @ (J @ Phi).T  # b[k] = x_f[k] - J Phi x_f[k], in place: x_s[k] = J x_s[k+1] + b[k]
        X[-1] = xs
        _recursion(J, None, X, X.shape[0] - 2, -1)
        res.x = X
        return res

    # ------------------------------------------------------------------ outputs
    def std(self, rows: np.ndarray, smoothed: bool = False) -> np.ndarray:
        """Standard deviation of the outputs ``rows @ x`` (steady state; filtered or smoothed)."""
        P = self.smoother_gain[1] if smoothed else self.gain.Pf
        return np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", rows, P, rows, optimize=True), 0.0))


def _recursion(M, inv, X: np.ndarray, start: int, stop: int) -> None:
    """In place ``X[k] += M X[k -+ 1]`` for k from ``start`` towards ``stop`` (exclusive; forwards if
    ``stop > start``); ``M`` one matrix, or a list indexed by ``inv[k]``. One BLAS ``gemv`` into a buffer
    and one add per step, no allocation (1.6x faster than ``x = M @ x`` here; float32 recursions were
    measured slower overall, the conversions of the n_t x n arrays included)."""
    step = 1 if stop > start else -1
    single = not isinstance(M, list)
    buf = np.empty(X.shape[1], X.dtype)
    for k in range(start, stop, step):
        np.dot(M if single else M[inv[k]], X[k - step], out=buf)
        X[k] += buf


def fit_load_scale(model_for_scale, y: np.ndarray, keep: Sequence[int] | None = None,
                   decades: tuple[float, float] = (-4.0, 4.0), n_grid: int = 9, refine: int = 4) -> float:
    """The load-intensity factor of maximum innovation likelihood (steady-state filter).

    ``model_for_scale(s)`` builds the :class:`EstimatorModel` with the load intensity times ``s``. A log
    grid of ``n_grid`` factors over ``10**decades``, then ``refine`` bisections around the best (each one
    Riccati solution and one filter pass).
    """
    def ll(log_s: float) -> float:
        try:
            return SteadyStateFilter(model_for_scale(10.0**log_s), keep).filter(y).loglik
        except ValueError:
            return -np.inf

    grid = np.linspace(decades[0], decades[1], n_grid)
    vals = np.array([ll(g) for g in grid])
    i = int(np.argmax(vals))
    best, h = grid[i], grid[1] - grid[0]
    bval = vals[i]
    for _ in range(refine):
        h /= 2
        for c in (best - h, best + h):
            v = ll(c)
            if v > bval:
                best, bval = c, v
    if not np.isfinite(bval):
        raise ValueError("no load intensity gives a stable steady-state filter")
    return float(10.0**best)


class CovarianceFilter:
    """The full time-varying Kalman filter (covariance propagated every step, ``O(n^3)`` per step): the
    baseline of the benchmark and an independent check of the steady-state one."""

    def __init__(self, model: EstimatorModel, keep: Sequence[int] | None = None,
                 P0: np.ndarray | None = None):
        self.model = model
        self.keep = np.arange(len(model.channels)) if keep is None else np.asarray(keep, int)
        self.P = model.prior_covariance().copy() if P0 is None else np.array(P0, float)

    def filter(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filtered states ``(n_t, n)`` and filtered covariances' diagonal ``(n_t, n)``."""
        Phi, Qd = self.model.discrete
        H, Rfull = self.model.H[self.keep], self.model.R[self.keep]
        n = Phi.shape[0]
        x = np.zeros(n)
        P = self.P
        X = np.empty((y.shape[0], n))
        D = np.empty_like(X)
        for k, yk in enumerate(np.asarray(y, float)):
            x = Phi @ x
            P = Phi @ P @ Phi.T + Qd
            ok = np.isfinite(yk)
            Hk = H[ok]
            S = Hk @ P @ Hk.T + np.diag(Rfull[ok])
            K = sla.solve(S, Hk @ P, assume_a="pos").T
            x = x + K @ (yk[ok] - Hk @ x)
            P = P - K @ S @ K.T
            P = 0.5 * (P + P.T)
            X[k], D[k] = x, np.diag(P)
        self.P = P
        return X, D
