"""Long-term response statistics: wind climate, full long-term integration, IFORM environmental contour.

Climate
    Weibull mean speed per direction sector (``climate: sectors: [{direction_deg, width_deg, probability,
    k, A_mps}]``): the 10-min (short-term period T) mean speed in sector s has ``P(U > u | s) =
    exp(-(u / A_s)^k_s)``; the sector probabilities sum to 1. Each study direction must lie in one sector;
    a sector's probability is split evenly between the study directions inside it (the discrete direction
    integral). A sector without a study direction, or a study direction outside all sectors, is refused.

Short-term extreme (given U, theta)
    Zero-mean Gaussian response with std ``sigma`` and zero up-crossing rate ``nu`` (from the FD case), the
    maxima in T as Poisson up-crossings of a Rayleigh-tailed process (the asymptotic form that gives the
    Davenport/Gumbel peak factor): ``P(X_max > x) = 1 - exp(-nu T exp(-x^2 / 2 sigma^2))``
    (``model='poisson'``); ``model='rayleigh'`` is one Rayleigh peak per period (used for the closed-form
    check).

Full long-term integration
    ``P_LT(X > x) = sum_d w_d int_0^inf P(X > x | u, d) f_W(u | s(d)) du`` per short-term period T; the
    N-year value solves ``P_LT(X > x_N) = T / (N year)``. ``sigma(U)`` and ``nu(U)`` per direction are
    interpolated log-log between the study's speeds and extrapolated by the power law of the two outermost
    speeds (buffeting grows about as U^2 .. U^3; the extrapolation is an assumption, visible in the report
    as the share of the integral from beyond the highest study speed). The U integral is a 4000-point
    trapezoidal rule up to the Weibull quantile at 1e-14.

Design direction
    The direction with the largest share ``w_d P(X > x_N | d)`` of the exceedance at the N-year value.

IFORM (inverse first-order reliability, Winterstein et al. 1993)
    Per direction, the contour of reliability index ``beta = Phi^-1(1 - T / (N year))`` in the standard
    normal space of (U | sector, short-term extreme | U) mapped back by Rosenblatt; the N-year value is the
    largest short-term extreme on the contour, the design value the largest over the directions. Assumptions:
    a linear limit state in the normal space (it neglects the curvature of the failure surface and part of
    the short-term variability), and the whole exceedance budget given to each direction (conservative for
    the directional mix: on the small test study IFORM is 7-9 % above the full integration). The report
    prints both side by side.

Sampling uncertainty
    Both methods are deterministic given sigma(U, theta); the uncertainty is in the climate parameters and the
    study grid (interpolation). :func:`monte_carlo_exceedance` gives a brute-force estimate with its binomial
    standard error for checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any

import numpy as np

from skewwind_ros.configkit import ConfigError, build, check_keys, option

__all__ = ["Sector", "Climate", "LongTermSettings", "climate_from_mapping", "short_term_exceedance",
           "short_term_quantile", "ResponseModel", "longterm_exceedance", "n_year_value", "iform_value",
           "monte_carlo_exceedance", "YEAR_S"]

YEAR_S = 365.25 * 86400.0


@dataclass(frozen=True)
class Sector:
    """A direction sector of the climate: centre and width [deg], probability [-], Weibull k [-], A [m/s]."""

    direction_deg: float = option(0.0, ge=-360.0, le=360.0, unit="deg")
    width_deg: float = option(30.0, gt=0.0, le=360.0, unit="deg")
    probability: float = option(0.0, ge=0.0, le=1.0)
    k: float = option(2.0, gt=0.2, le=20.0)
    A_mps: float = option(10.0, gt=0.0, le=100.0, unit="m/s")

    def contains(self, d_deg: float) -> bool:
        off = (float(d_deg) - self.direction_deg + 180.0) % 360.0 - 180.0
        return -0.5 * self.width_deg <= off < 0.5 * self.width_deg


@dataclass(frozen=True)
class Climate:
    """Weibull mean speed per direction sector (module docstring)."""

    sectors: tuple[Sector, ...]

    def sector_of(self, d_deg: float, file: str = "<climate>") -> int:
        """Index of the sector containing direction ``d_deg`` [deg]; ConfigError if none."""
        for i, s in enumerate(self.sectors):
            if s.contains(d_deg):
                return i
        raise ConfigError(file, "grid.direction_deg", d_deg, "direction outside the climate (no sector "
                          "contains it)")

    def direction_weights(self, dirs_deg, file: str = "<climate>") -> tuple[np.ndarray, np.ndarray]:
        """(w_d, sector index) for the study directions: each sector's probability split evenly."""
        idx = np.array([self.sector_of(d, file) for d in dirs_deg], dtype=int)
        w = np.zeros(len(idx))
        for s, sec in enumerate(self.sectors):
            n = int(np.sum(idx == s))
            if n == 0 and sec.probability > 0:
                raise ConfigError(file, f"climate.sectors[{s}]", sec.direction_deg,
                                  "a sector with probability > 0 has no study direction")
            w[idx == s] = sec.probability / max(n, 1)
        return w, idx


