"""Frequency grids that resolve every modal peak, with an embedded error estimate (sec. 5.2, eq. 136).

The integrand of ``sigma^2 = int_0^f_max S(f) df`` is a sum of narrow resonance peaks (half-power half-width
``gamma = zeta f_r`` around each damped in-wind natural frequency ``f_r``: 1e-4 Hz for the first mode of the
default bridge) on a smooth background. A linear grid needs ``f_max / gamma_min`` points to see every peak;
this module spends the points where the integrand varies instead.

Rule: the **midpoint rule in a mapped coordinate** ``x(f)`` whose density ``rho = dx/df`` is one unit per peak
(a Cauchy/Lorentz density of the peak's half-width, which is exactly the shape of ``|H|^2`` near a lightly
damped peak, so the integrand ``S / rho`` is nearly flat across it), ``t`` units per e-fold of the distance
from each peak (its tails and the hand-over to the next peak), a logarithmic background towards ``f -> 0``
(the quasi-static part, where the coherence of long separations changes fast), a uniform one to ``f_max``::

    rho(f) = sum_p [(gamma_p / pi) / r_p^2 + (t / pi) / r_p] + b / (f + f_ref) + c / f_max,
             r_p^2 = (f - f_p)^2 + gamma_p^2
    int_0^f_max S(f) df = int_0^X S(f(x)) / rho(f(x)) dx ~ sum_k h S(f_k) / rho(f_k),   x_k = (k + 1/2) h

with ``N`` cells of width ``h = X / N``, ``N`` the multiple of 3 nearest above ``points_per_peak * X``. The
weights ``h / rho(f_k)`` are positive and sum to ``f_max`` up to the rule's error; no point lies at f = 0.
Peaks closer than half a half-width are merged (``cluster_peaks``).

Error estimate: the midpoint rule on every third point (``N / 3`` cells of width ``3 h``) is **nested** in the
full one (the midpoint of a cell of width 3h is the midpoint of its middle sub-cell), so both come from one
pass. With the midpoint rule's ``h^2`` error (Richardson), ``I_N - I = (I_N - I_{N/3}) / 8``: the estimate
reported per response quantity (``FDResult.convergence``). Convergence here is faster than h^2, so the
estimate is conservative: on the default bridge it says <= 1 % where the actual error is <= 0.25 %. The tests
check it against independently converged values (a dense linear grid, and the SDOF closed form
``int_0^inf |H|^2 df = 1 / (8 zeta omega^3)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: default points per unit of the mapped coordinate (one unit = one modal peak); on the default bridge (100
#: modes, 339 points) every nodal std is then within 0.25 % of the converged value (BENCHMARKS.md)
POINTS_PER_PEAK = 2.0
#: background density: units per e-fold of (f + f_ref) towards f = 0 (quasi-static part), and in total
#: uniformly over [0, f_max] (the mass line above the peaks, for accelerations)
LOG_BACKGROUND = 0.5
LINEAR_BACKGROUND = 4.0
#: units per e-fold of the distance from each peak, ``t / (pi sqrt((f - f_p)^2 + gamma^2))``: resolves the
#: tails and the hand-over from one peak to the next (without it the error jumps between 0.1 and 3 % with the
#: point count on the default bridge; with it, it falls steadily)
TAIL = 0.3
#: floor on the damping ratio that sets a peak's half-width (an undamped mode needs an infinitely dense grid)
ZETA_MIN = 1e-3


@dataclass(frozen=True)
class FrequencyGrid:
    """Quadrature grid for ``int_0^f_max g(f) df ~ sum_k weights[k] g(freqs_hz[k])``.

    Attributes
    ----------
    freqs_hz : (n,) strictly increasing frequencies > 0 [Hz].
    weights : (n,) positive quadrature weights [Hz].
    weights_check : (n,) weights of the nested coarser rule (every third point, zero elsewhere) [Hz]: the
        error estimate is ``(I - I_check) / 8``.
    peaks_hz, peaks_gamma_hz : (n_p,) centres and half-widths of the (clustered) peaks the grid resolves [Hz].
    f_max : upper limit of the integral [Hz].
    points_per_peak : points per unit of the mapped coordinate.
    """

    freqs_hz: np.ndarray
    weights: np.ndarray
    weights_check: np.ndarray
    peaks_hz: np.ndarray
    peaks_gamma_hz: np.ndarray
    f_max: float
    points_per_peak: float

    def __len__(self) -> int:
        return int(self.freqs_hz.size)

    def describe(self) -> str:
        """One line: points, peaks, range."""
        return (f"{len(self)} frequencies on [0, {self.f_max:.3g}] Hz resolving {self.peaks_hz.size} peaks "
                f"({self.points_per_peak:g} per peak; half-widths {self.peaks_gamma_hz.min():.2g}-"
                f"{self.peaks_gamma_hz.max():.2g} Hz)")


def cluster_peaks(f_hz, zeta, zeta_min: float = ZETA_MIN) -> tuple[np.ndarray, np.ndarray]:
    """Merge peaks closer than half a half-width (one peak to the grid); returns (centres, half-widths) [Hz].

    Parameters
    ----------
    f_hz : (n,) damped natural frequencies > 0 [Hz]; zeta : (n,) damping ratios (floored at ``zeta_min``).
    """
    f = np.asarray(f_hz, dtype=float)
    z = np.maximum(np.asarray(zeta, dtype=float), zeta_min)
    ok = np.isfinite(f) & (f > 0) & np.isfinite(z)
    f, z = f[ok], z[ok]
    order = np.argsort(f)
    f, g = f[order], (z * f)[order]
    centres, widths = [], []
    lo = hi = gw = None
    for fi, gi in zip(f, g):
        if hi is not None and fi - lo < 0.5 * min(gi, gw):  # within a quarter of the half-power band
            hi, gw = fi, max(gw, gi)
            continue
        if hi is not None:
            centres.append(0.5 * (lo + hi))
            widths.append(gw + 0.5 * (hi - lo))
        lo = hi = fi
        gw = gi
    if hi is not None:
        centres.append(0.5 * (lo + hi))
        widths.append(gw + 0.5 * (hi - lo))
    return np.asarray(centres), np.asarray(widths)


def _density(f: np.ndarray, pk: np.ndarray, gm: np.ndarray, b: float, f_ref: float, c: float,
             f_max: float, t: float) -> np.ndarray:
    """``rho(f) = dx/df`` [1/Hz] (module docstring)."""
    r2 = (f[:, None] - pk[None]) ** 2 + gm**2
    return ((gm / np.pi) / r2 + (t / np.pi) / np.sqrt(r2)).sum(axis=1) + b / (f + f_ref) + c / f_max


def _coordinate(f: np.ndarray, pk: np.ndarray, gm: np.ndarray, b: float, f_ref: float, c: float,
                f_max: float, t: float) -> np.ndarray:
    """``x(f) - x(0)`` (dimensionless)."""
    u, u0 = (f[:, None] - pk[None]) / gm, pk / gm
    at = (np.arctan(u) + np.arctan(u0)[None] + t * (np.arcsinh(u) + np.arcsinh(u0)[None])).sum(axis=1)
    return at / np.pi + b * np.log1p(f / f_ref) + c * f / f_max


def peak_grid(peaks_hz, peaks_gamma_hz, f_max: float, points_per_peak: float = POINTS_PER_PEAK,
              log_background: float = LOG_BACKGROUND,
              linear_background: float = LINEAR_BACKGROUND, tail: float = TAIL) -> FrequencyGrid:
    """Grid resolving peaks at ``peaks_hz`` with half-widths ``peaks_gamma_hz`` on ``[0, f_max]`` [Hz].

    See the module docstring for the rule; ``points_per_peak`` scales the whole grid (the background too).
    """
    pk = np.asarray(peaks_hz, dtype=float).ravel()
    gm = np.asarray(peaks_gamma_hz, dtype=float).ravel()
    f_max = float(f_max)
    if not (np.isfinite(f_max) and f_max > 0):
        raise ValueError(f"f_max must be > 0 Hz, got {f_max!r}")
    if pk.shape != gm.shape or np.any(~np.isfinite(pk)) or np.any(pk <= 0) or np.any(~(gm > 0)):
        raise ValueError("peaks_hz / peaks_gamma_hz: expected equal-length arrays of finite values > 0")
    if not (np.isfinite(points_per_peak) and points_per_peak > 0):
        raise ValueError(f"points_per_peak must be > 0, got {points_per_peak!r}")
    keep = pk < f_max + 3 * gm  # peaks above f_max still shape the grid's upper end through their tails
    pk, gm = pk[keep], gm[keep]
    f_ref = (pk.min() if pk.size else f_max) / 20.0
    args = (pk, gm, log_background, f_ref, linear_background, f_max, tail)
    X = float(_coordinate(np.array([f_max]), *args)[0])
    n = 3 * max(3, int(np.ceil(points_per_peak * X / 3.0)))
    h = X / n
    x = (np.arange(n) + 0.5) * h
    # invert the monotone x(f): interpolation on a table that resolves every peak, then Newton steps
    tab = [np.linspace(0.0, f_max, 257), f_ref * np.expm1(np.linspace(0.0, np.log1p(f_max / f_ref), 129))]
    th = np.linspace(-1.55, 1.55, 33)
    tab += [p + g * np.tan(th) for p, g in zip(pk, gm)]
    ft = np.unique(np.clip(np.concatenate(tab), 0.0, f_max))
    f = np.interp(x, _coordinate(ft, *args), ft)
    for _ in range(4):
        f = np.clip(f - (_coordinate(f, *args) - x) / _density(f, *args), 0.0, f_max)
    rho = _density(f, *args)
    w = h / rho
    wc = np.zeros(n)
    wc[1::3] = 3 * h / rho[1::3]
    if np.any(np.diff(f) <= 0) or f[0] <= 0:
        raise ValueError("peak_grid: the mapped frequencies are not strictly increasing (peaks narrower than "
                         "round-off?)")
    return FrequencyGrid(freqs_hz=f, weights=w, weights_check=wc, peaks_hz=pk, peaks_gamma_hz=gm, f_max=f_max,
                         points_per_peak=float(points_per_peak))


def modal_terms_at(X, f: np.ndarray, nm: int, name: str, rows: slice | None = None) -> np.ndarray | None:
    """Modal aeroelastic terms ``X`` at the frequencies ``f`` [Hz]: None (none), ``(nm, nm)`` (constant, as
    is), a callable ``f -> (n_f, nm, nm)`` (checked), or, when ``rows`` is given, an ``(N, nm, nm)`` array of
    which ``X[rows]`` belongs to ``f`` (the FD chunks); anything else raises naming ``name``."""
    if X is None:
        return None
    if callable(X):
        out = np.asarray(X(f))
        if out.shape != (f.size, nm, nm):
            raise ValueError(f"{name}(f): expected ({f.size}, {nm}, {nm}), got {out.shape}")
        return out
    out = np.asarray(X)
    if out.shape == (nm, nm):
        return out
    if rows is not None and out.ndim == 3 and out.shape[1:] == (nm, nm):
        return out[rows]
    alt = f"(n_f, {nm}, {nm})" if rows is not None else f"a callable f -> (n_f, {nm}, {nm}) for the grid"
    raise ValueError(f"{name}: expected ({nm}, {nm}) or {alt}, got {out.shape}")


def _matrices_at(X, f: np.ndarray, nm: int, name: str) -> np.ndarray:
    """:func:`modal_terms_at` as (n_f, nm, nm) (zeros for None)."""
    out = modal_terms_at(X, f, nm, name)
    return np.zeros((f.size, nm, nm)) if out is None else np.broadcast_to(out, (f.size, nm, nm))


def in_wind_modes(modal, K_ae=None, C_ae=None, *, include_hydro: bool = True,
                  iterations: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Damped natural frequencies [Hz] and damping ratios of the modal system in wind (eqs. 131-135).

    Eigenvalues ``lambda`` of ``[lambda^2 (I + dM) + lambda (C + C_ae) + K + K_ae] q = 0`` (the state-space
    form, 2 nm x 2 nm); returns ``Im(lambda) / 2 pi`` and ``-Re(lambda) / |lambda|`` of the ``nm`` eigenvalues
    with positive imaginary part (non-oscillatory and unstable roots are dropped: they make no peak to
    resolve). Frequency-dependent terms (``K_ae``/``C_ae`` as callables ``f -> (n_f, nm, nm)``, pontoon
    tables with ``include_hydro``) are taken at the lowest structural frequency for the eigenproblem, then
    each root is corrected to the terms at its own frequency by first-order perturbation of its diagonal
    entries, ``iterations`` times (accurate to well within a half-power width, which is all the grid needs).
    """
    nm = modal.n_modes
    K0, C0 = np.asarray(modal.K_modal, dtype=float), np.asarray(modal.C_modal, dtype=float)
    hydro = include_hydro and modal.assembled is not None and bool(modal.assembled.freq_items)

    def terms(f):
        Kx = np.real(_matrices_at(K_ae, f, nm, "K_ae")) + K0
        Cx = np.real(_matrices_at(C_ae, f, nm, "C_ae")) + C0
        Mx = np.broadcast_to(np.eye(nm), (f.size, nm, nm))
        if hydro:
            dM, dC = modal.hydro(f)
            Mx, Cx = Mx + dM, Cx + dC
        return Mx, Cx, Kx

    f_ref = np.array([float(modal.freqs_hz.min())])
    M1, C1, K1 = (a[0] for a in terms(f_ref))
    Minv = np.linalg.inv(M1)
    A = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-Minv @ K1, -Minv @ C1]])
    lam, V = np.linalg.eig(A)
    up = lam.imag > 0
    lam, V = lam[up], V[:nm, up]
    freq_dep = callable(K_ae) or callable(C_ae) or hydro
    if freq_dep and lam.size:
        # diagonal of each term in the root's own (normalised) eigenvector: q^H X q
        Vn = V / np.linalg.norm(V, axis=0)
        def rayleigh(X):
            return np.einsum("im,fij,jm->fm", np.conj(Vn), X, Vn) if X.ndim == 3 else np.einsum(
                "im,ij,jm->m", np.conj(Vn), X, Vn)
        m1, c1, k1 = rayleigh(M1), rayleigh(C1), rayleigh(K1)
        lam1 = lam.copy()
        for _ in range(iterations):
            f = np.abs(lam.imag) / (2 * np.pi)
            Mf, Cf, Kf = terms(f)
            dm = np.einsum("im,mij,jm->m", np.conj(Vn), Mf, Vn) - m1
            dc = np.einsum("im,mij,jm->m", np.conj(Vn), Cf, Vn) - c1
            dk = np.einsum("im,mij,jm->m", np.conj(Vn), Kf, Vn) - k1
            lam = lam1 - (lam1**2 * dm + lam1 * dc + dk) / (2 * lam1 * m1 + c1)
    f = lam.imag / (2 * np.pi)
    zeta = -lam.real / np.maximum(np.abs(lam), np.finfo(float).tiny)
    order = np.argsort(f)
    return f[order], zeta[order]


