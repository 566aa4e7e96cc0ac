"""Davenport-type coherence with 3D separations in mean-wind axes; cross-spectral matrices S_aa(f).

Coherence (root-coherence / normalised co-spectrum) of component c between points i and j::

    coh_c,ij(f) = exp( - f / U_ij * sqrt( (C_cx dx)^2 + (C_cy dy)^2 + (C_cz dz)^2 ) )

with (dx, dy, dz) the separation ``p_j - p_i`` resolved in the mean-wind axes (X_u, Y_v, Z_w) of the storm's
**global** mean direction (the circular mean of the point directions; for homogeneous wind simply Gw),
``U_ij = (U_i + U_j) / 2`` [m/s] and ``C`` the (3, 3) decay coefficients (rows u, v, w; columns along, across,
vertical). Separations along a curved girder thus get their along- and across-wind parts with their own
coefficients. ``coh -> 1`` at zero separation and ``-> 0`` for large ``f d / U``. The three components are
uncorrelated with each other (no u-w co-spectrum is modelled).

Optional quad-spectra (``storm.quad_spectra``): Taylor's frozen turbulence delays a downstream point by
``dx / U``; with ``xi_i`` the along-wind coordinate of point i and the scalar mean speed ``U_q`` (the average
of the point speeds) the phase factor is ``exp(-i 2 pi f (xi_j - xi_i) / U_q)``.

Cross-spectral matrix (paper sec. 5.2, S_aa; one-sided, over f [Hz], in (m/s)^2/Hz)::

    S_aa[3 i + c, 3 j + d](f) = delta_cd sqrt(S_c,i(f) S_c,j(f)) coh_c,ij(f) phase_ij(f)

**Ordering**: point-major, ``index = 3 * point + component`` (component 0, 1, 2 = u, v, w), as the paper's
[3 N_N x 3 N_N] matrix with (u, v, w) per node. **Convention**: ``S_ij = E[conj(X_i) X_j]`` per unit
bandwidth, the one of ``scipy.signal.csd(x_i, x_j)`` and of the paper's eq. (139) (``P* S_aa P^T``).
For the angular frequency use ``S(omega) = S(f) / (2 pi)``. Because the components are uncorrelated,
:func:`cross_spectral_blocks` returns the cheaper blocked form (3, n_f, n_p, n_p).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from skewwind_ros.theory.frames import T_GwGs
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.mean import MeanWind, check_points, mean_wind
from skewwind_ros.wind.spectra import auto_spectrum

__all__ = ["CoherenceModel", "davenport_coherence", "cross_spectral_blocks", "cross_spectral_matrix",
           "cross_spectral_factors", "global_mean_frame", "robust_cholesky"]


def global_mean_frame(mean: MeanWind) -> np.ndarray:
    """T_GwGs (3, 3) of the storm's global mean direction (circular mean of beta_G, mean theta_G)."""
    b = np.arctan2(np.mean(np.sin(mean.beta_G)), np.mean(np.cos(mean.beta_G)))
    return T_GwGs(b, float(np.mean(mean.theta_G)))