@dataclass(frozen=True)
class LongTermSettings:
    """``longterm:`` return periods [yr], response quantities and the short-term model."""

    return_period_yr: tuple[float, ...] = option((50.0, 100.0), gt=0.0, le=1e6, unit="yr")
    quantities: tuple[str, ...] = option(("y", "z", "rx"), check=lambda q: None if q in ("y", "z", "rx") else
                                         "must be one of ['y', 'z', 'rx']")
    short_term: str = option("poisson", choices=("poisson", "rayleigh"))


def climate_from_mapping(data: Any, file: str = "<dict>") -> Climate:
    """A :class:`Climate` from ``{sectors: [...]}``; probabilities must sum to 1, sectors must not overlap."""
    if not isinstance(data, dict):
        raise ConfigError(file, "climate", data, "must be a mapping with 'sectors'")
    check_keys(data, ("sectors",), file, "climate")
    raw = data.get("sectors")
    if not isinstance(raw, list) or not raw:
        raise ConfigError(file, "climate.sectors", raw, "must be a non-empty list of sectors")
    secs = tuple(build(Sector, s, file, f"climate.sectors[{i}]") for i, s in enumerate(raw))
    tot = sum(s.probability for s in secs)
    if abs(tot - 1.0) > 1e-6:
        raise ConfigError(file, "climate.sectors", round(tot, 9), "sector probabilities must sum to 1")
    if sum(s.width_deg for s in secs) > 360.0 + 1e-9:
        raise ConfigError(file, "climate.sectors", why="sectors overlap (widths sum to more than 360 deg)")
    return Climate(secs)


# ----------------------------------------------------------------------------------------- short term
def short_term_exceedance(x, sigma, nu, T: float, model: str = "poisson") -> np.ndarray:
    """``P(X_max > x)`` in a period T [s] for std ``sigma`` and up-crossing rate ``nu`` [Hz] (module doc)."""
    x, s, n = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, sigma, nu)))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        e = np.where(s > 0, np.exp(-0.5 * (x / np.where(s > 0, s, 1.0)) ** 2), 0.0)
        if model == "rayleigh":
            return e
        if model != "poisson":
            raise ValueError(f"short-term model must be 'poisson' or 'rayleigh', got {model!r}")
        return -np.expm1(-n * T * e)


def short_term_quantile(q, sigma, nu, T: float, model: str = "poisson") -> np.ndarray:
    """Inverse of the short-term extreme CDF: x with ``P(X_max <= x) = q``."""
    q, s, n = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (q, sigma, nu)))
    with np.errstate(divide="ignore", invalid="ignore"):
        if model == "rayleigh":
            return s * np.sqrt(-2.0 * np.log1p(-q))
        lq = -np.log(q)  # nu T exp(-x^2/2s^2) = -ln q
        r = n * T / lq
        return np.where(r > 1.0, s * np.sqrt(2.0 * np.log(np.maximum(r, 1.0))), 0.0)


