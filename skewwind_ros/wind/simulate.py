"""Multi-point, 3-component Gaussian turbulence: spectral representation with FFT, fast factorisation.

Method (Shinozuka & Deodatis 1991, 1996; Deodatis 1996): on the FFT grid ``f_k = k fs / n_t``,
k = 1 .. ceil(n_t / 2) - 1 (the mean and the Nyquist bin are left out), every component c = u, v, w gets::

    X_c(f_k) = sqrt(2 S_c(f_k) df) * D(f_k) * H_c(f_k) exp(i phi_k)        (vector over points)
    x_c(t)   = Re sum_k X_c(f_k) exp(i 2 pi f_k t)                         (one inverse real FFT)

with independent uniform phases ``phi_k`` (n_p per frequency and component), ``D`` the optional quad-spectrum
phase and ``H_c H_c^T = coh_c`` a factor of the real coherence matrix (:mod:`skewwind_ros.wind.coherence`).
Then ``E[conj(X_i) X_j] / (2 df) = S_ij`` exactly and the field is asymptotically Gaussian (a sum of many
independent cosines). Because the components are uncorrelated, S_aa is block-diagonal: three n_p x n_p
factorisations instead of one 3 n_p x 3 n_p.

Fast path: the coherence is smooth in f, so its Cholesky factor is computed on a coarse geometric grid
(ratio ``coarse_ratio``, ~200 frequencies for 1 h at 10 Hz) and interpolated linearly in ln f between the two
bracketing factors. Applying ``(1-w) L_a z + w L_b z`` is two matrix-matrix products per coarse interval
(BLAS-3 over all fine frequencies in it) instead of a Cholesky plus a matrix-vector product per fine
frequency. Each interpolated row is renormalised to unit length, so **every auto-spectrum is exact at every
frequency**; only the coherence carries the (second-order, tested) interpolation error. Points are factorised
in the order of their principal axis (along the girder), so at mid/high frequencies the factors are nearly
banded: entries below 1e-10 are dropped and the products run over the remaining 25 x 25 tiles only, or are
skipped where a factor is the identity (see ``_Factor``); a shuffled point order gives the same field,
relabelled.

Random phases rather than random amplitudes: the full-record variance of each point fluctuates less between
realisations (first point in factorisation order: not at all); the expected fluctuation is
``sum_k a_k^4/4 [(sum_r L_jr^2)^2 - sum_r L_jr^4]`` (a_k^2 = 2 S df), used by the tests' bounds.

Simulated variance is the band-limited target ``sum_k S(f_k) df`` (reported per point and component in
``FieldResult.info["target_std_discrete"]``): variance above Nyquist cannot be represented, and a sample rate
losing more than ``storm.max_unresolved_variance`` of any component raises a ValueError.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from skewwind_ros.wind.coherence import CoherenceModel, robust_cholesky
from skewwind_ros.wind.config import Storm
from skewwind_ros.wind.mean import MeanWind, check_points, mean_wind
from skewwind_ros.wind.spectra import COMPONENTS, auto_spectrum, fraction_above

__all__ = ["FieldResult", "FieldSimulator", "simulate_field", "fft_frequencies",
           "baseline_coefficients"]


@dataclass
class FieldResult:
    """A simulated turbulence field.

    Attributes
    ----------
    t : ndarray (n_t,)
        Time [s] from 0.
    uvw : ndarray (n_t, n_p, 3)
        Turbulence u, v, w in each point's Gw [m/s] (zero mean).
    mean : MeanWind
        Mean U, beta_G, theta_G, sigma per point.
    info : dict
        ``target_std_discrete`` (n_p, 3) band-limited target std, ``unresolved_fraction`` (3,),
        ``n_coarse``, ``psd_repairs``, ``seconds``.
    """

    t: np.ndarray
    uvw: np.ndarray
    mean: MeanWind
    info: dict = field(default_factory=dict)


def fft_frequencies(n_t: int, fs: float) -> np.ndarray:
    """Positive FFT frequencies [Hz] used by the simulator: k fs / n_t, k = 1 .. ceil(n_t/2) - 1."""
    if n_t < 4:
        raise ValueError(f"n_t must be >= 4 samples, got {n_t}")
    return np.arange(1, (n_t + 1) // 2) * (fs / n_t)


class _Factor:
    """One coarse factor L (m, m) prepared for fast products ``Z @ L.T``.

    Entries below ``drop_tol`` are treated as zero (rows have unit norm, so a coherence changes by less than
    ``m * drop_tol``). The factor is then applied as

    * ``"eye"``: its diagonal, when every off-diagonal entry is negligible (far-apart points, high f);
    * ``"blocks"``: a block-sparse product over the non-negligible ``block x block`` tiles, when they are
      fewer than 75 % of the lower-triangular tiles (points ordered along the girder, mid/high f, where
      the factor is nearly banded: the simulator orders the points along their principal axis for this);
    * ``"dense"``: one BLAS-3 product (low f, where the factor is a full lower triangle).
    """

    def __init__(self, L: np.ndarray, drop_tol: float = 1e-10, block: int = 25) -> None:
        m = L.shape[0]
        a = np.abs(L)
        a[np.diag_indices(m)] = 0.0
        self.diag = np.diag(L).copy()
        self.norm2 = np.einsum("ij,ij->i", L, L)
        self.kind = "eye" if (m < 2 or a.max() < drop_tol) else "dense"
        if self.kind == "dense" and m >= 2 * block:
            nb = -(-m // block)
            ap = np.zeros((nb * block, nb * block))
            ap[:m, :m] = a
            big = ap.reshape(nb, block, nb, block).max(axis=(1, 3)) >= drop_tol  # tile maxima, one pass
            edges = list(range(0, m, block)) + [m]
            tiles = []
            for bi in range(nb):
                I = slice(edges[bi], edges[bi + 1])
                for bj in range(bi + 1):
                    if bi == bj or big[bi, bj]:
                        J = slice(edges[bj], edges[bj + 1])
                        tiles.append((I, J, np.ascontiguousarray(L[I, J].T)))
            n_lower = nb * (nb + 1) // 2
            if len(tiles) < 0.75 * n_lower:
                self.kind, self.tiles = "blocks", tiles
        # keep only what apply() needs (the simulator drops its stack of dense factors afterwards): the
        # dense factor itself, the tiles, or nothing beyond the diagonal
        self._L = np.array(L) if self.kind == "dense" else None
        self._m = m
        self.dot_next: np.ndarray | None = None

    @property
    def L(self) -> np.ndarray:
        """The factor (m, m) as used by :meth:`apply` (entries below ``drop_tol`` outside the kept tiles
        are zero; a copy for the block-sparse and diagonal kinds)."""
        if self._L is not None:
            return self._L
        if self.kind == "eye":
            return np.diag(self.diag)
        out = np.zeros((self._m, self._m))
        for I, J, LT in self.tiles:
            out[I, J] = LT.T
        return out

    def apply(self, Z: np.ndarray) -> np.ndarray:
        """``Z @ L.T`` for Z (2, K, m)."""
        if self.kind == "eye":
            return Z * self.diag
        if self.kind == "blocks":
            out = np.zeros_like(Z)
            for I, J, LT in self.tiles:
                out[..., I] += Z[..., J] @ LT
            return out
        return Z @ self.L.T


def prepare_factors(Lg: np.ndarray) -> list[_Factor]:
    """Prepare a stack (n_g, m, m) of coarse factors for :func:`_apply_interpolated` (each keeps the row
    products with the next one, ``sum_j L_g,ij L_g+1,ij``, for the interpolated rows' norms)."""
    ops = [_Factor(L) for L in Lg]
    for g in range(len(ops) - 1):
        ops[g].dot_next = np.einsum("ij,ij->i", Lg[g], Lg[g + 1])
    return ops


def _interp_plan(fg: np.ndarray, ops: list[_Factor], f: np.ndarray,
                 target_norm2: np.ndarray | None) -> list[tuple[int, int, int, np.ndarray, np.ndarray]]:
    """Seed-independent part of the interpolation: per coarse interval (s0, s1, g, w, row scale)."""
    lf, lg = np.log(f), np.log(fg)
    g_idx = np.clip(np.searchsorted(lg, lf, side="right") - 1, 0, len(fg) - 2)
    w_all = (lf - lg[g_idx]) / (lg[g_idx + 1] - lg[g_idx])
    bounds = np.flatnonzero(np.diff(g_idx)) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [len(f)]])
    plan = []
    for s0, s1 in zip(starts, stops):
        g = int(g_idx[s0])
        w = w_all[s0:s1, None]
        A, B = ops[g], ops[g + 1]
        if A.kind == "eye" and B.kind == "eye":
            gdot = A.diag * B.diag
        elif A.dot_next is not None:  # from the full factors (prepare_factors)
            gdot = A.dot_next
        else:
            gdot = np.einsum("ij,ij->i", A.L, B.L)
        norm2 = (1 - w) ** 2 * A.norm2 + w**2 * B.norm2 + 2 * w * (1 - w) * gdot  # (K, m)
        want = 1.0 if target_norm2 is None else target_norm2[s0:s1]
        scale = np.sqrt(np.divide(want, norm2, out=np.zeros_like(norm2), where=norm2 > 0))
        plan.append((int(s0), int(s1), g, w, scale))
    return plan