def response_grid(modal, K_ae=None, C_ae=None, *, f_max: float | None = None,
                  points_per_peak: float = POINTS_PER_PEAK, include_hydro: bool = True,
                  zeta_min: float = ZETA_MIN) -> FrequencyGrid:
    """The default converged grid for :func:`~skewwind_ros.structure.frequency.buffeting_response_fd`.

    Parameters
    ----------
    modal : ModalModel
    K_ae, C_ae : ``(nm, nm)`` modal aeroelastic stiffness/damping (added, sign of eqs. 132-133), or callables
        ``f -> (n_f, nm, nm)`` when they depend on frequency; None: still air.
    f_max : upper limit [Hz]; default 1.25 times the highest in-wind natural frequency (the modal model has
        nothing above its modes but the mass line).
    points_per_peak : points per resolved peak (module docstring); the default gives the displacement std of
        the default bridge within ~0.1 % (the error estimate of each result says so for each quantity).
    include_hydro : use the pontoon frequency tables for the in-wind frequencies.
    zeta_min : floor on the damping ratio of a peak's half-width.

    Returns
    -------
    FrequencyGrid
    """
    f, zeta = in_wind_modes(modal, K_ae, C_ae, include_hydro=include_hydro)
    if f.size == 0:
        raise ValueError("response_grid: the modal system in wind has no oscillatory mode (beyond flutter or "
                         "divergence?)")
    pk, gm = cluster_peaks(f, np.where(zeta > 0, zeta, zeta_min), zeta_min)
    fm = 1.25 * float(f.max()) if f_max is None else float(f_max)
    return peak_grid(pk, gm, fm, points_per_peak)


def as_grid(freqs) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, FrequencyGrid | None]:
    """(frequencies, weights, check weights, grid), the last three None for a plain array of frequencies."""
    if isinstance(freqs, FrequencyGrid):
        return freqs.freqs_hz, freqs.weights, freqs.weights_check, freqs
    return np.asarray(freqs, dtype=float), None, None, None