@dataclass
class ResponseModel:
    """sigma(U) and nu(U) per direction from a study: ``U_mps (n_U,)``, ``sigma, nu (n_dir, n_U)``.

    Interpolated log-log in U, extrapolated by the power law of the outer two speeds (module docstring).
    """

    directions_deg: np.ndarray
    U_mps: np.ndarray
    sigma: np.ndarray
    nu: np.ndarray
    notes: list = field(default_factory=list)

    def __post_init__(self):
        self.directions_deg = np.asarray(self.directions_deg, dtype=float)
        self.U_mps = np.asarray(self.U_mps, dtype=float)
        self.sigma = np.atleast_2d(np.asarray(self.sigma, dtype=float))
        self.nu = np.atleast_2d(np.asarray(self.nu, dtype=float))
        nd, nu_ = self.directions_deg.size, self.U_mps.size
        if self.sigma.shape != (nd, nu_) or self.nu.shape != (nd, nu_):
            raise ValueError(f"ResponseModel: sigma and nu must be ({nd}, {nu_})")
        if nu_ < 2 or np.any(np.diff(self.U_mps) <= 0) or np.any(self.U_mps <= 0):
            raise ValueError("ResponseModel: needs at least 2 mean speeds, increasing and > 0 (the U "
                             "integral interpolates between them)")
        if not (np.all(np.isfinite(self.sigma)) and np.all(self.sigma > 0)):
            raise ValueError("ResponseModel: sigma must be finite and > 0 at every (direction, U)")

    def at(self, d: int, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(sigma, nu) of direction index ``d`` at speeds ``u`` [m/s]."""
        lu = np.log(np.maximum(np.asarray(u, dtype=float), 1e-9))
        lU = np.log(self.U_mps)
        out = []
        for y, floor in ((self.sigma[d], 1e-300), (np.maximum(self.nu[d], 1e-12), 1e-12)):
            ly = np.log(np.maximum(y, floor))
            v = np.interp(lu, lU, ly)
            lo_s = (ly[1] - ly[0]) / (lU[1] - lU[0])
            hi_s = (ly[-1] - ly[-2]) / (lU[-1] - lU[-2])
            v = np.where(lu < lU[0], ly[0] + lo_s * (lu - lU[0]), v)
            v = np.where(lu > lU[-1], ly[-1] + hi_s * (lu - lU[-1]), v)
            out.append(np.exp(v))
        return out[0], out[1]


def _u_grid(sec: Sector, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Speeds and Weibull pdf x trapezoid weights up to the 1e-14 quantile."""
    from scipy import stats  # lazy: a study worker needs none of scipy.stats/optimize
    u_hi = sec.A_mps * (-math.log(1e-14)) ** (1.0 / sec.k)
    u = np.linspace(0.0, u_hi, n + 1)[1:]
    pdf = stats.weibull_min.pdf(u, sec.k, scale=sec.A_mps)
    w = np.full(u.size, u[1] - u[0])
    w[-1] *= 0.5
    return u, pdf * w


def longterm_exceedance(x: float, model: ResponseModel, climate: Climate, T: float,
                        st_model: str = "poisson", per_direction: bool = False):
    """``P_LT(X > x)`` per short-term period T [s] (module docstring); with ``per_direction`` also the
    (n_dir,) terms ``w_d P(X > x | d)`` (their sum is the total)."""
    w, idx = climate.direction_weights(model.directions_deg)
    terms = np.zeros(w.size)
    for d in range(w.size):
        u, pw = _u_grid(climate.sectors[idx[d]])
        s, n = model.at(d, u)
        terms[d] = w[d] * float(np.dot(pw, short_term_exceedance(x, s, n, T, st_model)))
    return (terms.sum(), terms) if per_direction else terms.sum()


def _solve(fun, target: float, scale: float) -> float:
    """x > 0 with fun(x) = target for a decreasing fun (bracketed on a log scale)."""
    from scipy import optimize  # lazy: a study worker needs none of scipy.stats/optimize
    lo, hi = 1e-6 * scale, scale
    while fun(hi) > target:
        hi *= 2.0
        if hi > 1e6 * scale:
            raise ValueError("n_year_value: no finite N-year value (the response grows without bound)")
    lx = optimize.brentq(lambda v: math.log(max(fun(math.exp(v)), 1e-300)) - math.log(target),
                         math.log(lo), math.log(hi), xtol=1e-12, rtol=1e-12)
    return math.exp(lx)


def n_year_value(N_yr: float, model: ResponseModel, climate: Climate, T: float,
                 st_model: str = "poisson") -> tuple[float, np.ndarray]:
    """(x_N, share of each direction in the exceedance at x_N) by the full long-term integration."""
    p = T / (N_yr * YEAR_S)
    x = _solve(lambda v: longterm_exceedance(v, model, climate, T, st_model), p, float(model.sigma.max()))
    tot, terms = longterm_exceedance(x, model, climate, T, st_model, per_direction=True)
    return x, terms / tot


def direction_n_year(N_yr: float, model: ResponseModel, climate: Climate, T: float,
                     st_model: str = "poisson") -> np.ndarray:
    """(n_dir,) N-year value as if the wind always came from that direction (its sector's Weibull)."""
    p = T / (N_yr * YEAR_S)
    _, idx = climate.direction_weights(model.directions_deg)
    out = np.zeros(model.directions_deg.size)
    for d in range(out.size):
        u, pw = _u_grid(climate.sectors[idx[d]])
        s, n = model.at(d, u)
        def fun(v, pw=pw, s=s, n=n):
            return float(np.dot(pw, short_term_exceedance(v, s, n, T, st_model)))
        out[d] = _solve(fun,
                        p, float(model.sigma[d].max()))
    return out


def iform_value(N_yr: float, model: ResponseModel, climate: Climate, T: float, st_model: str = "poisson",
                n_angles: int = 720) -> tuple[float, np.ndarray]:
    """(design value, (n_dir,) per-direction contour maxima) by IFORM (module docstring)."""
    from scipy import stats  # lazy: a study worker needs none of scipy.stats/optimize
    beta = float(stats.norm.isf(T / (N_yr * YEAR_S)))
    ph = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    u1, u2 = beta * np.cos(ph), beta * np.sin(ph)
    _, idx = climate.direction_weights(model.directions_deg)
    out = np.zeros(model.directions_deg.size)
    for d in range(out.size):
        sec = climate.sectors[idx[d]]
        U = stats.weibull_min.isf(stats.norm.sf(u1), sec.k, scale=sec.A_mps)
        s, n = model.at(d, U)
        out[d] = float(np.max(short_term_quantile(stats.norm.cdf(u2), s, n, T, st_model)))
    return float(out.max()), out


def monte_carlo_exceedance(x: float, model: ResponseModel, climate: Climate, T: float, n: int,
                           seed: int = 0, st_model: str = "poisson") -> tuple[float, float]:
    """Brute-force ``P_LT(X > x)``: n short-term periods sampled from the climate and the short-term
    distribution; returns (estimate, binomial standard error)."""
    rng = np.random.default_rng(seed)
    w, idx = climate.direction_weights(model.directions_deg)
    d = rng.choice(w.size, size=n, p=w / w.sum())
    hits = 0
    for k in range(w.size):
        m = int(np.sum(d == k))
        if m == 0:
            continue
        sec = climate.sectors[idx[k]]
        U = sec.A_mps * rng.weibull(sec.k, size=m)
        s, nu = model.at(k, U)
        X = short_term_quantile(rng.uniform(size=m), s, nu, T, st_model)
        hits += int(np.sum(X > x))
    p = hits / n
    return p, math.sqrt(max(p * (1 - p), 1.0 / n) / n)
