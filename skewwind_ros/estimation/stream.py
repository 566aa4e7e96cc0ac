"""The estimator one sample at a time (what the ``state_estimator`` node runs), with its fault handling.

Per sample ``y (m,)`` (the model's channels, NaN = missing):

* the record's slow mean is removed from every channel (exponential mean, time constant ``mean_tau_s``:
  gravity or an offset in an accelerometer, the static displacement in a GNSS receiver; the dynamic
  response starts at the first mode, far above ``1 / (2 pi mean_tau_s)``); until a channel has
  ``mean_tau_s`` of samples its mean is the plain average of them (weight ``max(dt / tau, 1 / n)``): an
  exponential mean started at the first sample took that sample's dynamic response (0.2 m/s^2, 3 m on
  the default bridge) for an offset for ``mean_tau_s``, a constant acceleration the model cannot make,
  and the state ran beyond its bound (resets every few seconds);
* a channel missing for one sample enters with a zero innovation (the prediction stands in); a channel
  missing (NaN, or beyond the plausibility gate) for ``dead_after`` samples in a row is **dead**: the filter
  switches to the steady-state gain of the live channels (one Riccati solution per set of live channels,
  cached) and names it (with ``request_gain`` that solution is asked of the caller, e.g. a solver process,
  and the all-channel gain with zero innovations on the dead channels stands in until :meth:`add_gain`
  brings it: no Riccati solution in ``step``); a dead channel with ``dead_after`` good samples in a row is
  live again;
* the normalised innovation squared (NIS) is summed over a sliding window of ``nis_window`` samples; the sum
  outside its two-sided chi-square band (``confidence``) widened by the tolerated model error
  (``nis_tolerance``) means the model and the data disagree (a wrong model, a sensor with a wrong sign or
  axis); it clears by itself when the window is back inside. Which sensor: each channel's innovation given
  all the others, ``r_i = (S^-1 e)_i / sqrt((S^-1)_ii)`` (N(0, 1) under the model: the normalised residual
  of the largest-residual test), squared and summed per sensor over the same window, per degree of freedom
  (1 under the model); a test that fires names up to ``NIS_NAMED`` sensors beyond the tolerated model error
  on its side, worst first (``StepStatus.nis_sensors``; the worst one alone when none is beyond it). The
  faulty sensor ranks first; those whose motion it resembles follow (its error leaks into their
  conditional innovations); two sensors the model cannot tell apart rank alike;
* a state that is not finite, leaves ``bound_k`` standard deviations of the model's stationary
  distribution, or predicts a channel beyond its plausibility gate ``gate`` (the only bound of a model
  without a stationary covariance) is a filter that would go unstable: it is reset and reported, no
  estimate then;
* a cold state (the first sample, and the sample after a reset) starts from the one-step update of the
  stationary prior, ``x = P0 H^T (H P0 H^T + R)^-1 y`` over the live channels present (``P0`` the model's
  stationary covariance; zero if it has none, e.g. random-walk loads), not from zero: the steady-state gain
  is made for an error of the size of the steady-state covariance, and its error dynamics
  ``(I - K H) Phi`` are far from normal on the default bridge at 20 Hz (the closely spaced pontoon modes):
  an initial error of the stationary size (``x = 0``) grows about 100-fold in the first 2.5 s before it
  decays, and a reset to zero restarted that transient, a cascade of resets (docs/estimation.md).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from skewwind_ros.estimation.kalman import NIS_TOLERANCE, SteadyStateFilter, nis_band, prior_update
from skewwind_ros.estimation.model import EstimatorModel

__all__ = ["StreamingEstimator", "StepStatus"]

#: sensors a fired innovation test names at most (worst first)
NIS_NAMED = 3


@dataclass
class StepStatus:
    """What one :meth:`StreamingEstimator.step` found: ``ok`` (an estimate was made), dead channel names,
    channels missing at this sample, the NIS window's sum, band and verdict, the sensors it names (``(sensor,
    NIS per degree of freedom)``, worst first, when the verdict is 'high' or 'low'), a reset message."""

    ok: bool
    dead: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    nis_sum: float = float("nan")
    nis_band: tuple = (float("nan"), float("nan"))
    nis_level: str = "filling"
    nis_sensors: list = field(default_factory=list)
    reset: str = ""


class StreamingEstimator:
    """Steady-state filter of ``model`` fed one sample at a time (module docstring).

    Parameters
    ----------
    model : EstimatorModel
    dead_after : int
        Samples in a row missing before a channel is dead (and good before it is live again).
    nis_window : int
        Samples in the NIS window.
    confidence : float
        Two-sided confidence of the NIS band.
    mean_tau_s : float
        Time constant of the removed running mean [s] (0: none).
    gate : (m,) array, optional
        Plausibility limit of ``|y|`` per channel (beyond: missing).
    bound_k : float
        Reset beyond this many stationary standard deviations of any state.
    kf : SteadyStateFilter, optional
        The model's filter if already solved.
    nis_tolerance : float
        Model error tolerated by the innovation test: the window's NIS per degree of freedom must also be
        above ``1 + nis_tolerance`` (or below ``1 / (1 + nis_tolerance)``) to fire. The chi-square band alone
        is that of a perfect model (within 2 % of 1 over 60 s of 39 channels); on the twin's own data the
        default bridge's model gives 1.17 (docs/estimation.md), a real disagreement (a wrong sign) several.
    request_gain : callable, optional
        ``request_gain(live)`` (bool over the channels) is called once per set of live channels without a
        solved gain, instead of solving it in :meth:`step` (module docstring).
    """

    def __init__(self, model: EstimatorModel, dead_after: int = 100, nis_window: int = 1200,
                 confidence: float = 0.999, mean_tau_s: float = 600.0, gate=None, bound_k: float = 50.0,
                 kf: SteadyStateFilter | None = None, nis_tolerance: float = NIS_TOLERANCE,
                 request_gain=None):
        self.dead_after, self.nis_window = int(dead_after), int(nis_window)
        self.confidence, self.nis_tolerance = float(confidence), float(nis_tolerance)
        self.mean_tau_s, self.bound_k = float(mean_tau_s), float(bound_k)
        m = len(model.channels)
        self.gate = np.full(m, np.inf) if gate is None else np.asarray(gate, float)
        self.request_gain = request_gain
        self.set_model(model, kf)
        self.x = np.zeros(model.n)
        self.mean = np.full(m, np.nan)
        self.n_mean = np.zeros(m)
        self.miss_run = np.zeros(m, int)
        self.good_run = np.full(m, self.dead_after, int)
        self.dead = np.zeros(m, bool)
        self._cold = True
        self._nis: deque = deque()
        self._nis_sum = 0.0
        self._dof = 0
        self._ch_sum = np.zeros(m)          # per channel: conditional NIS summed over the window
        self._ch_n = np.zeros(m, np.int64)  # and its samples

    def set_model(self, model: EstimatorModel, kf: SteadyStateFilter | None = None) -> None:
        """Use ``model`` from now on (a new mean wind), keeping the state (same state space); ``kf`` its
        filter if already solved (e.g. in a worker thread)."""
        self.model = model
        self.kf = SteadyStateFilter(model) if kf is None else kf
        sensors = [c.sensor for c in model.channels]
        self._sensor_names = list(dict.fromkeys(sensors))
        self._sensor_of = np.array([self._sensor_names.index(s) for s in sensors], np.int64)
        self._interim: dict[bytes, object] = {}
        try:
            self._P0 = model.prior_covariance()
            self.bound = self.bound_k * np.sqrt(np.diag(self._P0))
        except ValueError:
            self._P0 = None
            self.bound = np.full(model.n, np.inf)

    def add_gain(self, live: np.ndarray, gain, model: EstimatorModel) -> bool:
        """The gain of the channels ``live`` solved elsewhere for ``model``; ignored (False) if the model has
        been replaced meanwhile."""
        if model is not self.model:
            return False
        self.kf.add_gain(live, gain)
        self._interim.pop(np.asarray(live, bool).tobytes(), None)
        return True

    def _gain(self, live: np.ndarray):
        g = self.kf.cached_gain(live)
        if g is not None or self.request_gain is None:
            return g if g is not None else self.kf.gain_for(live)
        key = live.tobytes()
        if key not in self._interim:
            self._interim[key] = self.kf.interim_gain(live)
            self.request_gain(live.copy())
        return self._interim[key]

    def _channels(self, y: np.ndarray) -> np.ndarray:
        bad = ~np.isfinite(y) | (np.abs(y) > self.gate)
        self.miss_run = np.where(bad, self.miss_run + 1, 0)
        self.good_run = np.where(bad, 0, self.good_run + 1)
        self.dead |= self.miss_run >= self.dead_after
        self.dead &= ~(self.good_run >= self.dead_after)
        return bad

    def step(self, y: np.ndarray, dt: float | None = None) -> tuple[np.ndarray | None, StepStatus]:
        """Advance one sample; returns the state (or None when no estimate can be given) and the status."""
        y = np.asarray(y, float).copy()
        bad = self._channels(y)
        y[bad] = np.nan
        if self.mean_tau_s > 0:
            good = ~bad
            self.n_mean[good] += 1
            self.mean[good & np.isnan(self.mean)] = 0.0
            # the average of the samples so far until it spans mean_tau_s, then exponential (module docstring)
            w_exp = min(1.0, (dt or self.model.dt) / self.mean_tau_s)
            w = np.maximum(w_exp, 1.0 / np.maximum(self.n_mean, 1))
            self.mean[good] += w[good] * (y[good] - self.mean[good])
            y = y - np.nan_to_num(self.mean)
        live = ~self.dead
        g = self._gain(live)
        x_p = self.model.discrete[0] @ self.x
        yl = y[live]
        e = yl - g.HPhi @ self.x
        e[~np.isfinite(e)] = 0.0  # a missing sample: the prediction stands in
        x = self._warm_start(y, live) if self._cold else x_p + g.K @ e
        self._cold = False
        names = [c.name for c in self.model.channels]
        st = StepStatus(ok=True, dead=[n for n, d in zip(names, self.dead) if d],
                        missing=[n for n, b, d in zip(names, bad, self.dead) if b and not d])
        if yl.size and np.isfinite(yl).all():  # the innovation evidence survives a reset
            u = g.S_inv @ e
            r2 = np.zeros(len(names))
            r2[g.keep] = u * u / np.diagonal(g.S_inv)  # each channel given the others (module docstring)
            self._push_nis(float(e @ u), yl.size, r2, live)
        self._nis_status(st)
        reset = self._implausible(x)
        if reset:
            self.x = np.zeros_like(x)
            self._cold = True
            st.ok, st.reset = False, reset
            return None, st
        self.x = x
        return x, st

    def _implausible(self, x: np.ndarray) -> str:
        """Why ``x`` is no estimate ('' if it is one): not finite, beyond ``bound_k`` stationary standard
        deviations, or predicting a channel beyond its plausibility gate (the bound of a model without a
        stationary covariance: random-walk loads, beyond flutter)."""
        if not np.all(np.isfinite(x)):
            return "non-finite state"
        r = np.abs(x) / self.bound
        if np.any(r > 1.0):
            return f"state {int(np.argmax(r))} beyond {self.bound_k:g} stationary standard deviations"
        if np.isfinite(self.gate).any():
            g = np.abs(self.model.H @ x) / self.gate
            if np.any(g > 1.0):
                j = int(np.argmax(g))
                return (f"state predicts {self.model.channels[j].name} = {float(self.model.H[j] @ x):.3g}, "
                        f"beyond its plausibility gate {self.gate[j]:g}")
        return ""

    def _warm_start(self, y: np.ndarray, live: np.ndarray) -> np.ndarray:
        """The state of a cold start: :func:`~skewwind_ros.estimation.kalman.prior_update` of the live
        channels present in ``y`` (module docstring); zero without a stationary covariance."""
        idx = np.flatnonzero(live & np.isfinite(y))
        if self._P0 is None:
            return np.zeros(self.model.n)
        return prior_update(self.model, y[idx], idx, self._P0)[0]

    def _push_nis(self, nis: float, dof: int, r2: np.ndarray, live: np.ndarray) -> None:
        self._nis.append((nis, dof, r2, live))
        self._nis_sum += nis
        self._dof += dof
        self._ch_sum += r2
        self._ch_n += live
        while len(self._nis) > self.nis_window:
            a, b, r, lv = self._nis.popleft()
            self._nis_sum -= a
            self._dof -= b
            self._ch_sum -= r
            self._ch_n -= lv

    def _nis_status(self, st: StepStatus) -> None:
        st.nis_sum = self._nis_sum
        if len(self._nis) < self.nis_window:
            return
        lo, hi = nis_band(self._dof, self.confidence)
        tol = 1.0 + self.nis_tolerance
        lo, hi = min(lo, self._dof / tol), max(hi, self._dof * tol)
        st.nis_band = (lo, hi)
        st.nis_level = "high" if self._nis_sum > hi else "low" if self._nis_sum < lo else "ok"
        if st.nis_level != "ok":
            st.nis_sensors = self._worst_sensors(st.nis_level == "high", tol)

    def _worst_sensors(self, high: bool, tol: float) -> list[tuple[str, float]]:
        """``(sensor, NIS per degree of freedom)`` of up to ``NIS_NAMED`` sensors beyond ``tol`` on the side
        of the verdict, worst first; the worst one alone if none is (module docstring)."""
        n = np.bincount(self._sensor_of, self._ch_n, len(self._sensor_names))
        s = np.bincount(self._sensor_of, self._ch_sum, len(self._sensor_names))
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.where(n > 0, s / n, np.nan)
        score = np.where(np.isfinite(ratio), ratio if high else -ratio, -np.inf)
        order = [int(k) for k in np.argsort(-score, kind="stable") if np.isfinite(score[k])]
        beyond = [k for k in order if (ratio[k] > tol if high else ratio[k] < 1.0 / tol)]
        return [(self._sensor_names[k], float(ratio[k])) for k in (beyond[:NIS_NAMED] or order[:1])]
