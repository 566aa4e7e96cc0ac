"""Aerodynamic coefficient models C(beta, theta) with analytic partials (sec. 2, 3.1; eqs. 38, 45-48).

Three models share one interface, ``model.partials(beta, theta) -> (C_Ls, dC_Ls/dbeta, dC_Ls/dtheta)``, each
``(..., 6)`` in the element frame Ls, order ``[C_x, C_y, C_z, C_rx, C_ry, C_rz]``, forces normalised by ``B``
and moments by ``B**2`` (eq. 34), angles in radians:

* :class:`CoefficientTable` - wind-tunnel style table on a (beta, theta) grid; a bicubic tensor-product
  spline, periodic in beta (period 2 pi), not-a-knot in theta, with optional section-symmetry rules;
* :class:`CosineRuleCoefficients` - from normal-wind data C(0, theta) by the cosine rule (appendix);
* :class:`NormalCoefficients` - the 2D model: drag/lift/moment versus the projected angle of attack theta_yz,
  in Lnw (drag normalised by H), ``[C_D, 0, C_L, 0, C_M, 0]`` (eqs. 94, 99).

:func:`coefficients_to_Gw` / :func:`coefficients_to_Ls` convert between Ls and the mean-wind frame,
including the ``dT/dbeta``, ``dT/dtheta`` terms (eqs. 46-48).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skewwind_ros.theory._checks import as_float, warn
from skewwind_ros.theory.frames import T_LsLnw, T_LsLw_partials, block6


def _cubic_spline(*args, **kw):
    """``scipy.interpolate.CubicSpline(*args, **kw)``, imported when a table is first built.

    Measured import cost: scipy.interpolate is 0.31 of the 0.45 s that ``import skewwind_ros.theory`` takes;
    the users of the frames alone (wind/, dashboard/) need none of it.
    """
    from scipy.interpolate import CubicSpline  # lazy: measured import cost (docstring)

    return CubicSpline(*args, **kw)


__all__ = [
    "COMPONENTS",
    "CoefficientTable",
    "CosineRuleCoefficients",
    "NormalCoefficients",
    "coefficients_to_Gw",
    "coefficients_to_Ls",
    "MIRROR_X",
    "MIRROR_Y",
]

#: Component names of a 3D coefficient vector in Ls (eq. 34).
COMPONENTS = ("C_x", "C_y", "C_z", "C_rx", "C_ry", "C_rz")
#: C(-beta, theta) = MIRROR_X * C(beta, theta) for a section symmetric under x -> -x (any prismatic girder):
#: forces (-Fx, Fy, Fz), moments (pseudo-vector) (mx, -my, -mz).
MIRROR_X = np.array([-1.0, 1.0, 1.0, 1.0, -1.0, -1.0])
#: C(pi - beta, theta) = MIRROR_Y * C(beta, theta) for a section symmetric under y -> -y (left-right symmetric
#: deck): forces (Fx, -Fy, Fz), moments (-mx, my, -mz).
MIRROR_Y = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])

_HERMITE = np.array([[1.0, 0, 0, 0], [0, 0, 1, 0], [-3, 3, -2, -1], [2, -2, 1, 1]])


def _wrap(beta: np.ndarray) -> np.ndarray:
    """Wrap angles to ]-pi, pi]."""
    w = np.mod(beta + np.pi, 2 * np.pi) - np.pi
    return np.where(w <= -np.pi, np.pi, w)


def _strictly_increasing(name: str, x: np.ndarray) -> None:
    d = np.diff(x)
    if np.any(d == 0):
        i = int(np.argwhere(d == 0)[0, 0])
        raise ValueError(f"{name}: duplicated grid point {np.rad2deg(x[i]):.6g} deg (index {i} and {i + 1})")
    if np.any(d < 0):
        i = int(np.argwhere(d < 0)[0, 0])
        raise ValueError(f"{name}: grid not sorted ascending at index {i + 1} "
                         f"({np.rad2deg(x[i]):.6g} deg then {np.rad2deg(x[i + 1]):.6g} deg)")


class CoefficientTable:
    """C_Ls(beta, theta) from a table on a (beta, theta) grid: smooth bicubic spline, periodic in beta.

    The interpolant is the tensor product of a periodic cubic spline in beta (period 2 pi) and a not-a-knot
    cubic spline in theta; it is C2, reproduces the table at the nodes, and its partials are analytic (the
    exact derivatives of the interpolant), so linearised forces built from them are the exact Jacobians of the
    non-linear forces built from the same model. theta outside the table range raises ``ValueError`` (no
    extrapolation, no clipping).

    Parameters
    ----------
    beta : (nb,) yaw grid (rad), strictly increasing, within ]-pi, pi] after the symmetry expansion (a grid
        containing both -pi and pi is a duplicate and is rejected).
    theta : (nt,) inclination grid (rad), strictly increasing, nt >= 2, inside ]-pi/2, pi/2[.
    values : (nb, nt, 6) coefficients in Ls, ``[C_x, C_y, C_z, C_rx, C_ry, C_rz]``.
    symmetry : None, ``"x"`` or ``"xy"``.
        ``"x"``: the table covers beta in [0, pi] and C(-beta) = MIRROR_X C(beta) fills the rest;
        ``"xy"``: the table covers [0, pi/2] and C(pi - beta) = MIRROR_Y C(beta) is applied as well.
        The components that must vanish on a mirror line (e.g. C_x at beta = 0 for ``"x"``) are checked.
    source : free text naming where the data come from (kept for reports).
    theta_outside : ``"raise"`` (default) or ``"hold"``.
        What an inclination outside the table does: raise ``ValueError``, or (explicit opt-in) hold the edge
        values (d/dtheta = 0 there) and emit one :class:`~skewwind_ros.theory.SkewWindWarning` per call.
    """

    def __init__(self, beta, theta, values, *, symmetry: str | None = None, source: str = "",
                 theta_outside: str = "raise") -> None:
        if theta_outside not in ("raise", "hold"):
            raise ValueError(f"theta_outside: must be 'raise' or 'hold', got {theta_outside!r}")
        self.theta_outside = theta_outside
        b = as_float("beta", beta)
        t = as_float("theta", theta)
        v = as_float("values", values)
        if b.ndim != 1 or t.ndim != 1:
            raise ValueError(f"beta/theta: must be 1-D grids, got shapes {b.shape} and {t.shape}")
        if v.shape != (b.size, t.size, 6):
            raise ValueError(f"values: expected shape (len(beta), len(theta), 6) = ({b.size}, {t.size}, 6), "
                             f"got {v.shape}")
        _strictly_increasing("beta", b)
        _strictly_increasing("theta", t)
        if t.size < 2:
            raise ValueError(f"theta: need at least 2 grid points, got {t.size}")
        if t[0] <= -np.pi / 2 or t[-1] >= np.pi / 2:
            raise ValueError("theta: grid must lie inside ]-90, 90[ deg")
        b, v = self._expand(b, v, symmetry)
        if b[0] <= -np.pi - 1e-12 or b[-1] > np.pi + 1e-12:
            raise ValueError("beta: grid must lie within ]-180, 180] deg")
        if b[-1] - b[0] >= 2 * np.pi - 1e-12:
            raise ValueError("beta: grid contains both -180 and 180 deg (the same direction): "
                             "duplicated point")
        if b.size < 3:
            raise ValueError(f"beta: need at least 3 distinct directions for a periodic spline, got {b.size}")
        self.beta, self.theta, self.values = b, t, v
        self.symmetry, self.source = symmetry, source
        self._build()

    # -- construction -------------------------------------------------------------------------------------
    @staticmethod
    def _expand(b: np.ndarray, v: np.ndarray, symmetry: str | None):
        tol = 1e-9 * max(1.0, float(np.abs(v).max()))
        if symmetry is None:
            return b, v
        if symmetry not in ("x", "xy"):
            raise ValueError(f"symmetry: must be None, 'x' or 'xy', got {symmetry!r}")
        if symmetry == "xy":
            if b[0] < -1e-12 or b[-1] > np.pi / 2 + 1e-12:
                raise ValueError("beta: with symmetry='xy' the table must cover [0, 90] deg only")
            if abs(b[-1] - np.pi / 2) < 1e-12:
                bad = np.abs(v[-1] * (1 - MIRROR_Y)) > tol
                if np.any(bad):
                    c = COMPONENTS[int(np.argwhere(bad)[0, -1])]
                    raise ValueError(f"values: {c} must vanish at beta = 90 deg for symmetry 'xy' (y-mirror)")
                bm, vm = np.pi - b[-2::-1], v[-2::-1] * MIRROR_Y
            else:
                bm, vm = np.pi - b[::-1], v[::-1] * MIRROR_Y
            b, v = np.concatenate([b, bm]), np.concatenate([v, vm])
        if b[0] < -1e-12 or b[-1] > np.pi + 1e-12:
            raise ValueError("beta: with symmetry='x' the table must cover [0, 180] deg only")
        start = 0
        if abs(b[0]) < 1e-12:
            bad = np.abs(v[0] * (1 - MIRROR_X)) > tol
            if np.any(bad):
                c = COMPONENTS[int(np.argwhere(bad)[0, -1])]
                raise ValueError(f"values: {c} must vanish at beta = 0 for symmetry 'x' (x-mirror)")
            start = 1
        stop = b.size
        if abs(b[-1] - np.pi) < 1e-12:
            bad = np.abs(v[-1] * (1 - MIRROR_X)) > tol
            if np.any(bad):
                c = COMPONENTS[int(np.argwhere(bad)[0, -1])]
                raise ValueError(f"values: {c} must vanish at beta = 180 deg for symmetry 'x' (x-mirror)")
            stop = b.size - 1
        bm = -b[start:stop][::-1]
        vm = v[start:stop][::-1] * MIRROR_X
        return np.concatenate([bm, b]), np.concatenate([vm, v])

    def _build(self) -> None:
        b, t, v = self.beta, self.theta, self.values
        bext = np.append(b, b[0] + 2 * np.pi)
        vext = np.concatenate([v, v[:1]], axis=0)
        sb = _cubic_spline(bext, vext, axis=0, bc_type="periodic")
        fb = sb.derivative()(bext)
        ft = _cubic_spline(t, vext, axis=1).derivative()(t)
        fbt = _cubic_spline(t, fb, axis=1).derivative()(t)
        hb = np.diff(bext)[:, None, None]
        ht = np.diff(t)[None, :, None]
        # G[i, j, k, 4, 4] Hermite data of cell (i, j) for component k (values, d/ds, d/dt, d2/dsdt scaled).
        G = np.empty((b.size, t.size - 1, 6, 4, 4))
        f, fbs, fts, fbts = vext, fb, ft, fbt
        for p, (di, sc_b) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1)]):
            for q, (dj, sc_t) in enumerate([(0, 0), (1, 0), (0, 1), (1, 1)]):
                src = [[f, fts], [fbs, fbts]][sc_b][sc_t]
                val = src[di:di + b.size, dj:dj + t.size - 1]
                if sc_b:
                    val = val * hb
                if sc_t:
                    val = val * ht
                G[:, :, :, p, q] = val
        # coefficients a[p, q] of s**p t**q:  a = H G H^T
        coef = np.einsum("pa,ijkab,qb->ijqpk", _HERMITE, G, _HERMITE)
        self._coef = coef  # (nb, nt-1, 4 [theta power q], 4 [beta power p], 6)
        # power-major cells (4 [q], 4 [p], cells, 6): gathered along the cell axis, each Horner operand is
        # one contiguous (4, n, 6) or (n, 6) block (row-major cells made every operand a strided view)
        self._cells = np.ascontiguousarray(coef.reshape(-1, 4, 4, 6).transpose(1, 2, 0, 3))
        self._bext, self._hb, self._ht = bext, np.diff(bext), np.diff(t)
        # uniform grids (the usual wind-tunnel layout) are located arithmetically instead of by bisection
        self._ub = bool(np.allclose(self._hb, self._hb[0], rtol=1e-12, atol=0))
        self._ut = bool(np.allclose(self._ht, self._ht[0], rtol=1e-12, atol=0))
        self._h0 = np.array([[self._hb[0]], [self._ht[0]]])         # (2, 1) steps of both uniform grids
        self._ij_max = np.array([[b.size - 1], [t.size - 2]], np.intp)  # (2, 1) last cell of each

    # -- evaluation ---------------------------------------------------------------------------------------
    def _locate(self, beta: np.ndarray, theta: np.ndarray):
        t = self.theta
        if self._ub and self._ut and not (theta.size and (theta.min() < t[0] or theta.max() > t[-1])):
            # both grids uniform, theta inside: beta and theta located together, the same operations
            x = np.empty((2, beta.size))
            np.subtract(beta, self._bext[0], out=x[0])
            np.mod(x[0], 2 * np.pi, out=x[0])  # in [0, 2 pi)
            np.subtract(theta, t[0], out=x[1])
            x /= self._h0
            ij = x.astype(np.intp)
            np.minimum(ij, self._ij_max, out=ij)
            x -= ij
            return ij[0], ij[1], x[0], x[1]
        d = np.mod(beta - self._bext[0], 2 * np.pi)  # in [0, 2 pi)
        nb = self.beta.size
        if self._ub:
            x = d / self._hb[0]
            i = np.minimum(x.astype(np.intp), nb - 1)
            s = x - i
        else:
            bw = self._bext[0] + d
            i = np.clip(np.searchsorted(self._bext, bw, side="right") - 1, 0, nb - 1)
            s = (bw - self._bext[i]) / self._hb[i]
        t = self.theta
        if theta.size and (theta.min() < t[0] or theta.max() > t[-1]):
            if self.theta_outside == "raise":
                bad = theta[(theta < t[0]) | (theta > t[-1])].ravel()[0]
                raise ValueError(f"theta: {np.rad2deg(bad):.6g} deg is outside the coefficient table range "
                                 f"[{np.rad2deg(t[0]):.6g}, {np.rad2deg(t[-1]):.6g}] deg (no extrapolation; "
                                 "theta_outside='hold' holds the edge values explicitly)")
            warn("CoefficientTable: inclinations outside the table range were held at the edge values "
                 "(theta_outside='hold')")
            theta = np.clip(theta, t[0], t[-1])
        if self._ut:
            y = (theta - t[0]) / self._ht[0]
            j = np.minimum(y.astype(np.intp), t.size - 2)
            u = y - j
        else:
            j = np.clip(np.searchsorted(t, theta, side="right") - 1, 0, t.size - 2)
            u = (theta - t[j]) / self._ht[j]
        return i, j, s, u

    def _eval(self, beta, theta, derivatives: bool, chunk: int = 4096, checked: bool = True):
        b = as_float("beta", beta) if checked else beta
        t = as_float("theta", theta) if checked else theta
        if b.shape != t.shape:
            b, t = np.broadcast_arrays(b, t)
        shape = b.shape
        b, t = b.ravel(), t.ravel()
        outs = [np.empty((b.size, 6)) for _ in range(3 if derivatives else 1)]
        nt1 = self.theta.size - 1
        for lo in range(0, b.size, chunk):
            sl = slice(lo, lo + chunk)
            i, j, s, u = self._locate(b[sl], t[sl])
            n = s.size
            a = np.take(self._cells, i * nt1 + j, axis=2)  # (4 theta powers q, 4 beta powers p, n, 6)
            u6, s6 = np.repeat(u, 6).reshape(n, 6), np.repeat(s, 6).reshape(n, 6)
            # Horner in theta: v[p] = sum_q a[q, p] u**q, then in beta: C = sum_p v[p] s**p
            v = a[3] * u6
            v += a[2]
            v *= u6
            v += a[1]
            v *= u6
            v += a[0]
            _horner_cubic(v, s6, outs[0][sl])
            if derivatives:
                db = outs[1][sl]  # d/ds = v1 + 2 v2 s + 3 v3 s**2, then d s / d beta = 1 / h_beta
                np.multiply(v[3], 3.0 * s6, out=db)
                db += 2.0 * v[2]
                db *= s6
                db += v[1]
                db /= self._hb[i][:, None]
                vt = a[3] * (3.0 * u6)  # d/du of the theta polynomial
                vt += 2.0 * a[2]
                vt *= u6
                vt += a[1]
                dt = _horner_cubic(vt, s6, outs[2][sl])
                dt /= self._ht[j][:, None]
                if self.theta_outside == "hold":
                    held = (t[sl] < self.theta[0]) | (t[sl] > self.theta[-1])
                    dt[held] = 0.0
        return [o.reshape(shape + (6,)) for o in outs]

    def partials(self, beta, theta):
        """Coefficients and analytic partials at (beta, theta) (rad, broadcast): three (..., 6) arrays, Ls."""
        return tuple(self._eval(beta, theta, True))

    def __call__(self, beta, theta) -> np.ndarray:
        """C_Ls(beta, theta), ``(..., 6)`` (values only: faster than :meth:`partials`)."""
        return self._eval(beta, theta, False)[0]

    def values_of(self, beta: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """:meth:`__call__` of angles known to be finite float arrays (no input conversion: for inner loops
        such as :class:`~skewwind_ros.theory.forces_3d.Forces3D`, whose angles come out of ``arctan2``);
        the same values and the same error for an inclination outside the table."""
        return self._eval(beta, theta, False, checked=False)[0]

    # -- CSV ----------------------------------------------------------------------------------------------
    @classmethod
    def from_csv(cls, path, *, symmetry: str | None = "from-file",
                 theta_outside: str = "raise") -> CoefficientTable:
        """Read a table: columns ``beta_deg, theta_deg, C_x, C_y, C_z, C_rx, C_ry, C_rz``.

        Rows form a full grid sorted by beta then theta (ascending). ``#`` lines are comments; a comment line
        ``# symmetry: x`` (or ``xy`` / ``none``) sets the symmetry rule unless ``symmetry`` is given. Errors
        name the file, the line and the column.
        """
        path = Path(path)
        rows, meta, lines = _read_numeric_csv(path, ["beta_deg", "theta_deg", *COMPONENTS])
        a = np.array(rows)
        bvals = list(dict.fromkeys(a[:, 0].tolist()))
        tvals = list(dict.fromkeys(a[:, 1].tolist()))
        nb, nt = len(bvals), len(tvals)
        if a.shape[0] != nb * nt:
            raise ValueError(f"{path}: rows do not form a full grid ({a.shape[0]} rows for {nb} beta x {nt} "
                             "theta values; missing or duplicated (beta, theta) points)")
        grid_b = np.repeat(np.array(bvals), nt)
        grid_t = np.tile(np.array(tvals), nb)
        bad = np.argwhere((a[:, 0] != grid_b) | (a[:, 1] != grid_t))
        if bad.size:
            r = int(bad[0, 0])
            raise ValueError(f"{path}:{lines[r]}: rows must be sorted by beta_deg then theta_deg on a "
                             "full grid "
                             f"(got beta={a[r, 0]:g}, theta={a[r, 1]:g}; expected beta={grid_b[r]:g}, "
                             f"theta={grid_t[r]:g})")
        if symmetry == "from-file":
            sym = meta.get("symmetry", "none").lower()
            symmetry = None if sym in ("none", "") else sym
        try:
            return cls(np.deg2rad(bvals), np.deg2rad(tvals), a[:, 2:].reshape(nb, nt, 6), symmetry=symmetry,
                       source=meta.get("source", str(path)), theta_outside=theta_outside)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None

    def to_csv(self, path, *, header_comment: str = "") -> None:
        """Write the (expanded) table in the :meth:`from_csv` format (symmetry none)."""
        path = Path(path)
        with path.open("w", newline="") as fh:
            for line in header_comment.splitlines():
                fh.write(f"# {line}\n")
            fh.write("# symmetry: none\n")
            fh.write(",".join(["beta_deg", "theta_deg", *COMPONENTS]) + "\n")
            for ib, bb in enumerate(self.beta):
                for it, tt in enumerate(self.theta):
                    vals = ",".join(f"{x:.10g}" for x in self.values[ib, it])
                    fh.write(f"{np.rad2deg(bb):.10g},{np.rad2deg(tt):.10g},{vals}\n")

    @classmethod
    def sample(cls, model, beta, theta, *, source: str = "") -> CoefficientTable:
        """Tabulate any model with ``partials`` (e.g. a cosine-rule model) on a (beta, theta) grid."""
        b = as_float("beta", beta)
        t = as_float("theta", theta)
        B, T = np.meshgrid(b, t, indexing="ij")
        return cls(b, t, model.partials(B, T)[0], source=source or f"sampled from {type(model).__name__}")


@dataclass(frozen=True)
class NormalCoefficients:
    """Normal-wind (2D) coefficients versus the angle of attack theta_yz: C_D (by H), C_L, C_M.

    C_L is normalised by B, C_M by B^2.

    Cubic not-a-knot splines through the data; ``partials(theta_yz)`` returns ``C_Lnw = [C_D, 0, C_L, 0, C_M,
    0]`` and its derivative ``C'_Lnw`` (eq. 99), both ``(..., 6)``. Out-of-range angles raise ``ValueError``.
    The drag acts along D, the lift along L and the moment about A (Lnw frame, eqs. 85-91).
    """

    theta: np.ndarray
    C_D: np.ndarray
    C_L: np.ndarray
    C_M: np.ndarray
    source: str = ""

    def __post_init__(self) -> None:
        t = as_float("theta", self.theta)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"theta: need a 1-D grid of >= 2 points, got shape {t.shape}")
        _strictly_increasing("theta", t)
        arrs = []
        for name in ("C_D", "C_L", "C_M"):
            a = as_float(name, getattr(self, name))
            if a.shape != t.shape:
                raise ValueError(f"{name}: expected shape {t.shape} (like theta), got {a.shape}")
            arrs.append(a)
        object.__setattr__(self, "theta", t)
        for name, a in zip(("C_D", "C_L", "C_M"), arrs):
            object.__setattr__(self, name, a)
        object.__setattr__(self, "_spline", _cubic_spline(t, np.stack(arrs, axis=-1), axis=0))

    def partials(self, theta_yz) -> tuple[np.ndarray, np.ndarray]:
        """``(C_Lnw, dC_Lnw/dtheta_yz)`` at ``theta_yz`` (rad), each ``(..., 6)``."""
        x = as_float("theta_yz", theta_yz)
        t = self.theta
        if np.any(x < t[0]) or np.any(x > t[-1]):
            bad = x[(x < t[0]) | (x > t[-1])].ravel()[0]
            raise ValueError(f"theta_yz: {np.rad2deg(bad):.6g} deg is outside the normal-wind table range "
                             f"[{np.rad2deg(t[0]):.6g}, {np.rad2deg(t[-1]):.6g}] deg (no extrapolation)")
        sp = self._spline
        c, d = sp(x), sp.derivative()(x)
        C = np.zeros(x.shape + (6,))
        D = np.zeros(x.shape + (6,))
        C[..., [0, 2, 4]] = c
        D[..., [0, 2, 4]] = d
        return C, D

    def __call__(self, theta_yz) -> np.ndarray:
        return self.partials(theta_yz)[0]

    @classmethod
    def from_csv(cls, path) -> NormalCoefficients:
        """Read ``theta_deg, C_D, C_L, C_M`` (``#`` comments; ``# source: ...``).

        Errors name the file, line and column.
        """
        path = Path(path)
        rows, meta, _ = _read_numeric_csv(path, ["theta_deg", "C_D", "C_L", "C_M"])
        a = np.array(rows)
        try:
            return cls(np.deg2rad(a[:, 0]), a[:, 1], a[:, 2], a[:, 3], source=meta.get("source", str(path)))
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None


class CosineRuleCoefficients:
    """3D coefficients from normal-wind data by the cosine rule: ``C_Ls(b, t) = C_Ls(0, t) cos^2 b``.

    ``C_Ls(0, theta) = B^-1 T_LsLnw(theta, S=+1) B_Lnw C_Lnw(theta)`` converts the normal-wind
    drag/lift/moment
    (drag normalised by ``H``) into the Ls components normalised by ``B`` as in eq. 34. For |beta| > 90 deg
    (wind on the other face) the section is assumed mirror-symmetric in y (``MIRROR_Y``), so the model is C1
    and periodic in beta; C_x, C_ry, C_rz are zero. Partials are analytic.
    """

    def __init__(self, normal: NormalCoefficients, B: float, H: float) -> None:
        if not isinstance(normal, NormalCoefficients):
            raise ValueError(f"normal: expected NormalCoefficients, got {type(normal).__name__}")
        self.normal = normal
        self.B = float(as_float("B", B))
        self.H = float(as_float("H", H))
        if self.B <= 0 or self.H <= 0:
            raise ValueError(f"B, H: must be > 0, got B={self.B}, H={self.H}")
        self.source = f"cosine rule from normal-wind data ({normal.source})"

    def _c0(self, theta: np.ndarray):
        C, D = self.normal.partials(theta)
        bl = np.array([self.H, 0, self.B, 0, self.B**2, 0])
        inv = np.array([1 / self.B] * 3 + [1 / self.B**2] * 3)
        T = block6(T_LsLnw(theta, np.ones_like(theta)))
        # d T_LsLnw / d theta_yz (S = +1): T = R_Z(pi/2) R_Y(-t)
        c, s = np.cos(theta), np.sin(theta)
        dT3 = np.zeros(theta.shape + (3, 3))
        dT3[..., 1, 0] = -s
        dT3[..., 2, 0] = c
        dT3[..., 1, 2] = -c
        dT3[..., 2, 2] = -s
        dT = block6(dT3)
        C0 = inv * np.einsum("...ij,...j->...i", T, bl * C)
        dC0 = inv * (np.einsum("...ij,...j->...i", dT, bl * C) + np.einsum("...ij,...j->...i", T, bl * D))
        return C0, dC0

    def partials(self, beta, theta):
        b = as_float("beta", beta)
        t = as_float("theta", theta)
        b, t = np.broadcast_arrays(b, t)
        C0, dC0 = self._c0(t)
        front = (np.cos(b) >= 0)[..., None]
        M = np.where(front, 1.0, MIRROR_Y)
        c2 = (np.cos(b) ** 2)[..., None]
        dc2 = (-np.sin(2 * b))[..., None]
        return M * C0 * c2, M * C0 * dc2, M * dC0 * c2

    def __call__(self, beta, theta) -> np.ndarray:
        return self.partials(beta, theta)[0]


def coefficients_to_Gw(C_Ls, dC_Ls_dbeta, dC_Ls_dtheta, beta, theta):
    """Ls coefficients -> mean-wind-frame coefficients with partials (eqs. 46-48, inverted).

    ``C_Gw = T_LwLs C_Ls``; ``dC_Gw/dbeta = dT_LwLs/dbeta C_Ls + T_LwLs dC_Ls/dbeta`` (and theta alike), with
    ``T_LwLs = T_LsLw(beta, theta)^T`` (eq. 37). "Gw" is the paper's: the mean wind frame whose Y axis lies
    in the element xy-plane (= Gw for horizontal elements; see :func:`skewwind_ros.theory.T_LwGw`). All
    ``(..., 6)``.
    """
    C = as_float("C_Ls", C_Ls, shape_tail=(6,))
    Cb = as_float("dC_Ls_dbeta", dC_Ls_dbeta, shape_tail=(6,))
    Ct = as_float("dC_Ls_dtheta", dC_Ls_dtheta, shape_tail=(6,))
    T, Tb, Tt = T_LsLw_partials(beta, theta)
    T, Tb, Tt = (np.swapaxes(x, -1, -2) for x in (T, Tb, Tt))

    def ap(M, v):
        return np.concatenate([np.einsum("...ij,...j->...i", M, v[..., :3]),
                               np.einsum("...ij,...j->...i", M, v[..., 3:])], axis=-1)

    return ap(T, C), ap(Tb, C) + ap(T, Cb), ap(Tt, C) + ap(T, Ct)


def coefficients_to_Ls(C_Gw, dC_Gw_dbeta, dC_Gw_dtheta, beta, theta):
    """Mean-wind-frame coefficients -> Ls with partials (eqs. 46-48): ``C_Ls = T_LsGw C_Gw`` etc.

    All arrays ``(..., 6)``.
    """
    C = as_float("C_Gw", C_Gw, shape_tail=(6,))
    Cb = as_float("dC_Gw_dbeta", dC_Gw_dbeta, shape_tail=(6,))
    Ct = as_float("dC_Gw_dtheta", dC_Gw_dtheta, shape_tail=(6,))
    T, Tb, Tt = T_LsLw_partials(beta, theta)

    def ap(M, v):
        return np.concatenate([np.einsum("...ij,...j->...i", M, v[..., :3]),
                               np.einsum("...ij,...j->...i", M, v[..., 3:])], axis=-1)

    return ap(T, C), ap(Tb, C) + ap(T, Cb), ap(Tt, C) + ap(T, Ct)


def _read_numeric_csv(path: Path, header: list[str]) -> tuple[list[list[float]], dict[str, str], list[int]]:
    """Rows of a numeric CSV table with a fixed ``header``, ``# key: value`` comment metadata.

    Returns (rows of floats, metadata with lower-case keys, source line number of each row). Errors name the
    file, the line and the column: wrong header, wrong column count, a cell that is not a number or is not
    finite, no data rows.
    """
    seen_header, rows, meta, lines = False, [], {}, []
    with path.open(newline="") as fh:
        for lineno, line in enumerate(fh, start=1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                if ":" in s:
                    k, _, val = s[1:].partition(":")
                    meta[k.strip().lower()] = val.strip()
                continue
            cells = [c.strip() for c in next(csv.reader([s]))]
            if not seen_header:
                if cells != header:
                    raise ValueError(f"{path}:{lineno}: header must be {','.join(header)}, got {s!r}")
                seen_header = True
                continue
            if len(cells) != len(header):
                raise ValueError(f"{path}:{lineno}: expected {len(header)} columns, got {len(cells)}")
            vals = []
            for name, c in zip(header, cells):
                try:
                    x = float(c)
                except ValueError:
                    raise ValueError(f"{path}:{lineno}: column {name}: not a number: {c!r}") from None
                if not np.isfinite(x):
                    raise ValueError(f"{path}:{lineno}: column {name}: non-finite value {c!r}")
                vals.append(x)
            rows.append(vals)
            lines.append(lineno)
    if not rows:
        raise ValueError(f"{path}: no data rows")
    return rows, meta, lines


def _horner_cubic(v: np.ndarray, s: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out = v0 + s (v1 + s (v2 + s v3))`` in place, ``v`` (4, n, 6) (power-major: each ``v[p]``
    contiguous), ``s`` (n, 6) or broadcastable; returns ``out``."""
    np.multiply(v[3], s, out=out)
    out += v[2]
    out *= s
    out += v[1]
    out *= s
    out += v[0]
    return out
