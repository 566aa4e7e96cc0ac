"""Covariance-driven stochastic subspace identification (SSI-cov) of output-only records, its stabilisation
diagram and the modal indicators (MAC, MPC, MPD) used to read it.

ROS-free (numpy, scipy). Inputs are plain arrays on one uniform time grid [any unit, one per channel]; a NaN
marks a missing sample (a dropout kept as a gap by the import): the output correlations average only the
products of finite samples, so gaps never leak into the estimate. A channel that is all NaN or flat is refused
with its name (drop it before; :mod:`skewwind_ros.identification.oma` does and says so).

Method (Peeters and De Roeck 1999, "Reference-based stochastic subspace identification for output-only modal
analysis", Mech. Syst. Signal Process. 13(6), 855-878, section 3.1; the "covariance-driven" variant):

1. output correlations ``R_k = E[y_{t+k} y_t^T]``, ``k = 1 .. 2i-1`` (their eq. 16 with all outputs as
   references);
2. the block Toeplitz matrix ``T_{1|i}`` of ``i`` block rows, block ``(r, c) = R_{i+r-c}`` (eq. 17), which
   factorises as ``O_i C_i`` (observability times reversed controllability, eq. 18);
3. its SVD ``T = U S V^T``; for a model order ``n`` the first ``n`` singular triplets give
   ``O_i = U_n S_n^{1/2}`` (eq. 19);
4. ``C`` = the first block row of ``O_i``; ``A`` from the shift structure of ``O_i`` in the least-squares
   sense (eq. 20, ``A = O_up^+ O_down``). One QR of the largest ``O_up = Q R`` serves every order (its
   first ``n`` columns are the order-``n`` matrix, so ``A_n = inv(R)[:n, :n] (Q^T O_down)[:n, :n]``), and
   each order costs only an ``n x n`` product and an eigenvalue problem;
5. the discrete eigenvalues ``lambda_d`` of ``A`` give the continuous poles ``mu = ln(lambda_d) f_s``,
   ``f = |mu| / (2 pi)`` [Hz], ``zeta = -Re(mu) / |mu|``, and the mode shapes at the sensors ``phi = C psi``
   (eq. 21-22). Only one pole of each complex-conjugate pair is kept.

Stabilisation diagram: a pole of order ``n`` is *stable* when a pole of the previous order in the list lies
within the frequency, damping and MAC tolerances (:func:`stabilisation`; the classical criteria, e.g.
Peeters and De Roeck 2001, "Stochastic system identification for operational modal analysis: a review",
J. Dyn. Syst. Meas. Control 123(4), 659-667, section 5).

Indicators: MAC (Allemang and Brown 1982), MPC (modal phase collinearity, Pappa, Elliott and Schenk 1993,
"Consistent-mode indicator for the eigensystem realization algorithm", J. Guid. Control Dyn. 16(5), 852-858)
and MPD (mean phase deviation, Reynders, Houbrechts and De Roeck 2012, "Fully automated (operational) modal
analysis", Mech. Syst. Signal Process. 29, 228-250, eq. 8). A real (normal) mode has MPC = 1, MPD = 0.

Public names: :func:`output_correlations`, :func:`block_toeplitz`, :func:`ssi_cov`,
:func:`poles_from_correlations`, :func:`block_lag_products`, :class:`Poles`, :func:`stabilisation`,
:func:`mac`, :func:`mpc`, :func:`mpd`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import qr, solve_triangular

__all__ = ["output_correlations", "block_lag_products", "block_toeplitz", "ssi_cov",
           "poles_from_correlations", "Poles", "stabilisation", "mac", "mpc", "mpd"]


def _names(names: Sequence[str] | None, c: int) -> list[str]:
    return list(names) if names is not None else [f"channel {k}" for k in range(c)]


def output_correlations(y: np.ndarray, max_lag: int, names: Sequence[str] | None = None) -> np.ndarray:
    """Gap-aware output correlation matrices ``R_k = E[y_{t+k} y_t^T]`` for ``k = 0 .. max_lag``.

    Parameters
    ----------
    y : ndarray, shape (n, c)
        Records on a uniform grid [unit]; NaN = missing. The mean of each channel (over its finite samples)
        is removed first.
    max_lag : int
        Largest lag [samples].
    names : sequence of str, optional
        Channel names for the error messages.

    Returns
    -------
    R : ndarray, shape (max_lag + 1, c, c)
        ``R[k, a, b]`` = mean of ``y_a(t+k) y_b(t)`` over the times where both are finite [unit^2]
        (the unbiased estimator of Peeters and De Roeck 1999, eq. 16).

    Raises
    ------
    ValueError
        Fewer samples than ``4 * max_lag``, a channel without finite samples or a flat one, or a pair of
        channels with too few joint finite samples at some lag.
    """
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    n, c = y.shape
    nm = _names(names, c)
    if max_lag < 1 or n < 4 * max_lag:
        raise ValueError(f"record of {n} samples is too short for correlations up to lag {max_lag} "
                         f"(needs at least {4 * max_lag})")
    m = np.isfinite(y)
    cnt = m.sum(axis=0)
    for k in np.flatnonzero(cnt < 4 * max_lag):
        raise ValueError(f"{nm[k]}: only {cnt[k]} finite samples (a dead channel): drop it")
    z = np.where(m, y - np.nanmean(y, axis=0), 0.0)
    sd = np.sqrt((z ** 2).sum(axis=0) / cnt)
    for k in np.flatnonzero(~(sd > 0)):
        raise ValueError(f"{nm[k]}: flat record (zero variance): drop it")
    R, N = _lag_products(z, m.astype(float), max_lag)
    if np.any(N < 2 * max_lag):
        a, b = np.argwhere(N.min(axis=0) < 2 * max_lag)[0]
        raise ValueError(f"{nm[a]} and {nm[b]}: too few joint finite samples (their gaps do not overlap "
                         "with each other's data)")
    return R / N


def _lag_products(z: np.ndarray, mf: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Sums of lagged products ``sum_t z(t+k) z(t)^T`` and their counts of finite pairs, k = 0 .. max_lag."""
    n, c = z.shape
    S = np.zeros((max_lag + 1, c, c))
    N = np.zeros((max_lag + 1, c, c))
    for k in range(min(max_lag + 1, n)):  # a loop over lags (<= a few hundred), each a (c, n) @ (n, c)
        S[k] = z[k:].T @ z[:n - k]
        N[k] = mf[k:].T @ mf[:n - k]
    return S, N


