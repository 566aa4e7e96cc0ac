"""Measured flutter margin: the identified damping of the bridge extrapolated to its zero crossing.

ROS-free (numpy, scipy). The input is a series of operational-modal-analysis windows (the modal tracker's
``/skewwind/modal/modes`` documents, :class:`WindowEstimate`), each tagged with its mean wind speed [m/s] and
direction; the output is a critical speed with a confidence interval that owes nothing to an aerodynamic model
(:class:`MeasuredMargin`), to set beside the model's prediction.

Method (flight-flutter-test practice, e.g. Kehoe 1995, "A historical overview of flight flutter testing",
NASA TM-4720, sec. "Data analysis"):

1. **Select** the windows of a direction sector (the margin of a skew wind differs from that of a normal wind)
   and, in each, the flutter-critical mode (or the coupled pair): by the tracker's pairing with the model's
   modes, or by the nearest frequency within ``rel_df`` of given reference frequencies.
2. **Stability indicator** per window, with its standard uncertainty from the window's identified
   uncertainties (the jackknife of :func:`~skewwind_ros.identification.oma.identify_modes`) by the delta
   method:

   * ``damping``: the damping ratio zeta of the critical mode (single-mode flutter, a damping that falls with
     U; "damping extrapolation");
   * ``decay_rate``: ``zeta omega`` [1/s] of the critical mode;
   * ``zw``: the Zimmerman-Weissenburger flutter margin of the coupled pair (Zimmerman and Weissenburger
     1964, "Prediction of flutter onset speed based on flight testing at subcritical speeds", J. Aircraft
     1(4), 190-202; Price and Lee 1993, J. Aircraft 30(3), 395-402, eqs. 1-6): with the pair's
     characteristic polynomial ``p^4 + a3 p^3 + a2 p^2 + a1 p + a0`` (roots ``-zeta_j omega_j +- i omega_j
     sqrt(1 - zeta_j^2)``), ``F = a2 (a1/a3) - (a1/a3)^2 - a0`` [rad^4/s^4], Routh's stability
     discriminant over ``a3^2``: ``F > 0`` stable, ``F = 0`` at the onset of binary flutter. Unlike either
     mode's damping it falls steadily towards the onset of *coupled* ("hard") flutter, where the critical
     mode's damping first rises and then collapses over the last tens of per cent of the speed.

3. **Weighted regression** of the indicator on a polynomial in ``x = U`` (or ``x = U^2``, the dynamic
   pressure of ZW's analysis), inverse-variance weights: by default (``weights="stated"``) each window's own
   (the OMA's jackknife uncertainty); ``weights="pooled"`` takes the mean of the stated variances of the
   windows within 5 % of its speed instead (the pooled replicate variance of calibration practice: a
   window's weight then does not depend on its own estimate). Either is floored at a fifth of the median (a
   lucky near-zero one must not take all the weight); the parameter covariance is scaled by the Birge ratio
   ``max(1, chi^2/dof)`` (the scatter, when larger than the stated uncertainties, wins). The interval holds
   the statistical uncertainty only: a bias of the extrapolant (the polynomial is not the true trend) or of
   the identification is not in it, and it dominates once the data are many (measured in docs/flutter.md).
4. **Zero crossing and interval**: the point estimate is the first zero of the fitted indicator above the
   highest measured speed; its confidence set is Fieller's (Fieller 1954, "Some problems in interval
   estimation", J. R. Stat. Soc. B 16, 175-185; the inverse-prediction interval of calibration, Draper and
   Smith, *Applied Regression Analysis*, sec. 3.2): the speeds at which a zero value of the indicator is not
   rejected, ``yhat(U)^2 <= t^2 var(yhat(U))`` with Student's ``t`` of ``n - p`` degrees of freedom. Unlike
   the delta method it stays valid when the slope is poorly known (the interval widens, and becomes
   unbounded when the data do not exclude a flat trend: then there is no estimate, only a lower bound).
   Which regression, validated on which aerodynamics: the named methods (:mod:`.measured_methods`).

Assumptions (each checked where it can be, and a refusal names it): the indicator is a smooth, monotone
function of the mean speed over the measured range and beyond it (no change of mechanism, e.g. vortex
shedding lock-in or a second branch, between the data and the onset); windows are independent (overlapping
windows of a tracker share data: their uncertainties are then optimistic, and the Birge ratio only partly
corrects that); the mean wind within a window is steady and its direction in the sector; the extrapolation
``U_cr / U_max(data)`` is at most ``max_ratio`` (default 2: the uncertainty of a polynomial extrapolation
grows with that ratio to the power of its degree, and so does the risk of an unmodelled change of trend).

Refusals (``usable = False`` with ``reason``, never a made-up U_cr): too few windows or speeds, a speed range
too narrow, an indicator not falling at the highest measured speed, no zero crossing below the search limit,
a confidence set unbounded above (the lower bound is given), an extrapolation beyond ``max_ratio``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from skewwind_ros.flutter.measured_methods import regression
from skewwind_ros.flutter.measured_plot import plot_measured

__all__ = ["ModeEstimate", "WindowEstimate", "zw_margin", "indicator_series", "extrapolate", "MeasuredMargin",
           "measured_margin", "MarginHistory", "INDICATORS"]

#: stability indicators (module docstring, step 2)
INDICATORS = ("damping", "decay_rate", "zw")
#: a window's standard uncertainty is floored at this fraction of the median one (step 3)
STD_FLOOR = 0.2


def _finite(x: Any) -> float:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) else math.nan


@dataclass(frozen=True)
class ModeEstimate:
    """One identified mode of a window: f [Hz], zeta [-], their standard uncertainties (NaN if unknown) and
    the index of the model mode it was paired with (None if not paired)."""

    f_hz: float
    zeta: float
    f_std_hz: float = math.nan
    zeta_std: float = math.nan
    model_mode: int | None = None


@dataclass(frozen=True)
class WindowEstimate:
    """One OMA window: its time (mid or end) [s], mean wind speed [m/s], the direction the wind comes from
    [rad, clockwise from north; NaN if unknown] and its modes."""

    t_s: float
    U_mps: float
    direction_from: float
    modes: tuple[ModeEstimate, ...]

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> WindowEstimate:
        """From the modal tracker's window document (``WindowResult.to_dict``, ``/skewwind/modal/modes``).

        Raises ValueError (with the reason) when the document has no usable wind tag or a malformed mode.
        """
        if not isinstance(d, Mapping):
            raise ValueError(f"a window document must be a JSON object, got {type(d).__name__}")
        wind = d.get("wind")
        if not isinstance(wind, Mapping):
            raise ValueError(f"window {d.get('window')!r}: no wind tag (no anemometer sample in the window)")
        U = _finite(wind.get("U_mps"))
        if not (U >= 0 and U < 150.0):
            raise ValueError(f"window {d.get('window')!r}: mean wind speed {wind.get('U_mps')!r} is not a "
                             "plausible speed in [0, 150) m/s")
        dirn = math.radians(_finite(wind.get("direction_from_deg")))
        t1 = _finite(d.get("t_end_s"))
        t0 = _finite(d.get("t_start_s"))
        t = 0.5 * (t0 + t1) if math.isfinite(t0) and math.isfinite(t1) else t1
        modes = []
        for k, m in enumerate(d.get("modes") or []):
            if not isinstance(m, Mapping):
                raise ValueError(f"window {d.get('window')!r}: mode {k} is not an object")
            f, z = _finite(m.get("f_hz")), _finite(m.get("zeta"))
            if not (f > 0 and z > -1 and z < 1):
                raise ValueError(f"window {d.get('window')!r}: mode {k}: f_hz={m.get('f_hz')!r}, "
                                 f"zeta={m.get('zeta')!r} out of range")
            pair = m.get("model")
            mm = pair.get("mode") if isinstance(pair, Mapping) else None
            modes.append(ModeEstimate(f, z, _finite(m.get("f_std_hz")), _finite(m.get("zeta_std")),
                                      int(mm) if isinstance(mm, (int, float)) and mm >= 0 else None))
        return cls(t, U, dirn, tuple(modes))


def zw_margin(f1, z1, f2, z2) -> np.ndarray:
    """Zimmerman-Weissenburger flutter margin of a mode pair [rad^4/s^4] (module docstring, step 2).

    ``f`` [Hz] natural frequencies ``|s| / 2 pi``, ``z`` damping ratios ``-Re s / |s|``; broadcasts.
    ``F = a2 (a1/a3) - (a1/a3)^2 - a0`` of ``(p^2 + 2 z1 w1 p + w1^2)(p^2 + 2 z2 w2 p + w2^2)``.
    """
    w1, w2 = 2 * np.pi * np.asarray(f1, float), 2 * np.pi * np.asarray(f2, float)
    T1, T2 = 2 * np.asarray(z1, float) * w1, 2 * np.asarray(z2, float) * w2
    D1, D2 = w1 * w1, w2 * w2
    a3, a2, a1, a0 = T1 + T2, D1 + D2 + T1 * T2, T1 * D2 + T2 * D1, D1 * D2
    with np.errstate(divide="ignore", invalid="ignore"):
        r = a1 / a3
    return a2 * r - r * r - a0


def _zw_with_std(p: np.ndarray, sd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F and its delta-method standard uncertainty for rows p = (f1, z1, f2, z2) with independent sd."""
    F = zw_margin(*p.T)
    var = np.zeros(len(p))
    for k in range(4):  # central differences per parameter (4), vectorised over windows
        h = 1e-6 * np.maximum(np.abs(p[:, k]), 1e-3)
        up, dn = p.copy(), p.copy()
        up[:, k] += h
        dn[:, k] -= h
        g = (zw_margin(*up.T) - zw_margin(*dn.T)) / (2 * h)
        var += (g * sd[:, k]) ** 2
    return F, np.sqrt(var)