def davenport_coherence(f: np.ndarray, sep: np.ndarray, U_pair: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Davenport coherence for separations already resolved in mean-wind axes.

    Parameters
    ----------
    f : array_like (n_f,)
        Frequencies [Hz] (>= 0).
    sep : array_like (..., 3)
        Separations (along, across, vertical) [m].
    U_pair : array_like (...)
        Pair mean speed [m/s], > 0.
    C : array_like (3, 3)
        Decay coefficients (rows u, v, w; columns along, across, vertical).

    Returns
    -------
    ndarray (n_f, 3, ...)
        Coherence of u, v, w.
    """
    f = np.asarray(f, dtype=float)
    sep = np.asarray(sep, dtype=float)
    C = np.asarray(C, dtype=float)
    d = np.sqrt(np.einsum("ca,...a->c...", C**2, sep**2))  # (3, ...)
    a = d / np.asarray(U_pair, dtype=float)
    return np.exp(-f.reshape((-1,) + (1,) * a.ndim) * a[None])


@dataclass
class CoherenceModel:
    """Frequency-independent parts of the coherence between n points, precomputed once.

    Attributes
    ----------
    decay : ndarray (3, n, n)
        ``d_c,ij / U_ij`` [s]: coherence of component c is ``exp(-f * decay[c])``.
    xi : ndarray (n,)
        Along-wind coordinate of each point in the global mean-wind axes [m].
    U_q : float
        Speed used for the quad-spectrum phase [m/s].
    quad : bool
        Whether the Taylor phase is applied.
    """

    decay: np.ndarray
    xi: np.ndarray
    U_q: float
    quad: bool

    @classmethod
    def build(cls, points: np.ndarray, mean: MeanWind, storm: Storm) -> CoherenceModel:
        """Resolve all pair separations of ``points`` (n, 3) [m, Gs] in the global mean-wind axes."""
        p = np.asarray(points, dtype=float)
        T = global_mean_frame(mean)
        q = p @ T.T  # (n, 3) coordinates in mean-wind axes
        sep = q[None, :, :] - q[:, None, :]
        U_pair = 0.5 * (mean.U[:, None] + mean.U[None, :])
        d = np.sqrt(np.einsum("ca,ija->cij", storm.C**2, sep**2))
        return cls(decay=d / U_pair[None], xi=q[:, 0], U_q=float(np.mean(mean.U)), quad=storm.quad_spectra)

    @property
    def n_points(self) -> int:
        return self.xi.shape[0]

    def coherence(self, f: np.ndarray, component: int | None = None) -> np.ndarray:
        """Real coherence, shape (n_f, 3, n, n) or (n_f, n, n) for one component."""
        f = np.asarray(f, dtype=float).reshape(-1, 1, 1)
        if component is None:
            return np.exp(-f[:, None] * self.decay[None])
        return np.exp(-f * self.decay[component][None])

    def phase(self, f: np.ndarray) -> np.ndarray | None:
        """Separable quad-spectrum phase ``D = exp(-i 2 pi f xi / U_q)`` (n_f, n) or None.

        With it, ``phase_ij = conj(D_i) D_j``, i.e. ``exp(-i 2 pi f (xi_j - xi_i) / U_q)``.
        """
        if not self.quad:
            return None
        f = np.asarray(f, dtype=float)
        return np.exp(-2j * np.pi * f[:, None] * self.xi[None, :] / self.U_q)


@lru_cache(maxsize=8)
def _cached_setup(key: bytes, shape: tuple[int, ...], storm: Storm) -> tuple[MeanWind, CoherenceModel]:
    p = np.frombuffer(key, dtype=float).reshape(shape)
    mean = mean_wind(p, storm)
    return mean, CoherenceModel.build(p, mean, storm)


def _setup(points: np.ndarray, storm: Storm) -> tuple[MeanWind, CoherenceModel]:
    """Mean wind and coherence set-up of ``points`` (cached: a caller asking chunk by chunk of frequencies,
    e.g. the FD solver with a callable S_aa, builds it once, not per chunk)."""
    p = np.ascontiguousarray(check_points(points), dtype=float)
    try:
        return _cached_setup(p.tobytes(), p.shape, storm)
    except TypeError:  # an unhashable storm (a mutable field): no cache
        mean = mean_wind(p, storm)
        return mean, CoherenceModel.build(p, mean, storm)


def cross_spectral_blocks(freqs: np.ndarray, points: np.ndarray, storm: Storm) -> np.ndarray:
    """Blocked S_aa: (3, n_f, n_p, n_p) complex, block c = u, v, w (components are uncorrelated).

    ``blocks[c, k, i, j] = S_aa[k, 3 i + c, 3 j + c]`` of :func:`cross_spectral_matrix`; one-sided over
    f [Hz] in (m/s)^2/Hz, ``S_ij = E[conj(X_i) X_j]`` (module docstring). Memory 3 n_f n_p^2 complex: chunk
    ``freqs`` for large problems.
    """
    f = np.asarray(freqs, dtype=float)
    mean, model = _setup(points, storm)
    S = auto_spectrum(f, mean.U, mean.sigma, storm.length_scales, storm.spectrum)  # (n_f, n_p, 3)
    out = np.empty((3, f.size, model.n_points, model.n_points), dtype=complex)
    D = model.phase(f)
    for c in range(3):
        sq = np.sqrt(S[:, :, c])
        out[c] = sq[:, :, None] * model.coherence(f, c) * sq[:, None, :]
        if D is not None:
            out[c] *= np.conj(D)[:, :, None] * D[:, None, :]
    return out


def cross_spectral_matrix(freqs: np.ndarray, points: np.ndarray, storm: Storm) -> np.ndarray:
    """Full turbulence cross-spectral matrix S_aa(f), shape (n_f, 3 n_p, 3 n_p), complex.

    Parameters
    ----------
    freqs : array_like (n_f,)
        Cyclic frequencies [Hz], > 0.
    points : array_like (n_p, 3)
        Points in Gs [m] (e.g. element midpoints), no two coincident.
    storm : Storm
        Mean wind, spectra, coherence.

    Returns
    -------
    ndarray (n_f, 3 n_p, 3 n_p)
        One-sided, (m/s)^2/Hz, ordering ``3 * point + component`` (u, v, w), ``S_ij = E[conj(X_i) X_j]``;
        Hermitian. Multiply by 1/(2 pi) for a spectrum over omega [rad/s] (paper eqs. 136-141).
    """
    B = cross_spectral_blocks(freqs, points, storm)
    n_f, n = B.shape[1], B.shape[2]
    out = np.zeros((n_f, n, 3, n, 3), dtype=complex)
    for c in range(3):
        out[:, :, c, :, c] = B[c]
    return out.reshape(n_f, 3 * n, 3 * n)


def cross_spectral_factors(freqs: np.ndarray, points: np.ndarray, storm: Storm) -> np.ndarray:
    """Factored S_aa: lower-triangular H (3, n_f, n_p, n_p) with ``H[c] @ H[c]^H = conj(blocks[c])``.

    ``conj(S) = E[X X^H]`` per unit bandwidth, so ``X = H z`` with ``E[z z^H] = I`` has the target cross-
    spectra; frequency-domain users can project the factor instead of the matrix (e.g. ``Phi^T P_b^* H`` for
    eq. 139, a rank-n_p product) and truncate. ``H = diag(sqrt S) D chol(coh) D^H`` (D the quad-spectrum
    phase, identity without it). A coherence matrix that is not numerically positive definite (nearly
    coincident points at very low f) is repaired by :func:`robust_cholesky`.
    """
    f = np.asarray(freqs, dtype=float)
    mean, model = _setup(points, storm)
    S = auto_spectrum(f, mean.U, mean.sigma, storm.length_scales, storm.spectrum)  # (n_f, n_p, 3)
    D = model.phase(f)
    out = np.empty((3, f.size, model.n_points, model.n_points), dtype=complex)
    for c in range(3):
        L, _ = robust_cholesky(model.coherence(f, c))
        H = np.sqrt(S[:, :, c])[:, :, None] * L
        if D is not None:
            H = D[:, :, None] * H * np.conj(D)[:, None, :]
        out[c] = H
    return out


def robust_cholesky(A: np.ndarray, jitter: float = 1e-10) -> tuple[np.ndarray, int]:
    """Lower Cholesky factors of a stack (..., n, n) of symmetric PSD matrices with unit-ish diagonal.

    A matrix that is not numerically positive definite (nearly coincident points at very low frequency)
    is repaired: eigenvalues are clipped at ``jitter * max eigenvalue`` and the diagonal is restored. The
    number of repaired matrices is returned (reported by the callers, never silent).
    """
    try:
        return np.linalg.cholesky(A), 0
    except np.linalg.LinAlgError:
        pass
    flat = A.reshape((-1,) + A.shape[-2:])
    out = np.empty_like(flat)
    repairs = 0
    for k, M in enumerate(flat):  # rare fallback path only
        try:
            out[k] = np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            w, V = np.linalg.eigh(M)
            w = np.maximum(w, jitter * w[-1])
            R = (V * w) @ V.T
            dg = np.sqrt(np.diag(M) / np.diag(R))
            out[k] = np.linalg.cholesky(R * dg[:, None] * dg[None, :])
            repairs += 1
    return out.reshape(A.shape), repairs