def _apply_interpolated(fg: np.ndarray, Lg: np.ndarray | list, f: np.ndarray, Z: np.ndarray,
                        target_norm2: np.ndarray | None = None, plan: list | None = None,
                        out: np.ndarray | None = None) -> np.ndarray:
    """Apply the frequency-interpolated factor to phase vectors.

    Parameters
    ----------
    fg : (n_g,) coarse frequencies [Hz], increasing, bracketing ``f``.
    Lg : (n_g, m, m) factors at ``fg``, or their :func:`prepare_factors` list.
    f : (n_f,) fine frequencies [Hz], increasing.
    Z : (2, n_f, m) real and imaginary parts of the unit phase vectors.
    target_norm2 : (n_f, m) or None
        Squared row norms the interpolated factor must have at each fine frequency (None: 1).
    plan : list, optional
        Precomputed :func:`_interp_plan` for these arguments (streaming reuses it).
    out : (2, n_f, m), optional
        Where to write the result; may be ``Z`` itself (each interval is read before it is written).

    Returns
    -------
    (2, n_f, m) real and imaginary parts of ``L(f) z``, with
    ``L(f) = ((1 - w) L_a + w L_b) / row norms`` and ``w`` linear in ln f between the bracketing fg.
    """
    ops = Lg if isinstance(Lg, list) else prepare_factors(np.asarray(Lg))
    plan = _interp_plan(fg, ops, f, target_norm2) if plan is None else plan
    out = np.empty_like(Z) if out is None else out
    for s0, s1, g, w, scale in plan:  # loop over coarse intervals (~200), BLAS-3 inside
        A, B = ops[g], ops[g + 1]
        Zs = Z[:, s0:s1]
        if A.kind == "eye" and B.kind == "eye":
            out[:, s0:s1] = Zs * (((1 - w) * A.diag + w * B.diag) * scale)[None]
        else:  # (1 - w) scale (Z L_a^T) + w scale (Z L_b^T), without temporaries beyond the two products
            Ya = A.apply(Zs)
            Ya *= ((1 - w) * scale)[None]
            Yb = B.apply(Zs)
            Yb *= (w * scale)[None]
            np.add(Ya, Yb, out=out[:, s0:s1])
    return out