def _pick(w: WindowEstimate, model_modes: Sequence[int] | None, f_hz: Sequence[float] | None,
          rel_df: float) -> list[ModeEstimate | None]:
    """The window's mode for each selector: the one paired with the model mode, else the nearest in frequency
    (within rel_df) to the reference frequency."""
    n = len(model_modes) if model_modes is not None else len(f_hz or ())
    out: list[ModeEstimate | None] = []
    for k in range(n):
        m = None
        if model_modes is not None:
            m = next((x for x in w.modes if x.model_mode == model_modes[k]), None)
        if m is None and f_hz is not None:
            cand = [x for x in w.modes if abs(x.f_hz - f_hz[k]) <= rel_df * f_hz[k]]
            m = min(cand, key=lambda x: abs(x.f_hz - f_hz[k])) if cand else None
        out.append(m)
    if n == 2 and out[0] is not None and out[0] is out[1]:
        out[1] = None
    return out


def indicator_series(windows: Iterable[WindowEstimate], indicator: str, *,
                     model_modes: Sequence[int] | None = None, f_hz: Sequence[float] | None = None,
                     rel_df: float = 0.15, sector: tuple[float, float] | None = None,
                     U_min: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(U [m/s], indicator, its standard uncertainty, notes) of the windows that have what it needs.

    Parameters
    ----------
    windows : iterable of WindowEstimate
    indicator : {"damping", "decay_rate", "zw"}
        One mode for the first two, the coupled pair for ``zw``.
    model_modes : sequence of int, optional
        The model modes (indices as the tracker pairs them) of the critical mode (or pair).
    f_hz : sequence of float, optional
        Reference frequencies [Hz] instead (or as the fallback) of the pairing.
    rel_df : float
        Frequency gate of the fallback (relative).
    sector : (centre, half width) [rad], optional
        Keep windows whose direction (from) lies within ``half width`` of ``centre``.
    U_min : float
        Leave out windows below this mean speed [m/s].
    """
    if indicator not in INDICATORS:
        raise ValueError(f"measured margin: indicator must be one of {INDICATORS}, got {indicator!r}")
    need = 2 if indicator == "zw" else 1
    sel = model_modes if model_modes is not None else f_hz
    if sel is None or len(sel) != need:
        raise ValueError(f"measured margin: indicator {indicator!r} needs {need} mode(s) (model_modes or "
                         f"f_hz), got {sel!r}")
    if f_hz is not None and len(f_hz) != need:
        raise ValueError(f"measured margin: f_hz must hold {need} frequencies, got {f_hz!r}")
    notes: list[str] = []
    counts = {"sector": 0, "slow": 0, "mode": 0, "std": 0}
    U, P, S = [], [], []
    for w in windows:
        if sector is not None:
            d = (w.direction_from - sector[0] + math.pi) % (2 * math.pi) - math.pi
            if not abs(d) <= sector[1]:
                counts["sector"] += 1
                continue
        if not w.U_mps >= U_min:
            counts["slow"] += 1
            continue
        ms = _pick(w, model_modes, f_hz, rel_df)
        if any(m is None for m in ms):
            counts["mode"] += 1
            continue
        p = [v for m in ms for v in (m.f_hz, m.zeta)]
        s = [v for m in ms for v in (m.f_std_hz, m.zeta_std)]
        if not all(math.isfinite(v) and v > 0 for v in s[1::2]) or not all(math.isfinite(v) and v >= 0
                                                                          for v in s[0::2]):
            counts["std"] += 1
            continue
        U.append(w.U_mps)
        P.append(p)
        S.append(s)
    for key, text in (("sector", "outside the direction sector"), ("slow", f"below {U_min:g} m/s"),
                      ("mode", "without the critical mode(s)"),
                      ("std", "without a damping uncertainty (fewer than 2 replicates found the mode)")):
        if counts[key]:
            notes.append(f"{counts[key]} window(s) {text}: left out")
    U_a = np.asarray(U, float)
    if not U:
        return U_a, np.zeros(0), np.zeros(0), notes
    Pa, Sa = np.asarray(P, float), np.asarray(S, float)
    if indicator == "damping":
        y, s = Pa[:, 1], Sa[:, 1]
    elif indicator == "decay_rate":
        w0 = 2 * np.pi * Pa[:, 0]
        y = Pa[:, 1] * w0
        s = np.hypot(Sa[:, 1] * w0, Pa[:, 1] * 2 * np.pi * Sa[:, 0])
    else:
        y, s = _zw_with_std(Pa, Sa)
    return U_a, y, s, notes


@dataclass
class MeasuredMargin:
    """The extrapolated critical speed of one indicator (module docstring).

    Attributes
    ----------
    usable : bool
        False: no estimate; ``reason`` says why (``U_cr`` etc. are NaN; ``U_lo`` may hold a lower bound).
    reason : str
    U_cr, U_lo, U_hi : float
        Point estimate and confidence interval [m/s].
    level : float
        Confidence level of the interval.
    indicator, variable : str
        The indicator and the regression variable (``U`` or ``U2``); ``degree`` of the polynomial.
    U, y, y_std : ndarray
        The data: mean speeds [m/s], indicator values and their (floored) standard uncertainties.
    coef, cov : ndarray
        Polynomial coefficients (ascending powers of the variable) and their (Birge-scaled) covariance.
    birge : float
        ``chi^2 / dof`` of the fit.
    notes : list of str
        Windows left out and why, floors applied.
    method : str
        The named method (:mod:`.measured_methods`; ``""``: the caller's own keywords).
    """

    usable: bool
    reason: str
    indicator: str
    variable: str
    degree: int
    level: float
    U_cr: float = math.nan
    U_lo: float = math.nan
    U_hi: float = math.nan
    U: np.ndarray = field(default_factory=lambda: np.zeros(0))
    y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    y_std: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coef: np.ndarray = field(default_factory=lambda: np.zeros(0))
    cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    birge: float = math.nan
    t_quantile: float = math.nan
    notes: list[str] = field(default_factory=list)
    method: str = ""

    @property
    def n_windows(self) -> int:
        return int(len(self.U))

    @property
    def U_data_max(self) -> float:
        return float(self.U.max()) if len(self.U) else math.nan

    @property
    def half_width(self) -> float:
        """Half the interval's width [m/s] (NaN without an estimate)."""
        return 0.5 * (self.U_hi - self.U_lo) if self.usable else math.nan

    def curve(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fitted indicator and its standard uncertainty at speeds ``U`` [m/s]."""
        X = _design(np.asarray(U, float), self.variable, self.degree)
        return X @ self.coef, np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", X, self.cov, X), 0.0))

    def summary(self) -> str:
        head = (f"measured flutter margin ({self.method + ': ' if self.method else ''}"
                f"{self.indicator} vs {self.variable}, degree {self.degree}, "
                f"{self.n_windows} windows up to {self.U_data_max:.1f} m/s)")
        if not self.usable:
            return f"{head}: no estimate: {self.reason}"
        return (f"{head}: U_cr = {self.U_cr:.1f} m/s, {100 * self.level:.0f} % interval "
                f"[{self.U_lo:.1f}, {self.U_hi:.1f}] m/s (chi2/dof {self.birge:.2f})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN as None)."""
        num = lambda x: float(x) if math.isfinite(x) else None  # noqa: E731
        return {"usable": self.usable, "reason": self.reason, "indicator": self.indicator,
                "variable": self.variable, "degree": self.degree, "level": self.level,
                "U_cr_mps": num(self.U_cr), "U_lo_mps": num(self.U_lo), "U_hi_mps": num(self.U_hi),
                "windows": self.n_windows, "U_data_max_mps": num(self.U_data_max), "birge": num(self.birge),
                "U_mps": self.U.tolist(), "y": self.y.tolist(), "y_std": self.y_std.tolist(),
                "coef": self.coef.tolist(), "notes": self.notes, "method": self.method or None}

    def plot(self, png: str, U_cr_predicted: float | None = None) -> None:
        """Indicator vs U with error bars, the fit and its band, the interval and the predicted U_cr
        (:func:`~.measured_plot.plot_measured`)."""
        plot_measured(self, png, U_cr_predicted)


def _design(U: np.ndarray, variable: str, degree: int) -> np.ndarray:
    x = U if variable == "U" else U * U
    return np.vander(x, degree + 1, increasing=True)


def extrapolate(U, y, y_std, *, indicator: str = "damping", variable: str = "U", degree: int = 1,
                level: float = 0.95, U_search_max: float | None = None, max_ratio: float = 2.0,
                min_windows: int | None = None, notes: Sequence[str] = (), weights: str = "stated",
                pool_rel: float = 0.05) -> MeasuredMargin:
    """Weighted polynomial regression of an indicator on the mean speed and its zero crossing with Fieller's
    confidence set (module docstring, steps 3-4).

    Parameters
    ----------
    U, y, y_std : array_like (n,)
        Mean speeds [m/s], indicator values and standard uncertainties (> 0).
    variable : {"U", "U2"}
        Regression variable (speed or its square).
    degree : int
        Polynomial degree (1 or 2).
    level : float
        Confidence level of the interval (two-sided).
    U_search_max : float, optional
        Highest speed searched for the interval's upper end [m/s] (default ``2 max_ratio`` x the highest
        measured speed; an interval reaching it is unbounded).
    max_ratio : float
        Refuse an estimate beyond this multiple of the highest measured speed.
    min_windows : int, optional
        Fewest windows (default degree + 4: at least 3 degrees of freedom).
    notes : sequence of str
        Carried into the result.
    weights : {"stated", "pooled"}
        The variance of a window: its own, or pooled over the windows within ``pool_rel`` of its speed
        (module docstring, step 3).
    pool_rel : float
        Relative speed band of the pooling.
    """
    if weights not in ("pooled", "stated"):
        raise ValueError(f"measured margin: weights must be 'pooled' or 'stated', got {weights!r}")
    if variable not in ("U", "U2"):
        raise ValueError(f"measured margin: variable must be 'U' or 'U2', got {variable!r}")
    if degree not in (1, 2):
        raise ValueError(f"measured margin: degree must be 1 or 2, got {degree!r}")
    if not 0.5 <= level < 1:
        raise ValueError(f"measured margin: level must be in [0.5, 1), got {level!r}")
    if not (math.isfinite(max_ratio) and max_ratio > 1):
        raise ValueError(f"measured margin: max_ratio must be > 1, got {max_ratio!r}")
    U, y, s = (np.asarray(a, float).ravel() for a in (U, y, y_std))
    if not (len(U) == len(y) == len(s)):
        raise ValueError(f"measured margin: {len(U)} speeds, {len(y)} values, {len(s)} uncertainties")
    ok = np.isfinite(U) & np.isfinite(y) & np.isfinite(s) & (s > 0)
    notes = list(notes)
    if (~ok).any():
        notes.append(f"{int((~ok).sum())} window(s) with a non-finite value or uncertainty: left out")
    U, y, s = U[ok], y[ok], s[ok]
    res = MeasuredMargin(False, "", indicator, variable, degree, level, U=U, y=y, y_std=s, notes=notes)
    p = degree + 1
    n_min = max(p + 3, min_windows or 0)
    if len(U) < n_min:
        res.reason = f"{len(U)} usable window(s), at least {n_min} needed for a degree-{degree} fit"
        return res
    if np.unique(np.round(U, 1)).size < p + 1:
        res.reason = f"only {np.unique(np.round(U, 1)).size} distinct mean speeds: a degree-{degree} fit " \
                     f"needs at least {p + 1}"
        return res
    U_top = float(U.max())
    if U.max() - U.min() < 0.25 * U_top:
        res.reason = (f"mean speeds span only {U.min():.1f}..{U_top:.1f} m/s (less than a quarter of the "
                      "highest): the trend is not resolved")
        return res
    if weights == "pooled":
        near = np.abs(U[:, None] - U[None, :]) <= pool_rel * U[:, None]
        s = np.sqrt((near * s[None, :] ** 2).sum(axis=1) / near.sum(axis=1))
        res.y_std = s
    floor = STD_FLOOR * float(np.median(s))
    if (s < floor).any():
        res.notes.append(f"{int((s < floor).sum())} uncertainty(ies) raised to the floor {floor:.3g} "
                         f"({STD_FLOOR:g} x the median)")
        s = np.maximum(s, floor)
        res.y_std = s
    X = _design(U, variable, degree)
    w = 1.0 / s ** 2
    A = X.T @ (w[:, None] * X)
    try:
        cov = np.linalg.inv(A)
    except np.linalg.LinAlgError:
        res.reason = "the regression is singular (speeds too close together)"
        return res
    coef = cov @ (X.T @ (w * y))
    dof = len(U) - p
    chi2 = float(np.sum(w * (y - X @ coef) ** 2))
    res.birge = chi2 / dof
    cov = cov * max(1.0, res.birge)
    from scipy import stats  # lazy: 0.4 s with scipy.optimize at every node's start; used per fit only
    tq = float(stats.t.ppf(0.5 + 0.5 * level, dof))
    res.coef, res.cov, res.t_quantile = coef, cov, tq
    U_far = U_search_max if U_search_max is not None else 2.0 * max_ratio * U_top
    return _crossing(res, U_top, U_far, max_ratio)


def _crossing(res: MeasuredMargin, U_top: float, U_far: float, max_ratio: float) -> MeasuredMargin:
    """Point estimate and Fieller set of the fitted indicator's zero crossing above the data."""
    from scipy import optimize  # lazy: see the fit's scipy.stats import
    tq = res.t_quantile
    d = np.polynomial.polynomial.polyder(res.coef)
    x_top = U_top if res.variable == "U" else U_top ** 2
    slope = float(np.polynomial.polynomial.polyval(x_top, d))
    y_top, s_top = (float(v[0]) for v in res.curve(np.array([U_top])))
    if y_top <= 0:
        res.reason = (f"the fitted {res.indicator} is already <= 0 at the highest measured speed "
                      f"{U_top:.1f} m/s ({y_top:.3g}): the data show no stable margin")
        return res
    if not slope < 0:
        res.reason = (f"the {res.indicator} does not fall with the speed at {U_top:.1f} m/s (fitted slope "
                      f"{slope:+.3g} per {'m/s' if res.variable == 'U' else 'm^2/s^2'}): no zero crossing "
                      "to extrapolate" + (" (hard, coupled flutter shows in the ZW margin of the mode pair, "
                                          "not in one mode's damping)" if res.indicator != "zw" else ""))
        return res
    g = np.linspace(U_top, U_far, 2001)
    yh, sh = res.curve(g)
    f = lambda u: float(res.curve(np.array([u]))[0][0])  # noqa: E731
    cross = np.flatnonzero((yh[:-1] > 0) & (yh[1:] <= 0))
    inside = yh ** 2 <= (tq * sh) ** 2
    if not len(cross) or g[cross[0]] > max_ratio * U_top:
        lo = float(g[np.argmax(inside)]) if inside.any() else math.nan
        res.reason = (f"the fitted {res.indicator} does not reach zero below {max_ratio * U_top:.1f} m/s "
                      f"({max_ratio:g} x the highest measured speed)"
                      + (f"; the data put U_cr above {lo:.1f} m/s at {100 * res.level:.0f} %"
                         if math.isfinite(lo) else ""))
        res.U_lo = lo
        return res
    k = int(cross[0])
    U_hat = float(optimize.brentq(f, g[k], g[k + 1]))
    # the connected part of the confidence set around the estimate
    j = int(np.searchsorted(g, U_hat))
    j = min(max(j, 0), len(g) - 1)
    if not inside[j]:
        inside[j] = True
    a = j
    while a > 0 and inside[a - 1]:
        a -= 1
    b = j
    while b < len(g) - 1 and inside[b + 1]:
        b += 1

    def h(u: float) -> float:  # < 0 inside the confidence set
        yu, su = res.curve(np.array([u]))
        return float(yu[0] ** 2 - (tq * su[0]) ** 2)

    lo = float(g[a]) if a == 0 else float(optimize.brentq(h, g[a - 1], g[a]))
    if b == len(g) - 1:
        res.U_lo = lo
        res.reason = (f"the {100 * res.level:.0f} % interval is unbounded above (reaches the search limit "
                      f"{U_far:.1f} m/s): U_cr is only known to exceed {lo:.1f} m/s")
        return res
    hi = float(optimize.brentq(h, g[b], g[b + 1]))
    if a == 0:
        res.notes.append(f"the interval reaches down to the highest measured speed {U_top:.1f} m/s (the "
                         "indicator there is not significantly above zero)")
    res.usable, res.U_cr, res.U_lo, res.U_hi = True, U_hat, lo, hi
    res.reason = "ok"
    return res


def measured_margin(windows: Iterable[WindowEstimate], *, model_modes: Sequence[int] | None = None,
                    f_hz: Sequence[float] | None = None, indicator: str | None = None,
                    variable: str | None = None, degree: int | None = None,
                    sector: tuple[float, float] | None = None, U_min: float = 0.0, rel_df: float = 0.15,
                    level: float = 0.95, max_ratio: float = 2.0, U_search_max: float | None = None,
                    weights: str | None = None, U_min_rel: float | None = None,
                    method: str | None = None) -> MeasuredMargin:
    """The measured flutter margin of a set of OMA windows (module docstring).

    Parameters
    ----------
    windows : iterable of WindowEstimate
    model_modes, f_hz : sequence, optional
        The critical mode (one) or the coupled pair (two): model mode indices (the tracker's pairing) and/or
        reference frequencies [Hz] (:func:`indicator_series`).
    indicator : str, optional
        Default ``damping`` for one mode, ``zw`` for a pair.
    variable, degree : optional
        Regression; default linear in U for ``damping``/``decay_rate``, quadratic in U for ``zw``.
    method : str, optional
        A named method (:data:`.measured_methods.MARGIN_METHODS`) instead of ``indicator``, ``variable``,
        ``degree``, ``weights``, ``U_min_rel`` (ValueError with any of them); without it and them
        ``zw_quadratic`` for a pair, ``damping_line_u`` for one mode (the result names it).
    sector : (centre, half width) [rad], optional
        Direction sector (meteorological, wind from).
    U_min, rel_df, level, max_ratio, U_search_max, weights :
        :func:`indicator_series`, :func:`extrapolate`.
    U_min_rel : float, optional
        Leave out the windows below this fraction (in [0, 1)) of the highest selected speed (docstring;
        default 0).
    """
    sel = model_modes if model_modes is not None else f_hz
    if sel is None:
        raise ValueError("measured margin: give the critical mode(s) as model_modes or f_hz")
    method, kw = regression(method, len(sel), indicator=indicator, variable=variable, degree=degree,
                            weights=weights, U_min_rel=U_min_rel)
    U_min_rel = kw.pop("U_min_rel")
    U, y, s, notes = indicator_series(windows, kw["indicator"], model_modes=model_modes, f_hz=f_hz,
                                      rel_df=rel_df, sector=sector, U_min=U_min)
    keep = U >= U_min_rel * (U.max() if len(U) else 0.0)
    if not keep.all():
        notes.append(f"{int((~keep).sum())} window(s) below {U_min_rel:.3g} x the highest speed: left out")
        U, y, s = U[keep], y[keep], s[keep]
    res = extrapolate(U, y, s, **kw, level=level, U_search_max=U_search_max, max_ratio=max_ratio, notes=notes)
    res.method = method
    return res

class MarginHistory:
    """A sliding history of OMA windows for a live measured margin.

    Keeps at most ``max_windows`` windows and none older than ``max_age_s`` before the newest (data time), so
    a disagreement raised by old data is forgotten by itself; :meth:`estimate` runs
    :func:`measured_margin` on what is kept.
    """

    def __init__(self, max_windows: int = 500, max_age_s: float = 30 * 86400.0):
        if max_windows < 1 or not (max_age_s > 0):
            raise ValueError(f"margin history: max_windows ({max_windows}) must be >= 1 and max_age_s "
                             f"({max_age_s}) > 0")
        self.windows: deque[WindowEstimate] = deque(maxlen=int(max_windows))
        self.max_age_s = float(max_age_s)

    def add(self, w: WindowEstimate) -> None:
        """Add a window (and drop those older than ``max_age_s`` before the newest)."""
        self.windows.append(w)
        newest = max(x.t_s for x in self.windows if math.isfinite(x.t_s)) if math.isfinite(w.t_s) else None
        if newest is not None:
            while self.windows and math.isfinite(self.windows[0].t_s) and \
                    self.windows[0].t_s < newest - self.max_age_s:
                self.windows.popleft()

    def __len__(self) -> int:
        return len(self.windows)

    def estimate(self, **kw: Any) -> MeasuredMargin:
        """:func:`measured_margin` of the kept windows (keywords as there)."""
        return measured_margin(list(self.windows), **kw)
