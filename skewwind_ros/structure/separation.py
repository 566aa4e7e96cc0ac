"""Turbulence cross-spectra that depend on an element pair only through its separation (eq. 139, exactly).

On a uniformly divided girder (straight or circular) the separation of elements ``i`` and ``j`` takes about
``n_el`` distinct values, not ``n_el^2 / 2``, and a homogeneous wind field's co-spectra depend on the pair
only through it (the same auto-spectrum at every element, coherence a function of the separation)::

    S_c[i, j](f) = v_c,k(f),   k = class(i, j)  (one class per distinct separation)

Then eq. 139 is a sum over the classes with frequency-independent modal matrices, exactly::

    S_FF(f) = sum_c W_c S_c(f) W_c^T = sum_(c, k) v_c,k(f) M_c,k,    M_c,k = sum_((i, j) in k) w_c,i w_c,j^T

``M`` is built once (``n_el^2 nm^2 / 2`` products per component, each element pair once) and every
frequency costs one row of a single GEMM over all frequencies of a chunk, ``(n_f, n_comp K) @ (n_comp K,
nm (nm + 1) / 2)`` (the upper triangle of the symmetric S_FF), instead of ``n_el^2 nm + n_el nm^2`` per
component and frequency: on the default bridge (200 elements, 100 modes, 200 classes) 3.6x fewer flops in
larger products. :func:`~skewwind_ros.structure.frequency.buffeting_response_fd` takes this path for a
:class:`SeparationSpectra` with frequency-independent real buffeting matrices when it needs fewer flops than
the dense blocks (otherwise it calls the object for the dense blocks).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

__all__ = ["ModalBasis", "SeparationSpectra"]

#: the separation path's ``M`` (n_comp K x nm (nm + 1) / 2 doubles) is not built beyond this size [bytes]
MAX_BASIS_BYTES = 256 * 2**20


@dataclass(frozen=True)
class SeparationSpectra:
    """Real turbulence cross-spectra ``S_c[i, j](f) = values(f)[:, c, classes[i, j]]`` (u, v, w uncorrelated,
    co-spectra only: no quad-spectra), single-sided [(m/s)^2/Hz].

    Attributes
    ----------
    classes : (n_el, n_el) int, symmetric, values in ``[0, n_classes)``: the separation class of each pair.
    values : callable ``f (n_f,) [Hz] -> (n_f, 3, n_classes)`` real: the cross-spectrum of each class.
    n_classes : number of classes.

    Calling the object gives the dense blocks ``(n_f, 3, n_el, n_el)``, so it is also an ``S_aa`` callable
    for any code that wants the blocks.
    """

    classes: np.ndarray
    values: Callable[[np.ndarray], np.ndarray]
    n_classes: int
    _toeplitz: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self):
        c = np.asarray(self.classes)
        square = c.ndim == 2 and c.shape[0] == c.shape[1] and c.shape[0] > 0
        if not square or not np.issubdtype(c.dtype, np.integer):
            raise ValueError(f"SeparationSpectra: classes must be a square (n_el, n_el) integer array, "
                             f"got {c.shape} {c.dtype}")
        if c.min() < 0 or c.max() >= self.n_classes or not np.array_equal(c, c.T):
            raise ValueError("SeparationSpectra: classes must be symmetric with values in "
                             f"[0, {self.n_classes})")
        n = c.shape[0]
        # the class depends on |i - j| only (equal elements on a line or an arc): each dense block is a
        # strided window of one (2 n - 1) vector
        first = c[0]
        offset = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :])
        toe = first if np.array_equal(c, first[offset]) else None
        object.__setattr__(self, "classes", c)
        object.__setattr__(self, "_toeplitz", toe)

    @classmethod
    def from_separations(cls, d: np.ndarray, values_at: Callable[[np.ndarray, np.ndarray], np.ndarray],
                         decimals: int = 6) -> SeparationSpectra:
        """Classes from the distinct separations ``d`` (n_el, n_el) [m], rounded to ``decimals`` (1 um by
        default: the coherence changes by < 1e-9); ``values_at(f, d_k) -> (n_f, 3, n_classes)``."""
        d = np.asarray(d, dtype=float)
        if d.ndim != 2 or d.shape[0] != d.shape[1] or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError(f"SeparationSpectra: separations must be a finite (n_el, n_el) array >= 0, got "
                             f"{d.shape}")
        dr = np.round(0.5 * (d + d.T), decimals)
        du, inv = np.unique(dr, return_inverse=True)
        return cls(inv.reshape(d.shape), lambda f: values_at(f, du), int(du.size))

    @property
    def n_el(self) -> int:
        return int(self.classes.shape[0])

    def class_values(self, f: np.ndarray) -> np.ndarray:
        """``values(f)`` checked: (n_f, 3, n_classes) real and finite."""
        f = np.asarray(f, dtype=float)
        v = np.asarray(self.values(f))
        if v.shape != (f.size, 3, self.n_classes):
            raise ValueError(f"SeparationSpectra.values(f): expected ({f.size}, 3, {self.n_classes}), got "
                             f"{v.shape}")
        if np.iscomplexobj(v):
            if np.any(v.imag):
                raise ValueError("SeparationSpectra.values(f): quad-spectra (complex values) are not "
                                 "symmetric in the pair; give the dense blocks instead")
            v = v.real
        if not np.isfinite(np.sum(v)):
            bad = ~np.isfinite(v).reshape(f.size, -1).all(1)
            raise ValueError(f"SeparationSpectra.values(f): NaN/inf at frequencies {f[bad][:3]}")
        # subnormal values (a coherence exp(-a f d) underflowing at long separations and high frequencies)
        # are flushed to zero: they change no sum with a normal term, and make the BLAS products 2-3x slower
        return np.where(np.abs(v) < np.finfo(float).tiny, 0.0, v)

    def __call__(self, f: np.ndarray) -> np.ndarray:
        """Dense blocks ``(n_f, 3, n_el, n_el)``."""
        v = self.class_values(f)
        nf, n = v.shape[0], self.n_el
        if self._toeplitz is None:
            return v[:, :, self.classes]
        t = v[:, :, self._toeplitz]  # (n_f, 3, n): the value at |i - j|
        row = np.concatenate([t[..., :0:-1], t], axis=-1)  # (n_f, 3, 2n - 1), row[n - 1 + k] = t[|k|]
        out = np.empty((nf, 3, n, n))
        out[...] = sliding_window_view(row, n, axis=-1)[..., ::-1, :]  # [i, j] = row[n - 1 - i + j]
        return out


def pays(spectra: SeparationSpectra, nm: int, n_comp: int, n_f: int) -> bool:
    """Whether the separation path needs fewer flops than the dense blocks (and its basis fits in memory)."""
    n, K = spectra.n_el, spectra.n_classes
    ntri = nm * (nm + 1) // 2
    if n_comp * K * ntri * 8 > MAX_BASIS_BYTES:
        return False
    sep = n_comp * (n * n * nm * nm / 2 + n_f * K * ntri)
    dense = n_comp * n_f * (n * n * nm + n * nm * nm)
    return sep < dense


def modal_basis(spectra: SeparationSpectra, Wt: np.ndarray) -> np.ndarray:
    """``M`` (n_comp K, nm (nm + 1) / 2): the upper triangles (``np.triu_indices(nm)``) of ``M_c,k = sum_((i,
    j) in k) w_c,i w_c,j^T`` for the real modal load matrices ``Wt`` (n_comp, nm, n_el) of eq. 139; each pair
    once (``P + P^T`` over the pairs i < j, the diagonal pairs with weight 1/2)."""
    n_comp, nm, n = Wt.shape
    K = spectra.n_classes
    tu = np.triu_indices(nm)
    out = np.zeros((n_comp, K, tu[0].size))
    toe = spectra._toeplitz
    if toe is None:  # any classes: the pairs i <= j grouped by class
        iu = np.triu_indices(n)
        cls = spectra.classes[iu]
        order = np.argsort(cls, kind="stable")
        I, J = iu[0][order], iu[1][order]
        bounds = np.searchsorted(cls[order], np.arange(K + 1))
        half = np.where(I == J, 0.5, 1.0)
        groups = [(k, bounds[k], bounds[k + 1]) for k in range(K) if bounds[k + 1] > bounds[k]]
    for c in range(n_comp):
        WT = np.ascontiguousarray(Wt[c].T)  # (n_el, nm): the element windows as contiguous row blocks
        if toe is not None:  # the pairs (i, i + k) of offset k: one product of two row windows
            for k in range(n):
                P = WT[: n - k].T @ WT[k:]
                if k == 0:
                    P *= 0.5
                P += P.T
                out[c, toe[k]] += P[tu]
        else:
            for k, a, b in groups:
                P = (WT[I[a:b]] * half[a:b, None]).T @ WT[J[a:b]]
                P += P.T
                out[c, k] = P[tu]
    return out.reshape(n_comp * K, -1)


@dataclass(frozen=True)
class ModalBasis:
    """A prebuilt :func:`modal_basis`, reusable by every call whose buffeting matrices are ``scale`` times
    the reference ones (built by :func:`skewwind_ros.structure.frequency.separation_basis`).

    The modal load matrices are linear in the buffeting matrices, ``W(s A_b) = s W(A_b)`` (eq. 141 folded
    into eq. 139), so ``M(s A_b) = s^2 M(A_b)`` exactly and ``S_FF = s^2 (v @ M_ref)`` (eq. 139 over the
    classes). The quasi-steady buffeting matrix is ``1/2 rho U B [...]`` (eq. 51, and eq. 101 for the 2D+1D
    approach), linear in the mean speed: a basis built at U = 1 m/s serves every speed of one bridge,
    approach and direction with ``scale = U`` [m/s].

    Attributes
    ----------
    M : (n_active K, nm (nm + 1) / 2) the reference basis (:func:`modal_basis`).
    Wt : (n_active, nm, n_el) the reference modal load matrices (the turbulence components carrying load),
        kept to check a call's matrices against ``scale * Wt``.
    active : the turbulence components (0 u, 1 v, 2 w) that carry load.
    classes : (n_el, n_el) the class table it was built for; n_classes.
    scale : s: the basis of the buffeting matrices ``s A_ref`` (1 for the reference).
    """

    M: np.ndarray
    Wt: np.ndarray
    active: tuple[int, ...]
    classes: np.ndarray
    n_classes: int
    scale: float = 1.0

    def scaled(self, s: float) -> ModalBasis:
        """The basis of the buffeting matrices ``s`` times these (nothing is recomputed)."""
        s = float(s)
        if not (np.isfinite(s) and s > 0):
            raise ValueError(f"ModalBasis.scaled: expected a finite factor > 0, got {s!r}")
        return ModalBasis(self.M, self.Wt, self.active, self.classes, self.n_classes, self.scale * s)

    def fits(self, spectra: SeparationSpectra, Wt: np.ndarray, active) -> str | None:
        """None if this basis is that of ``spectra``'s classes and the modal load matrices ``Wt``
        (n_active, nm, n_el) of ``active`` components (``Wt == scale * self.Wt`` to 1e-10 of the largest
        entry: round-off of the scaling aside), else the reason it is not."""
        if not isinstance(spectra, SeparationSpectra):
            return "S_aa is not a SeparationSpectra"
        if spectra.n_classes != self.n_classes or (spectra.classes is not self.classes and not np.array_equal(
                spectra.classes, self.classes)):
            return "S_aa has another separation class table"
        if tuple(active) != self.active or Wt.shape != self.Wt.shape:
            return (f"modal load matrices of another shape or other loaded components ({Wt.shape}, "
                    f"{tuple(active)} against {self.Wt.shape}, {self.active})")
        ref = self.scale * self.Wt
        tol = 1e-10 * max(float(np.abs(ref).max()), np.finfo(float).tiny)
        if np.iscomplexobj(Wt) or not np.all(np.abs(Wt - ref) <= tol):
            return ("the buffeting matrices are not scale x those the basis was built for (another bridge, "
                    "approach, direction or scale?)")
        return None


def force_spectra(v: np.ndarray, M: np.ndarray, nm: int, scale: float = 1.0) -> np.ndarray:
    """``S_FF`` (n_f, nm, nm) from the class values ``v`` (n_f, n_comp, K) and :func:`modal_basis` ``M``,
    times ``scale`` (``s^2`` of a :class:`ModalBasis`)."""
    tri = v.reshape(v.shape[0], -1) @ M  # (n_f, nm (nm + 1) / 2)
    if scale != 1.0:
        tri *= scale
    out = np.empty((v.shape[0], nm, nm))
    r, c = np.triu_indices(nm)
    out[:, r, c] = tri
    out[:, c, r] = tri
    return out
