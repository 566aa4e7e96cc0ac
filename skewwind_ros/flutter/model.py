"""The aeroelastic section model: structural (M, C, K) with a self-excited force model, and its eigenproblem.

Equation of motion of a section (per unit span), DOFs ``x`` (e.g. h, alpha[, beta or p]):

    M x'' + C x' + K x = Q_se,        Q_se = M_a x'' + C_a(U, omega) x' + K_a(U, omega) x     (real form)

for harmonic motion at ``omega`` (flat-plate paper eq. 26; skew-wind paper eqs. 65-69 and 132-135 for the
bridge form). Equivalently ``Q_se0 = A(U, omega) x0`` with the complex ``A = K_a - omega^2 M_a + i omega C_a``
for ``x = x0 exp(i omega t)``. An aerodynamic model is anything with ``real_matrices(U, omega)``,
``complex_matrix(U, omega)`` and ``frequency_dependent``: :class:`DerivativeAero` (Scanlan derivatives) here,
:class:`~skewwind_ros.flutter.flat_plate.TheodorsenAero` (Theodorsen's flat plate) and
:class:`~skewwind_ros.flutter.bridge.ModalAero` (a bridge in modal coordinates).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh

__all__ = ["DerivativeAero", "SectionModel", "quadratic_eig", "qep_newton", "mac"]


_ROW = {"h": "H", "alpha": "A", "p": "P"}
# (row dof, column dof) -> (stiffness derivative, damping derivative), Scanlan convention
_PAIRS = {
    ("h", "h"): ("H4", "H1"),
    ("h", "alpha"): ("H3", "H2"),
    ("h", "p"): ("H6", "H5"),
    ("alpha", "h"): ("A4", "A1"),
    ("alpha", "alpha"): ("A3", "A2"),
    ("alpha", "p"): ("A6", "A5"),
    ("p", "h"): ("P6", "P5"),
    ("p", "alpha"): ("P3", "P2"),
    ("p", "p"): ("P4", "P1"),
}


@dataclass(frozen=True)
class DerivativeAero:
    """Self-excited forces of a section from Scanlan derivatives (module :mod:`.derivatives` convention).

    Parameters
    ----------
    derivatives : Derivatives or callable K -> mapping
    B : float
        Deck width [m] (the K = B omega / U reference length).
    rho : float
        Air density [kg/m^3].
    dofs : tuple of {"h", "alpha", "p"}
        The section DOFs in order.
    """

    derivatives: Callable[[np.ndarray], Mapping[str, np.ndarray]]
    B: float
    rho: float
    dofs: tuple[str, ...] = ("h", "alpha")

    @property
    def frequency_dependent(self) -> bool:
        return bool(getattr(self.derivatives, "frequency_dependent", True))

    def real_matrices(self, U: float, omega):
        """(M_a = 0, C_a, K_a) at U [m/s], omega [rad/s] (scalar or (n_w,): leading axis); K = B omega / U."""
        B, n = self.B, len(self.dofs)
        om = np.asarray(omega, dtype=float)
        K = B * om / U
        d = self.derivatives(K)
        q = 0.5 * self.rho * U * U
        Ka = np.zeros((*om.shape, n, n))
        Ca = np.zeros((*om.shape, n, n))
        # powers of B: force rows B, moment row B^2; translation columns 1/B in stiffness; damping one more
        for i, ri in enumerate(self.dofs):
            for j, cj in enumerate(self.dofs):
                ks, cs = _PAIRS[(ri, cj)]
                p = (1 if ri != "alpha" else 2) + (0 if cj == "alpha" else -1)
                Ka[..., i, j] = q * K * K * np.asarray(d[ks]) * B**p
                Ca[..., i, j] = q * K / U * np.asarray(d[cs]) * B ** (p + 1)
        return np.zeros((n, n)), Ca, Ka

    def complex_matrix(self, U: float, omega) -> np.ndarray:
        M, C, K = self.real_matrices(U, omega)
        om = np.asarray(omega, dtype=float)[..., None, None]
        return K - om**2 * M + 1j * om * C


@dataclass(frozen=True)
class SectionModel:
    """A section: structural (M, C, K) per unit span and an aerodynamic model.

    Attributes
    ----------
    M, C, K : ndarray, shape (n, n)
        Mass [kg/m, kg m/m, kg m^2/m], viscous damping and stiffness matrices in the DOFs ``dof_names``.
    aero : TheodorsenAero or DerivativeAero
        Anything with ``real_matrices(U, omega)``, ``complex_matrix(U, omega)`` and ``frequency_dependent``.
    dof_names : tuple of str
    B : float
        Deck width / chord [m] for reduced frequencies and reports.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    aero: object
    dof_names: tuple[str, ...] = ("h", "alpha")
    B: float = 1.0

    def __post_init__(self):
        n = len(self.dof_names)
        for name in ("M", "C", "K"):
            X = np.asarray(getattr(self, name), dtype=float)
            if X.shape != (n, n):
                raise ValueError(
                    f"SectionModel: {name} has shape {X.shape}, expected ({n}, {n}) for dofs {self.dof_names}"
                )
            if not np.all(np.isfinite(X)):
                raise ValueError(f"SectionModel: {name} contains NaN/inf")
            object.__setattr__(self, name, X)

    @property
    def n(self) -> int:
        return len(self.dof_names)

    def structural_modes(self):
        """Undamped structural eigenfrequencies [rad/s] (ascending) and mode shapes (columns)."""
        w2, V = eigh(self.K, self.M)
        return np.sqrt(np.maximum(w2, 0.0)), V

    def qep(self, U: float, omega):
        """The p-k quadratic eigenproblem's ``(M - M_a, C - C_a, K - K_a)`` at (U, omega), each (..., n, n)
        for ``omega`` scalar or (m,)."""
        om = np.asarray(omega, dtype=float)
        if U > 0:
            Ma, Ca, Ka = self.aero.real_matrices(U, om)
        else:
            Ma = Ca = Ka = np.zeros((self.n, self.n))
        shape = (*om.shape, self.n, self.n)
        return tuple(a if a.shape == shape else np.broadcast_to(a, shape)
                     for a in (self.M - Ma, self.C - Ca, self.K - Ka))

    def eig(self, U: float, omega):
        """Eigenvalues s (..., 2n) and unit displacement eigenvectors (..., n, 2n) of the p-k problem at
        (U, omega); ``omega`` scalar or (m,) (one problem per frequency)."""
        return quadratic_eig(*self.qep(U, omega))


