"""Input validation shared by the theory modules: every error names the offending input."""

from __future__ import annotations

import warnings

import numpy as np


class SkewWindWarning(UserWarning):
    """A finite result outside an approximation's validity range (e.g. 2D near beta = +-90 deg)."""


def as_float(name: str, x, *, shape_tail: tuple[int, ...] = ()) -> np.ndarray:
    """``x`` as a float array with finite values and the trailing shape, else ``ValueError`` naming it."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot be converted to a float array ({exc})") from None
    if shape_tail:
        n = len(shape_tail)
        if a.ndim < n or tuple(a.shape[-n:]) != tuple(shape_tail):
            want = ", ".join(map(str, shape_tail))
            raise ValueError(f"{name}: expected shape (..., {want}), got {a.shape}")
    # one reduction first (NaN/inf propagate into the sum); the element test only when it is not finite
    # (a NaN/inf, or finite values whose sum overflows)
    if not np.isfinite(a.sum()) and not np.isfinite(a).all():
        bad = np.argwhere(~np.isfinite(a))
        first = tuple(int(i) for i in bad[0]) if bad.size else ()
        raise ValueError(f"{name}: contains non-finite values (NaN/inf), first at index {first}")
    return a


def positive(name: str, x) -> np.ndarray:
    """Finite and strictly positive float array, else ``ValueError`` naming ``name``."""
    a = as_float(name, x)
    if np.any(a <= 0):
        bad = np.argwhere(np.atleast_1d(a) <= 0)[0]
        val = np.atleast_1d(a)[tuple(bad)]
        raise ValueError(f"{name}: must be > 0, got {val!r} at index {tuple(int(i) for i in bad)}")
    return a


def nonnegative(name: str, x) -> np.ndarray:
    """Finite and >= 0 float array, else ``ValueError`` naming ``name``."""
    a = as_float(name, x)
    if np.any(a < 0):
        raise ValueError(f"{name}: must be >= 0, got min {a.min()!r}")
    return a


def rotation(name: str, T, *, atol: float = 1e-6) -> np.ndarray:
    """A (...,3,3) proper orthonormal matrix stack, else ``ValueError`` naming ``name``."""
    T = as_float(name, T, shape_tail=(3, 3))
    err = np.abs(np.einsum("...ki,...kj->...ij", T, T) - np.eye(3)).max(axis=(-2, -1))
    if np.any(err > atol):
        raise ValueError(f"{name}: not orthonormal (max |T^T T - I| = {err.max():.3g} > {atol})")
    det = np.linalg.det(T)
    if np.any(det < 0):
        raise ValueError(f"{name}: not a proper rotation (det = {det.min():.3g} < 0; left-handed frame)")
    return T


def warn(msg: str) -> None:
    warnings.warn(msg, SkewWindWarning, stacklevel=3)
