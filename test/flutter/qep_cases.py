"""Random well-posed quadratic eigenproblems for the flutter solver tests (one home for the construction)."""

from __future__ import annotations

import numpy as np

from skewwind_ros.flutter.model import quadratic_eig


def random_qep(rng: np.random.Generator, n: int, m: int):
    """``m`` problems ``(s^2 M + s C + K) x = 0`` of size ``n`` (M symmetric positive definite, K
    diagonally dominant, light damping) and, per problem, the eigenpair of largest imaginary part from the
    full solution: ``(M, C, K, s_true (m,), x_true (m, n))``."""
    A = rng.normal(size=(m, n, n))
    M = A @ np.swapaxes(A, 1, 2) + n * np.eye(n)
    C = 0.1 * rng.normal(size=(m, n, n))
    K = rng.normal(size=(m, n, n)) + 5 * n * np.eye(n)
    s, X = quadratic_eig(M, C, K)
    j = np.argmax(s.imag, axis=1)  # one eigenpair per problem
    ar = np.arange(m)
    return M, C, K, s[ar, j], X[ar, :, j]
