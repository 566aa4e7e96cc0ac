"""Non-linear 3D skew-wind forces per unit length (sec. 3.1.1 eqs. 34-39; sec. 3.2.1 eqs. 22-27, 52-54).

The instantaneous (relative) wind ``U~~_Gw = [U + u - Ddot_Xu, v - Ddot_Yv, w - Ddot_Zw]`` (eqs. 22-26) is
expressed in the displaced element frame ``U~~_Lsd = T_LsdLs T_LsGw U~~_Gw`` (eq. 27, T_LsdLs of eq. 28), its
yaw and inclination follow (eqs. 30-31), and the force is (eqs. 34, 52)

    f~~_ad,Gw = T_GwLs T_LsLsd 1/2 rho |U~~|^2 diag(B,B,B,B^2,B^2,B^2) C_Ls(beta~~, theta~~),

which equals eq. 52's ``T_GwLs T_LsLsd T_LsdLw~~ ... C_Lw~~`` because ``C_Ls = T_LsLw C_Lw`` (eq. 38). The
buffeting part subtracts the mean force (eq. 39). Everything is vectorised: elements on one axis, any number
of leading (e.g. time) axes.
"""

from __future__ import annotations

import math

import numpy as np

from skewwind_ros.theory._checks import as_float, positive, rotation
from skewwind_ros.theory.frames import T_LsdLs_of, wind_angles, wind_angles_xyz

__all__ = ["Forces3D", "forces_3d", "mean_forces_3d"]


def _bdiag(B: np.ndarray) -> np.ndarray:
    B = np.asarray(B, dtype=float)[..., None]
    return np.concatenate([np.repeat(B, 3, -1), np.repeat(B**2, 3, -1)], axis=-1)


#: operand size (values) above which einsum's path optimisation pays for its ~50 us of planning per call:
#: the twin's per-step calls (one row of ~200 elements, 600 values) stay below it, the internal blocks of
#: large batches (_BLOCK samples) are above it.
_OPTIMIZE_ABOVE = 5_000


def _einsum(spec: str, A: np.ndarray, X: np.ndarray) -> np.ndarray:
    return np.einsum(spec, A, X, optimize=X.size > _OPTIMIZE_ABOVE)


def _apply6(T: np.ndarray, f: np.ndarray) -> np.ndarray:
    """block6(T) @ f for f (..., 6): both triplets in one contraction."""
    g = f.reshape(f.shape[:-1] + (2, 3))
    return _einsum("...ij,...kj->...ki", T, g).reshape(f.shape[:-1] + (6,))


def mean_forces_3d(coeffs, T_LsGw, U, B, rho=1.25) -> np.ndarray:
    """Mean wind forces per unit length in Gw (eq. 39): ``T_GwLs 1/2 rho U^2 B C_Ls(beta, theta)``.

    T_LsGw (E, 3, 3); U, B scalar or (E,) (m/s, m). Returns (E, 6) (N/m, N m/m).
    """
    T = rotation("T_LsGw", T_LsGw)
    U = positive("U", U)
    B = positive("B", B)
    beta, theta = wind_angles(T[..., :, 0])
    C = coeffs(beta, theta)
    f_Ls = 0.5 * float(rho) * U[..., None] ** 2 * _bdiag(B) * C
    return _apply6(np.swapaxes(T, -1, -2), f_Ls)


def forces_3d(coeffs, T_LsGw, U, a_Gw, B, rho=1.25, Delta_Gw=None, Delta_dot_Gw=None, *,
              buffeting: bool = True, exact_rotation: bool = True) -> np.ndarray:
    """Non-linear 3D aerodynamic forces per unit length in Gw (eqs. 34-39; with motion eqs. 52-54).

    Parameters
    ----------
    coeffs : coefficient model with ``partials(beta, theta) -> (C_Ls, ...)`` (e.g. CoefficientTable).
    T_LsGw : (E, 3, 3) element frames relative to Gw.
    U : scalar or (E,) mean wind speed (m/s), > 0.
    a_Gw : (..., E, 3) turbulence [u, v, w] in Gw (m/s); leading axes (e.g. time) are batch axes.
    B : scalar or (E,) section width (m).  rho : air density (kg/m^3).
    Delta_Gw : optional (..., E, 6) element displacements in Gw; only the rotations [3:] matter (eq. 28).
    Delta_dot_Gw : optional (..., E, 6) element velocities in Gw; only the translations [:3] matter (eqs.
    22-24). buffeting : return f_b = f_ad - f_mean (eq. 39; default) or the total f_ad.
    exact_rotation : displaced frame by eq. 28 (True) or its linearisation eq. 29 (False).

    Returns
    -------
    (..., E, 6) forces (N/m) and moments (N m/m) per unit length in Gw.

    Raises
    ------
    ValueError
        non-finite inputs, wrong shapes, U <= 0, B <= 0, an instantaneous inclination outside the coefficient
        table, or a relative wind along the element z axis (yaw undefined).

    See Also
    --------
    Forces3D : the same with the per-element inputs fixed (validated and the mean force computed once), for
        repeated calls such as a time-stepping loop.
    """
    return Forces3D(coeffs, T_LsGw, U, B, rho, exact_rotation=exact_rotation)(
        a_Gw, Delta_Gw, Delta_dot_Gw, buffeting=buffeting)