def block_lag_products(y: np.ndarray, max_lag: int, blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """Lagged-product sums and pair counts of each of ``blocks`` contiguous blocks of a record.

    The mean of each channel over the whole record (finite samples) is removed first; a block's products
    pair samples inside the block only (the ``blocks - 1`` boundaries lose ``max_lag`` pairs each). The
    correlations of the record without block j are ``(S.sum(0) - S[j]) / (N.sum(0) - N[j])``: what the
    delete-one-block jackknife of :mod:`~skewwind_ros.identification.oma` needs, for the cost of one pass.

    Parameters
    ----------
    y : ndarray, shape (n, c)
        Records [unit]; NaN = missing (validate with :func:`output_correlations` first).
    max_lag : int
        Largest lag [samples].
    blocks : int
        Number of contiguous blocks of ``n // blocks`` samples (a remainder joins the last block).

    Returns
    -------
    S, N : ndarray, shape (blocks, max_lag + 1, c, c)
        ``S[j, k, a, b]`` = sum over the pairs in block j of ``y_a(t+k) y_b(t)`` [unit^2]; ``N`` the counts.
    """
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    n, c = y.shape
    m = np.isfinite(y)
    z = np.where(m, y - np.nanmean(y, axis=0), 0.0)
    mf = m.astype(float)
    edges = [j * (n // blocks) for j in range(blocks)] + [n]
    S = np.empty((blocks, max_lag + 1, c, c))
    N = np.empty((blocks, max_lag + 1, c, c))
    for j in range(blocks):  # a loop over blocks (a few), each the lag loop of _lag_products
        S[j], N[j] = _lag_products(z[edges[j]:edges[j + 1]], mf[edges[j]:edges[j + 1]], max_lag)
    return S, N


def block_toeplitz(R: np.ndarray, i: int) -> np.ndarray:
    """Block Toeplitz matrix ``T_{1|i}`` of ``i`` block rows: block ``(r, c) = R[i + r - c]``.

    Parameters
    ----------
    R : ndarray, shape (>= 2i, l, l)
        Output correlations (:func:`output_correlations`).
    i : int
        Block rows (= block columns).

    Returns
    -------
    ndarray, shape (l i, l i)
        Peeters and De Roeck 1999, eq. 17.
    """
    if R.shape[0] < 2 * i:
        raise ValueError(f"block Toeplitz of {i} block rows needs lags up to {2 * i - 1}, "
                         f"got {R.shape[0] - 1}")
    l = R.shape[1]
    idx = i + np.arange(i)[:, None] - np.arange(i)[None, :]  # (i, i) lag of each block
    return R[idx].transpose(0, 2, 1, 3).reshape(l * i, l * i)


def mac(phi_a: np.ndarray, phi_b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between every column of ``phi_a`` (l, p) and of ``phi_b`` (l, q): (p, q).

    ``MAC = |phi_a^H phi_b|^2 / ((phi_a^H phi_a)(phi_b^H phi_b))`` (Allemang and Brown 1982), in [0, 1].
    """
    phi_a = np.asarray(phi_a)
    phi_b = np.asarray(phi_b)
    num = np.abs(phi_a.conj().T @ phi_b) ** 2
    den = np.outer(np.sum(np.abs(phi_a) ** 2, axis=0), np.sum(np.abs(phi_b) ** 2, axis=0))
    return num / np.where(den > 0, den, np.inf)


def mpc(phi: np.ndarray) -> np.ndarray:
    """Modal phase collinearity of each column of ``phi`` (l, p): (p,), 1 for a real (normal) mode.

    ``MPC = ((s1 - s2) / (s1 + s2))^2`` with ``s1, s2`` the eigenvalues of the 2x2 covariance of
    ``(Re phi, Im phi)`` (Pappa, Elliott and Schenk 1993).
    """
    phi = np.asarray(phi, complex)
    if phi.ndim == 1:
        phi = phi[:, None]
    re, im = phi.real, phi.imag
    sxx, syy, sxy = (re * re).sum(0), (im * im).sum(0), (re * im).sum(0)
    tr = sxx + syy
    disc = np.sqrt((sxx - syy) ** 2 + 4 * sxy ** 2)
    return np.where(tr > 0, (disc / np.where(tr > 0, tr, 1.0)) ** 2, 1.0)


def mpd(phi: np.ndarray) -> np.ndarray:
    """Mean phase deviation of each column of ``phi`` (l, p) from its mean phase direction [rad]: (p,).

    Reynders, Houbrechts and De Roeck 2012, eq. 8: the direction from the SVD of ``[Re phi, Im phi]``, the
    deviations weighted by ``|phi_j|``. 0 for a real mode, up to pi/2.
    """
    phi = np.asarray(phi, complex)
    if phi.ndim == 1:
        phi = phi[:, None]
    out = np.empty(phi.shape[1])
    for k in range(phi.shape[1]):  # a loop over modes (few), each a 2-column SVD
        p = phi[:, k]
        _u, _s, vt = np.linalg.svd(np.column_stack([p.real, p.imag]))  # vt (2, 2) even for 1 channel
        v12, v22 = vt[1, 0], vt[1, 1]
        a = np.abs(p)
        num = np.abs(p.real * v22 - p.imag * v12)
        cosd = np.clip(num / (np.hypot(v12, v22) * np.where(a > 0, a, 1.0)), 0.0, 1.0)
        out[k] = float((a * np.arccos(cosd)).sum() / a.sum()) if a.sum() > 0 else 0.0
    return out


@dataclass
class Poles:
    """All physical poles of an SSI-cov run, flat over the model orders (one entry per pole).

    Attributes
    ----------
    order : ndarray (m,) int
        Model order the pole belongs to.
    f_hz : ndarray (m,)
        Natural frequency ``|mu| / 2 pi`` [Hz].
    zeta : ndarray (m,)
        Damping ratio ``-Re(mu) / |mu|`` [-].
    mu : ndarray (m,) complex
        Continuous-time pole [rad/s] (``Im > 0``: one of each conjugate pair).
    phi : ndarray (l, m) complex
        Mode shape at the channels, scaled so that its largest component is 1 (real).
    stable : ndarray (m,) bool
        Stable in the sense of :func:`stabilisation` (all False until it is run).
    orders : ndarray
        The model orders computed.
    """

    order: np.ndarray
    f_hz: np.ndarray
    zeta: np.ndarray
    mu: np.ndarray
    phi: np.ndarray
    stable: np.ndarray
    orders: np.ndarray

    def __len__(self) -> int:
        return len(self.order)


def ssi_cov(y: np.ndarray, fs: float, i: int, orders: Sequence[int], *,
            f_range: tuple[float, float] | None = None, zeta_max: float = 0.2,
            names: Sequence[str] | None = None) -> Poles:
    """Covariance-driven SSI (Peeters and De Roeck 1999) at every model order in ``orders``.

    Parameters
    ----------
    y : ndarray, shape (n, l)
        Output records on a uniform grid [unit]; NaN = missing (see :func:`output_correlations`).
    fs : float
        Sample rate [Hz].
    i : int
        Block rows of the Toeplitz matrix (correlation lags up to ``2 i - 1``); needs ``l i >= max(orders)``.
        The lags should span a few periods of the lowest mode of interest.
    orders : sequence of int
        Model orders (state dimensions), each in ``[2, l i]``; even orders give complex pairs.
    f_range : (float, float), optional
        Keep poles with ``f_lo < f < f_hi`` [Hz] (default ``(0, 0.99 f_s / 2)``).
    zeta_max : float
        Keep poles with ``0 < zeta < zeta_max`` (the rest are noise or non-physical).
    names : sequence of str, optional
        Channel names for error messages.

    Returns
    -------
    Poles
        With ``stable`` all False; run :func:`stabilisation` on it.
    """
    y = np.asarray(y, float)
    if y.ndim == 1:
        y = y[:, None]
    if not fs > 0:
        raise ValueError(f"sample rate must be positive, got {fs}")
    ords = np.asarray(sorted(set(int(o) for o in orders)))
    l = y.shape[1]
    if len(ords) == 0 or ords[0] < 1:
        raise ValueError(f"model orders must be >= 1, got {list(orders)}")
    if ords[-1] > l * (i - 1):
        raise ValueError(f"model order {ords[-1]} exceeds {l * (i - 1)} = channels ({l}) x (block rows "
                         f"({i}) - 1): raise the block rows")
    R = output_correlations(y, 2 * i - 1, names)
    return poles_from_correlations(R, fs, i, ords, f_range=f_range, zeta_max=zeta_max)


def poles_from_correlations(R: np.ndarray, fs: float, i: int, orders: Sequence[int], *,
                            f_range: tuple[float, float] | None = None, zeta_max: float = 0.2) -> Poles:
    """Steps 2-5 of SSI-cov (module docstring) from given output correlations ``R`` (2i, l, l).

    Parameters are those of :func:`ssi_cov`; ``R[k]`` = ``E[y_{t+k} y_t^T]`` (:func:`output_correlations`,
    or exact ones of a known system, as the tests use).
    """
    ords = np.asarray(sorted(set(int(o) for o in orders)))
    l = R.shape[1]
    if len(ords) == 0 or ords[0] < 1 or ords[-1] > l * (i - 1):
        raise ValueError(f"model orders must be in [1, {l * (i - 1)}] for {l} channels and {i} block rows, "
                         f"got {list(orders)}")
    f_lo, f_hi = f_range if f_range is not None else (0.0, 0.99 * fs / 2)
    T = block_toeplitz(R, i)
    U, s, _vt = np.linalg.svd(T)
    nmax = int(ords[-1])
    O = U[:, :nmax] * np.sqrt(s[:nmax])  # O_i of the largest order
    Q, Rq = qr(O[:-l], mode="economic")  # O_up = Q R: its first n columns are Q[:, :n] R[:n, :n]
    M = Q.T @ O[l:]
    Rinv = solve_triangular(Rq, np.eye(nmax))  # upper triangular: inv(R)[:n, :n] = inv(R[:n, :n])
    parts: list[tuple[np.ndarray, ...]] = []
    for n in ords:  # a loop over model orders (tens), each an (n x n) solve and eigenproblem
        A = Rinv[:n, :n] @ M[:n, :n]
        lam, psi = np.linalg.eig(A)
        with np.errstate(divide="ignore", invalid="ignore"):
            mu = np.log(lam.astype(complex)) * fs
        w = np.abs(mu)
        f = w / (2 * np.pi)
        z = np.where(w > 0, -mu.real / np.where(w > 0, w, 1.0), np.nan)
        keep = (mu.imag > 0) & np.isfinite(f) & (f > f_lo) & (f < f_hi) & (z > 0) & (z < zeta_max)
        if not keep.any():
            continue
        phi = O[:l, :n] @ psi[:, keep]
        ref = phi[np.argmax(np.abs(phi), axis=0), np.arange(phi.shape[1])]
        phi = phi / ref
        parts.append((np.full(keep.sum(), n), f[keep], z[keep], mu[keep], phi))
    if not parts:
        return Poles(np.zeros(0, int), np.zeros(0), np.zeros(0), np.zeros(0, complex),
                     np.zeros((l, 0), complex), np.zeros(0, bool), ords)
    order, f, z, mu, phi = (np.concatenate(p, axis=-1) for p in zip(*parts))
    return Poles(order.astype(int), f, z, mu, phi, np.zeros(len(order), bool), ords)


def stabilisation(poles: Poles, tol_f: float = 0.01, tol_zeta: float = 0.05, tol_mac: float = 0.02) -> Poles:
    """Mark the stable poles: a pole is stable when a pole of the previous computed order has
    ``|df| / f <= tol_f``, ``|dzeta| / zeta <= tol_zeta`` and ``MAC >= 1 - tol_mac``.

    Parameters
    ----------
    poles : Poles
        From :func:`ssi_cov`; ``poles.stable`` is set in place (and the object returned).
    tol_f, tol_zeta, tol_mac : float
        Relative frequency, relative damping and MAC tolerances (defaults 1 %, 5 %, 0.02: Peeters and De
        Roeck 2001, section 5).

    Returns
    -------
    Poles
    """
    stable = np.zeros(len(poles), bool)
    ords = poles.orders
    for prev, cur in zip(ords[:-1], ords[1:]):  # a loop over consecutive order pairs
        a = np.flatnonzero(poles.order == prev)
        b = np.flatnonzero(poles.order == cur)
        if len(a) == 0 or len(b) == 0:
            continue
        df = np.abs(poles.f_hz[b][:, None] - poles.f_hz[a][None, :]) / poles.f_hz[a][None, :]
        dz = np.abs(poles.zeta[b][:, None] - poles.zeta[a][None, :]) / poles.zeta[a][None, :]
        mm = mac(poles.phi[:, b], poles.phi[:, a])
        ok = (df <= tol_f) & (dz <= tol_zeta) & (mm >= 1 - tol_mac)
        stable[b] = ok.any(axis=1)
    poles.stable = stable
    return poles