def quadratic_eig(M: np.ndarray, C: np.ndarray, K: np.ndarray):
    """Eigenpairs of ``(s^2 M + s C + K) x = 0`` through the first-order companion form.

    M, C, K : (..., n, n) with the same batch shape.

    Returns
    -------
    s : ndarray, shape (..., 2n) complex
    X : ndarray, shape (..., n, 2n) complex, unit-norm displacement parts.
    """
    n = M.shape[-1]
    Minv = np.linalg.inv(M)
    A = np.zeros((*M.shape[:-2], 2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -Minv @ K
    A[..., n:, n:] = -Minv @ C
    s, V = np.linalg.eig(A)
    X = V[..., :n, :]
    X = X / np.linalg.norm(X, axis=-2, keepdims=True)
    return s, X


def qep_newton(M, C, K, s0, x0, tol: float = 1e-12, max_steps: int = 8, rate: np.ndarray | None = None):
    """One eigenpair of ``(s^2 M + s C + K) x = 0`` near each start ``(s0, x0)``, batched (inverse iteration).

    Nonlinear inverse iteration (Ruhe 1973): with ``T(s) = s^2 M + s C + K`` and the normalisation
    ``v^H x = 1`` (``v = x0 / |x0|``), ``y = T(s)^-1 T'(s) x``, ``s <- s - 1 / (v^H y)``,
    ``x <- y / (v^H y)``: Newton's method on the eigenpair, quadratically convergent at a simple eigenvalue,
    one complex n x n solve per step instead of a 2n x 2n eigen-decomposition. It converges to the eigenvalue
    whose eigenvector the start resembles and that lies near ``s0``; callers check the match and fall back to
    :func:`quadratic_eig`.

    Parameters
    ----------
    M, C, K : (m, n, n) real or complex.  s0 : (m,) complex.  x0 : (m, n) complex, non-zero.
    tol : relative error of s that ends the iteration.  max_steps : iteration limit.
    rate : (m,) float, optional, updated in place: each pair's quadratic-convergence constant
        ``kappa = r_k / r_(k-1)^2`` (r: relative step of s) from an earlier call on a nearby problem (NaN:
        unknown); this call's observed constant is written back.

    Each pair stops on its own once converged: when its last step was below ``tol`` (relative), or when the
    step sizes show quadratic convergence (the step at most 1/100 of the previous one) and the next step
    they predict, ``r_k^3 / r_(k-1)^2``, is below ``tol / 100``; after the first step, when ``rate`` is known,
    ``kappa r <= 1/100`` and ``kappa r^2 <= tol`` (the constant of the same pair, already asymptotic):
    the step that would only confirm it is not taken.

    Returns
    -------
    s (m,), x (m, n) unit-norm, converged (m,) bool.
    """
    s = np.array(s0, dtype=complex)
    v = np.array(x0, dtype=complex)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    x = v.copy()
    ok = np.zeros(s.shape, bool)
    # the pairs still iterating (rows a of the batch), compressed when some converge
    a = np.arange(s.size)
    sa, xa, vc = s.copy(), x.copy(), np.conj(v)
    r_prev = np.full(s.shape, np.nan)
    kap = np.full(s.shape, np.nan) if rate is None else np.array(rate, float)
    first = True
    for _ in range(max_steps):
        ss = sa[:, None, None]
        sM = ss * M
        P = sM + C
        T = P * ss + K  # s^2 M + s C + K
        try:
            y = np.linalg.solve(T, (P + sM) @ xa[..., None])[..., 0]  # T^-1 T'(s) x
        except np.linalg.LinAlgError:  # exactly singular: s is an eigenvalue already
            break
        vy = (vc * y).sum(axis=1)
        good = np.isfinite(vy) & (vy != 0)
        if good.all():
            ds = 1.0 / vy
            xa = y * ds[:, None]
        else:
            w = np.where(good, vy, 1.0)
            ds = np.where(good, 1.0 / w, 0.0)
            xa = np.where(good[:, None], y / w[:, None], xa)
        sa = sa - ds
        r = np.abs(ds) / np.maximum(np.abs(sa), 1e-300)
        if first:
            conv = good & ((r <= tol) | ((kap * r <= 1e-2) & (kap * r * r <= tol)))
            first = False
        else:
            conv = good & ((r <= tol) | ((r <= 1e-2 * r_prev) & (r**3 <= 1e-2 * tol * r_prev**2)))
            # the constant observed, where the step is well above round-off
            seen = (r >= 1e-12) & (r_prev > 0)
            kap = np.where(seen, r / np.where(seen, r_prev, 1.0) ** 2, kap)
        if rate is not None:
            rate[a] = kap
        if conv.any():
            done = a[conv]
            s[done], x[done], ok[done] = sa[conv], xa[conv], True
            st = ~conv
            if not st.any():
                a, sa, xa = a[st], sa[st], xa[st]
                break
            a, sa, xa, vc, r, kap = a[st], sa[st], xa[st], vc[st], r[st], kap[st]
            M, C, K = M[st], C[st], K[st]
        r_prev = r
    s[a], x[a] = sa, xa
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    return s, x, ok


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) between columns (broadcast over last axis)."""
    num = np.abs(np.einsum("i...,i...->...", np.conj(a), b)) ** 2
    den = np.einsum("i...,i...->...", np.conj(a), a).real * np.einsum("i...,i...->...", np.conj(b), b).real
    return num / den