class Forces3D:
    """:func:`forces_3d` for fixed element frames, mean wind speeds and widths (eqs. 34-39, 52-54).

    What does not change from one time step to the next is checked once here (``T_LsGw`` proper rotations,
    ``U``, ``B`` > 0) and the mean force of eq. 39 is computed once, on the first buffeting call; each call
    then only checks and processes the per-step inputs. Parameters and errors as :func:`forces_3d`.

    ``T_GwX`` (E, 3, 3), optional: the frame X of the element motion given to a call and of the forces it
    returns (``v_Gw = T_GwX v_X``; e.g. the structure's Gs with ``T_GwGs``); the turbulence stays in Gw.
    Default: X = Gw. The rotation X -> Ls is chained once here, so a call in X costs what a call in Gw does.
    """

    def __init__(self, coeffs, T_LsGw, U, B, rho=1.25, *, exact_rotation: bool = True, T_GwX=None):
        T = rotation("T_LsGw", T_LsGw)
        if T.ndim != 3:
            raise ValueError(f"T_LsGw: expected shape (E, 3, 3), got {T.shape}")
        self.coeffs, self.T, self.E = coeffs, T, T.shape[0]
        # the unchecked evaluation of a coefficient table (the angles of a block are finite by construction)
        self._C_of = getattr(coeffs, "values_of", coeffs)
        self.U, self.B = positive("U", U), positive("B", B)
        self.rho, self.exact_rotation = float(rho), bool(exact_rotation)
        self._Ue = np.broadcast_to(self.U, (self.E,))
        self._Bd = _bdiag(np.broadcast_to(self.B, (self.E,)))
        if T_GwX is None:
            self.T_GwX, TX = None, T
        else:
            X = rotation("T_GwX", T_GwX)
            if X.shape != T.shape:
                raise ValueError(f"T_GwX: expected shape {T.shape} (like T_LsGw), got {X.shape}")
            self.T_GwX, TX = X, T @ X
        self._TX = np.ascontiguousarray(TX)                      # X -> Ls
        self._TXt = np.ascontiguousarray(np.swapaxes(TX, 1, 2))   # its transpose (row vectors @ it)
        self._U_Ls = self._Ue[:, None] * T[:, :, 0]             # the mean wind [U, 0, 0]_Gw in Ls (E, 3)
        self._qBd = 0.5 * self.rho * self._Bd                   # 1/2 rho diag(B, B, B, B^2, B^2, B^2) (E, 6)
        self._mean: np.ndarray | None = None

    @property
    def mean(self) -> np.ndarray:
        """Mean force per unit length (E, 6) in Gw (eq. 39), or in X when ``T_GwX`` was given."""
        if self._mean is None:
            m = mean_forces_3d(self.coeffs, self.T, self.U, self.B, self.rho)
            self._mean = m if self.T_GwX is None else _apply6(np.swapaxes(self.T_GwX, -1, -2), m)
        return self._mean

    def __call__(self, a_Gw, Delta_Gw=None, Delta_dot_Gw=None, *, buffeting: bool = True,
                 motion=None) -> np.ndarray:
        """Forces (..., E, 6) in Gw (or X) for turbulence ``a_Gw`` (..., E, 3) in Gw and optional element
        motion (..., E, 6) in Gw (or X). ``motion`` (..., E, 12): both in one array, ``[Delta, Delta_dot]``
        (the twin's element motion), instead of ``Delta_Gw`` and ``Delta_dot_Gw``: the rotations and the
        translational velocities are then read in place (adjacent columns 3:9)."""
        E = self.E
        a = as_float("a_Gw", a_Gw, shape_tail=(E, 3))
        M = None
        if motion is not None:
            if Delta_Gw is not None or Delta_dot_Gw is not None:
                raise ValueError("motion: give either motion or Delta_Gw/Delta_dot_Gw, not both")
            M = as_float("motion", motion, shape_tail=(E, 12))
            D, Dd = M[..., :6], M[..., 6:]
        else:
            D = None if Delta_Gw is None else as_float("Delta_Gw", Delta_Gw, shape_tail=(E, 6))
            Dd = None if Delta_dot_Gw is None else as_float("Delta_dot_Gw", Delta_dot_Gw, shape_tail=(E, 6))
        leads = [x.shape[:-2] for x in (a, D, Dd) if x is not None]
        lead = leads[0] if all(s == leads[0] for s in leads) else np.broadcast_shapes(*leads)
        n = math.prod(lead)

        def flat(x, k):
            if x is None:
                return None
            return x.reshape(n, E, k) if x.shape[:-2] == lead else np.broadcast_to(x, lead + (E, k)).reshape(
                n, E, k)

        if M is not None:
            M2 = flat(M, 12)
            a2, D2, Dd2 = flat(a, 3), M2[..., :6], M2[..., 6:]
        else:
            M2, (a2, D2, Dd2) = None, (flat(a, 3), flat(D, 6), flat(Dd, 6))
        step = max(1, _BLOCK // max(E, 1))  # rows per block: keeps the intermediates in cache

        def block(sl):
            return self._block(a2[sl], None if D2 is None else D2[sl], None if Dd2 is None else Dd2[sl],
                               None if M2 is None else M2[sl])

        if n <= step:  # one block (a time step): its array is the result
            out = block(slice(None))
        else:
            out = np.empty((n, E, 6))
            for lo in range(0, n, step):
                out[lo:lo + step] = block(slice(lo, lo + step))
        if buffeting:
            out -= self.mean
        return out.reshape(lead + (E, 6))

    def _block(self, a, D, Dd, M=None):
        """eqs. 22-27, 30-31, 34-35/52-54 for (rows, E) samples; returns (rows, E, 6) f_ad in Gw (or X).

        ``U~~_Ls = T_LsGw (a + [U, 0, 0]) - T_LsX Delta_dot_X`` (eqs. 22-26), ``U~~_Lsd = T_LsdLs U~~_Ls``
        (eq. 27) with T_LsdLs from the rotations ``T_LsX Delta_X[3:]`` (eqs. 28-29); the force in Lsd rotated
        back to X by ``T_XLs T_LsLsd`` (eq. 52). The small rotations are batched matrix products on row
        vectors (``v^T T^T = (T v)^T``): a few calls per block whatever its size.
        """
        V = _einsum("eij,...ej->...ei", self.T, a)
        V += self._U_Ls
        # the motion in Ls: rows [rotation, translational velocity] (..., E, 2, 3) @ T_LsX^T
        if M is not None:  # [Delta, Delta_dot] in one array: rows [rotation, velocity] are columns 3:9
            mo = np.matmul(M[..., 3:9].reshape(M.shape[:-1] + (2, 3)), self._TXt)
            r, Vm = mo[..., 0, :], mo[..., 1, :]
        elif D is not None and Dd is not None:
            mo = np.matmul(np.stack([D[..., 3:], Dd[..., :3]], axis=-2), self._TXt)
            r, Vm = mo[..., 0, :], mo[..., 1, :]
        else:
            r = None if D is None else np.matmul(D[..., None, 3:], self._TXt)[..., 0, :]
            Vm = None if Dd is None else np.matmul(Dd[..., None, :3], self._TXt)[..., 0, :]
        if Vm is not None:
            V -= Vm
        Tm = None
        if r is not None:
            Tm = np.ascontiguousarray(T_LsdLs_of(r, linearised=not self.exact_rotation))  # Ls -> Lsd
            V = np.einsum("...ij,...j->...i", Tm, V)
        x, y, z = V[..., 0], V[..., 1], V[..., 2]
        beta, theta = wind_angles_xyz(x, y, z)
        C = self._C_of(beta, theta)
        q = np.einsum("...i,...i->...", V, V)  # |U~~|^2
        f = C * q[..., None]
        f *= self._qBd  # in Lsd (or Ls)
        # back to X, both triplets (rows of g): g T_LsdLs = (T_LsLsd g^T)^T, then @ T_LsX = (T_XLs ...)^T
        g = f.reshape(f.shape[:-1] + (2, 3))
        if Tm is not None:
            g = np.matmul(g, Tm)
        return np.matmul(g, self._TX).reshape(f.shape)


#: samples (element x time step) per internal block of forces_3d
_BLOCK = 8192