class FieldSimulator:
    """Fast multi-point simulator for one storm on fixed points; precomputes what does not depend on seed.

    Parameters
    ----------
    points : array_like (n_p, 3)
        Points in Gs [m] (element midpoints + sensors), no two coincident.
    storm : Storm
        The storm (spectra, coherence, mean wind, sample rate).
    sample_rate : float, optional
        Overrides ``storm.sample_rate`` [Hz].
    coarse_ratio : float
        Ratio of consecutive coarse factorisation frequencies (> 1); smaller = more accurate coherence.

    Raises
    ------
    ValueError
        Bad points (shape, NaN, coincident), bad storm, or a sample rate too low for the spectrum (more than
        ``storm.max_unresolved_variance`` of a component's variance above Nyquist; the message names
        ``sample_rate``, the component and the fraction).
    """

    def __init__(self, points: np.ndarray, storm: Storm, *, sample_rate: float | None = None,
                 coarse_ratio: float = 1.05) -> None:
        self.points = check_points(points)
        self.storm = storm
        self.fs = float(storm.sample_rate if sample_rate is None else sample_rate)
        if not np.isfinite(self.fs) or self.fs <= 0:
            raise ValueError(f"sample_rate must be finite and > 0 Hz, got {sample_rate!r}")
        if not coarse_ratio > 1:
            raise ValueError(f"coarse_ratio must be > 1, got {coarse_ratio!r}")
        self.coarse_ratio = float(coarse_ratio)
        self.mean = mean_wind(self.points, storm)
        self.model = CoherenceModel.build(self.points, self.mean, storm)
        self.unresolved_fraction = self._check_sample_rate()
        # factorisation order: along the principal axis of the points (nearly banded factors, see _Factor);
        # any order gives the same statistics
        c = self.points - self.points.mean(axis=0)
        axis = np.linalg.svd(c, full_matrices=False)[2][0] if self.n_points > 1 else np.zeros(3)
        self.perm = np.argsort(c @ axis, kind="stable")
        self._ops: dict[tuple, tuple[np.ndarray, list, int]] = {}
        self._amp_cache: dict[int, tuple[np.ndarray, list]] = {}

    @property
    def n_points(self) -> int:
        return self.points.shape[0]

    def _check_sample_rate(self) -> np.ndarray:
        # the unresolved fraction grows with U (n = f L / U falls): the fastest point is the worst
        frac = np.array([float(fraction_above(0.5 * self.fs, float(np.max(self.mean.U)), self.storm.L[c],
                                              self.storm.spectrum, c))
                         for c in range(3)])
        worst = int(np.argmax(frac))
        if frac[worst] > self.storm.max_unresolved_variance:
            raise ValueError(
                f"sample_rate = {self.fs} Hz is too low for the {self.storm.spectrum} spectrum: "
                f"{100 * frac[worst]:.1f} % of the {COMPONENTS[worst]} variance lies above the Nyquist "
                f"frequency {0.5 * self.fs} Hz (limit max_unresolved_variance = "
                f"{self.storm.max_unresolved_variance}); raise the sample rate or the length scale")
        return frac

    def _unique_spectra(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target auto-spectra (n_f, n_distinct, 3) of the distinct (U, sigma) of the points, and the index
        (n_p,) of each point's row (a uniform girder has one)."""
        key = np.column_stack([self.mean.U, self.mean.sigma])
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        S = auto_spectrum(f, uniq[:, 0], uniq[:, 1:], self.storm.length_scales, self.storm.spectrum)
        return S, inv.ravel()

    def target_spectra(self, f: np.ndarray) -> np.ndarray:
        """Target auto-spectra (n_f, n_p, 3) [(m/s)^2/Hz] at frequencies f [Hz]."""
        S, inv = self._unique_spectra(f)
        return S[:, inv]

    def _coarse_ops(self, f_lo: float, f_hi: float) -> tuple[np.ndarray, list, int]:
        """Coarse grid (n_g,) [Hz] and, per component, the prepared factors (:func:`prepare_factors`) of the
        coherence in the order ``self.perm``; built in chunks of frequencies, the dense stack never held."""
        key = (round(f_lo, 15), round(f_hi, 15))
        if key not in self._ops:
            n_g = max(2, int(np.ceil(np.log(f_hi / f_lo) / np.log(self.coarse_ratio))) + 1)
            fg = np.geomspace(f_lo, f_hi, n_g)
            repairs, all_ops = 0, []
            p = self.perm
            for c in range(3):
                decay = self.model.decay[c][p][:, p]  # exp(-f decay) in factorisation order
                ops, prev = [], None
                for g0 in range(0, n_g, 32):
                    Lc, r = robust_cholesky(np.exp(-fg[g0:g0 + 32, None, None] * decay[None]))
                    repairs += r
                    for L in Lc:
                        if prev is not None:
                            ops[-1].dot_next = np.einsum("ij,ij->i", prev, L)
                        ops.append(_Factor(L))
                        prev = L
                all_ops.append(ops)
            self._ops[key] = (fg, all_ops, repairs)
        return self._ops[key]

    def coarse_factors(self, f_lo: float, f_hi: float) -> tuple[np.ndarray, np.ndarray, int]:
        """Coarse grid (n_g,) [Hz] spanning [f_lo, f_hi] and Cholesky factors (3, n_g, n_p, n_p) of coh_c.

        The factors are of the coherence of the points in the order ``self.perm``:
        ``L L^T = coh[perm][:, perm]``; as the simulator applies them (entries below the drop tolerance
        outside the kept tiles of the block-sparse factors are zero). A new stack at every call (the
        simulator keeps only the prepared factors).
        """
        fg, ops, repairs = self._coarse_ops(f_lo, f_hi)
        return fg, np.stack([np.stack([o.L for o in ops[c]]) for c in range(3)]), repairs

    def _plans(self, n_t: int):
        """(f, ops, plans, target std (n_p, 3), n_coarse, repairs) of an n_t-sample record; the
        seed-independent parts, cached (streaming segments reuse them)."""
        f = fft_frequencies(n_t, self.fs)
        df = self.fs / n_t
        f_hi = f[-1] if f.size > 1 else 2 * f[0]
        fg, ops, repairs = self._coarse_ops(f[0], f_hi)
        if n_t not in self._amp_cache:
            if len(self._amp_cache) > 4:
                self._amp_cache.clear()
            S, inv = self._unique_spectra(f)  # amplitudes sqrt(2 S df) (n_f, n_distinct, 3), in place
            S *= 2.0
            S *= df
            amp = np.sqrt(S, out=S)
            plans = []
            for c in range(3):  # fold the amplitudes (factorisation order) and the rFFT scale into the plan
                amp_p = amp[:, inv[self.perm], c]
                amp_p *= 0.5 * n_t
                plans.append([(s0, s1, g, w, np.multiply(scale, amp_p[s0:s1], out=scale))
                              for s0, s1, g, w, scale in _interp_plan(fg, ops[c], f, None)])
                del amp_p
            std = np.sqrt(np.sum(amp**2, axis=0) / 2)[inv]
            self._amp_cache[n_t] = (std, plans)
        std, plans = self._amp_cache[n_t]
        return f, ops, plans, std, fg.size, repairs

    def _component(self, c: int, n_t: int, f: np.ndarray, ops: list, plans: list, D,
                   rng: np.random.Generator, Z: np.ndarray | None = None,
                   X: np.ndarray | None = None) -> np.ndarray:
        """rFFT coefficients of component c, points first: (n_p, n_t//2 + 1), rows in factorisation order
        (draws its phases).

        ``Z`` (2, n_f, n_p) float and ``X`` (n_p, n_t//2 + 1) complex: work buffers reused between the
        components (X is returned, filled). Points first, so each point's inverse FFT runs over contiguous
        memory.
        """
        n_f, m = f.size, self.n_points
        Z = np.empty((2, n_f, m)) if Z is None else Z
        X = np.empty((m, n_t // 2 + 1), dtype=complex) if X is None else X
        rng.random(out=Z[1])  # = rng.uniform(0, 2 pi): the same doubles, 2 pi * u, the same stream
        Z[1] *= 2.0 * np.pi
        np.cos(Z[1], out=Z[0])
        np.sin(Z[1], out=Z[1])
        X[:, 0] = 0.0
        X[:, n_f + 1:] = 0.0
        Xv = X[:, 1:n_f + 1].view(float).reshape(m, n_f, 2).transpose(2, 1, 0)  # (2, n_f, m): re, im of X
        _apply_interpolated(None, ops[c], f, Z, plan=plans[c], out=Xv)  # scaled, into X
        if D is not None:
            X[:, 1:n_f + 1] *= D[:, self.perm].T
        return X

    def coefficients(self, n_t: int, rng: np.random.Generator) -> tuple[np.ndarray, dict]:
        """rFFT-layout Fourier coefficients (n_t//2 + 1, n_p, 3) whose ``irfft(n=n_t, axis=0)`` is the field.

        Draws, in this order, the phases of u, v and w: (n_f, n_p) uniforms each from ``rng``.
        """
        f, ops, plans, std, n_coarse, repairs = self._plans(n_t)
        D = self.model.phase(f)
        coef = np.empty((n_t // 2 + 1, self.n_points, 3), dtype=complex)
        for c in range(3):
            coef[:, self.perm, c] = self._component(c, n_t, f, ops, plans, D, rng).T
        info = {"target_std_discrete": std, "n_coarse": n_coarse, "psd_repairs": repairs,
                "unresolved_fraction": self.unresolved_fraction}
        return coef, info

    def simulate(self, n_t: int | None = None, rng: np.random.Generator | int | None = None,
                 dtype=np.float64) -> FieldResult:
        """Simulate ``n_t`` samples (default ``storm.duration * fs``) of u, v, w at every point.

        ``rng``: a Generator, a seed, or None for ``storm.seed``. Same seed -> identical field.
        ``dtype``: of ``uvw``; ``np.float32`` halves the output's memory (the field is computed in float64
        and rounded once at the end: relative error <= 6e-8 of each sample).

        The components are made one at a time (phases, factor, one inverse rFFT over the record), so the
        working memory beyond the output is a few (n_t, n_p) arrays.
        """
        t0 = time.perf_counter()
        n_t = int(round(self.storm.duration * self.fs)) if n_t is None else int(n_t)
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(
            self.storm.seed if rng is None else rng)
        f, ops, plans, std, n_coarse, repairs = self._plans(n_t)
        D = self.model.phase(f)
        m = self.n_points
        uvw = np.empty((n_t, m, 3), dtype=dtype)
        inv = np.argsort(self.perm)
        X, x = np.empty((m, n_t // 2 + 1), dtype=complex), np.empty((m, n_t))
        Z = x.reshape(-1)[:2 * f.size * m].reshape(2, f.size, m)  # the phases live in x until the FFT
        for c in range(3):
            _irfft_into(self._component(c, n_t, f, ops, plans, D, rng, Z, X), n_t, x)
            for r0 in range(0, n_t, 4096):  # back to the caller's point order and (n_t, n_p), in blocks
                uvw[r0:r0 + 4096, :, c] = x[inv, r0:r0 + 4096].T
        info = {"target_std_discrete": std, "n_coarse": n_coarse, "psd_repairs": repairs,
                "unresolved_fraction": self.unresolved_fraction, "seconds": time.perf_counter() - t0}
        return FieldResult(t=np.arange(n_t) / self.fs, uvw=uvw, mean=self.mean, info=info)


def _irfft_into(X: np.ndarray, n_t: int, out: np.ndarray) -> None:
    """``out[:] = irfft(X, n=n_t, axis=-1)`` without a new array where numpy's FFT takes ``out`` (>= 2.0)."""
    try:
        np.fft.irfft(X, n=n_t, axis=-1, out=out)
    except TypeError:  # numpy < 2.0
        out[:] = np.fft.irfft(X, n=n_t, axis=-1)


def simulate_field(points: np.ndarray, storm: Storm, n_t: int | None = None,
                   rng: np.random.Generator | int | None = None, **kw) -> FieldResult:
    """One-call convenience: ``FieldSimulator(points, storm, **kw).simulate(n_t, rng)``."""
    return FieldSimulator(points, storm, **kw).simulate(n_t, rng)


def baseline_coefficients(sim: FieldSimulator, f: np.ndarray, Z: np.ndarray) -> np.ndarray:
    """Straightforward baseline: full 3 n_p x 3 n_p S_aa and its Cholesky factor at EVERY frequency.

    Parameters
    ----------
    sim : FieldSimulator
    f : (n_f,) frequencies [Hz]
    Z : (n_f, 3 n_p) complex unit phase vectors (ordering 3 * point + component)

    Returns
    -------
    (n_f, 3 n_p) complex ``H(f) Z`` with ``H H^H = conj(S_aa(f))`` (the benchmark's reference; slow on
    purpose: no use of the block structure, no interpolation).
    """
    n = sim.n_points
    S_auto = sim.target_spectra(f)  # (n_f, n_p, 3)
    D = sim.model.phase(f)
    out = np.empty_like(Z)
    for k in range(f.size):  # one full factorisation per frequency: the baseline
        S = np.zeros((n, 3, n, 3), dtype=complex)
        coh = sim.model.coherence(f[k:k + 1])[0]  # (3, n, n)
        for c in range(3):
            sq = np.sqrt(S_auto[k, :, c])
            S[:, c, :, c] = sq[:, None] * coh[c] * sq[None, :]
            if D is not None:
                S[:, c, :, c] *= np.conj(D[k])[:, None] * D[k][None, :]
        S = S.reshape(3 * n, 3 * n)
        H = np.linalg.cholesky(np.conj(S))
        out[k] = H @ Z[k]
    return out
