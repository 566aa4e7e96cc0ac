"""Scanlan's 18 aerodynamic (flutter) derivatives P*, H*, A* 1..6.

Convention (Scanlan & Tomko 1971, Simiu & Scanlan 1996), per unit span, ``K = B omega / U`` on the FULL
deck width B, heave ``h`` positive DOWN, pitch ``alpha`` positive NOSE-UP, sway ``p`` positive DOWNWIND, lift
``L`` positive down, moment ``M`` nose-up, drag ``D`` downwind::

    L = 1/2 rho U^2 B   [K H1 h'/U + K H2 B a'/U + K^2 H3 a + K^2 H4 h/B + K H5 p'/U + K^2 H6 p/B]
    M = 1/2 rho U^2 B^2 [K A1 h'/U + K A2 B a'/U + K^2 A3 a + K^2 A4 h/B + K A5 p'/U + K^2 A6 p/B]
    D = 1/2 rho U^2 B   [K P1 p'/U + K P2 B a'/U + K^2 P3 a + K^2 P4 p/B + K P5 h'/U + K^2 P6 h/B]

Conversion to the skew-wind paper's Ls convention (its eqs. 65-69: ``y`` across the deck, pointing downwind
for normal wind, ``z`` up, ``rx`` about the deck axis; forces ``f_y, f_z, m_rx``). With the wind along +y,
``z = -h``, ``f_z = -L``, ``rx = -alpha`` (+rx lowers the windward edge), ``m_rx = -M``, ``y = p``,
``f_y = D``. Substituting, every term keeps its sign except those coupling the drag/sway pair with the
vertical/torsion pair, so

    paper(P1, P4, H1..H4, A1..A4) = Scanlan(same)
    paper(P2, P3, P5, P6, H5, H6, A5, A6) = -Scanlan(same)

:func:`scanlan_to_paper` applies this (it is its own inverse). The quasi-static skew-wind derivatives of the
paper (eqs. 70-78) are in the paper's convention; :class:`QuasiStaticDerivatives` returns them in Scanlan's.

Derivative sources here: the Theodorsen flat plate (:func:`flat_plate_derivatives`), the quasi-static
skew-wind expressions of the theory core (:class:`QuasiStaticDerivatives`) and measured tables versus the
reduced velocity ``V_r = U / (f B) = 2 pi / K`` (:class:`TabulatedDerivatives`, :func:`load_derivative_csv`).
All are :class:`Derivatives`: call them with K (any shape) to get a mapping name -> array of K's shape.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import PchipInterpolator

from skewwind_ros import theory
from skewwind_ros.flutter.circulation import theodorsen

__all__ = [
    "NAMES",
    "PAPER_FLIPPED",
    "Derivatives",
    "FlatPlateDerivatives",
    "QuasiStaticDerivatives",
    "TabulatedDerivatives",
    "flat_plate_derivatives",
    "scanlan_to_paper",
    "stacked_derivatives",
    "force_power",
    "DAMPING_TYPE",
    "INTERPOLATIONS",
    "load_derivative_csv",
    "write_derivative_csv",
]

#: The 18 names, in a fixed order.
NAMES: tuple[str, ...] = tuple(f"{g}{i}" for g in "PHA" for i in range(1, 7))
#: Derivatives whose sign differs between Scanlan's and the paper's Ls convention (module docstring).
PAPER_FLIPPED: frozenset[str] = frozenset({"P2", "P3", "P5", "P6", "H5", "H6", "A5", "A6"})
#: Damping-type derivatives (force ~ K X omega-independent part): K X is what enters the forces; the others
#: (stiffness type) enter as K^2 X.
DAMPING_TYPE: frozenset[str] = frozenset(n for n in NAMES if n[1] in "125")
INTERPOLATIONS = ("pchip", "linear")


def force_power(name: str) -> int:
    """1 for the damping-type derivatives (the forces carry K X), 2 for the stiffness type (K^2 X)."""
    return 1 if name in DAMPING_TYPE else 2


def _check_K(K: ArrayLike, who: str) -> np.ndarray:
    Ka = np.asarray(K, dtype=float)
    bad = ~(Ka > 0) | ~np.isfinite(Ka)
    if np.any(bad):
        raise ValueError(
            f"{who}: reduced frequency K = B omega / U must be finite and > 0, got {Ka[bad].flat[0]!r}"
        )
    return Ka


def flat_plate_derivatives(K: ArrayLike, a: float = 0.0) -> dict[str, np.ndarray]:
    """Theodorsen flat-plate flutter derivatives in Scanlan's convention (module docstring).

    Closed forms, derived from Theodorsen's lift and moment (NACA Rep. 496) with ``k = K/2``, ``b = B/2``
    and the moment taken about the axis ``a`` half chords aft of mid chord (``a = 0``: the classical forms
    of Simiu & Scanlan 1996, sec. 6.2):

    * ``H1 = -2 pi F / K``
    * ``H2 = -pi/(2K) - 2 pi G / K^2 - pi (1/2 - a) F / K``
    * ``H3 = -pi a / 4 - 2 pi F / K^2 + pi (1/2 - a) G / K``
    * ``H4 = pi/2 + 2 pi G / K``  (+ the a-term, nil for a = 0: the heave added mass does not depend on a)
    * ``A1 = pi (a + 1/2) F / K``
    * ``A2 = -pi (1/2 - a) / (4K) + pi (a + 1/2) G / K^2 + pi (1/4 - a^2) F / (2K)``
    * ``A3 = pi (1/8 + a^2) / 8 + pi (a + 1/2) F / K^2 - pi (1/4 - a^2) G / (2K)``
    * ``A4 = -pi a / 4 - pi (a + 1/2) G / K``

    The ideal (inviscid, zero-thickness) plate has no drag and no mean lift, so all P1..P6 and the
    sway-coupling H5, H6, A5, A6 are exactly zero.

    Parameters
    ----------
    K : float or array_like
        Reduced frequency ``B omega / U`` > 0 [-].
    a : float
        Position of the reference (elastic) axis aft of mid chord in half chords, default 0.

    Returns
    -------
    dict
        ``'P1'..'P6', 'H1'..'H6', 'A1'..'A6'`` -> ndarray of K's shape.
    """
    Ka = _check_K(K, "flat_plate_derivatives")
    C = np.asarray(theodorsen(Ka / 2.0))
    F, G = C.real, C.imag
    pi = np.pi
    zero = np.zeros_like(Ka)
    out = {n: zero.copy() for n in NAMES}
    out["H1"] = -2.0 * pi * F / Ka
    out["H2"] = -pi / (2.0 * Ka) - 2.0 * pi * G / Ka**2 - pi * (0.5 - a) * F / Ka
    out["H3"] = -pi * a / 4.0 - 2.0 * pi * F / Ka**2 + pi * (0.5 - a) * G / Ka
    out["H4"] = pi / 2.0 + 2.0 * pi * G / Ka
    out["A1"] = pi * (a + 0.5) * F / Ka
    out["A2"] = (
        -pi * (0.5 - a) / (4.0 * Ka) + pi * (a + 0.5) * G / Ka**2 + pi * (0.25 - a * a) * F / (2.0 * Ka)
    )
    out["A3"] = pi * (0.125 + a * a) / 8.0 + pi * (a + 0.5) * F / Ka**2 - pi * (0.25 - a * a) * G / (2.0 * Ka)
    out["A4"] = -pi * a / 4.0 - pi * (a + 0.5) * G / Ka
    return out


def scanlan_to_paper(d: Mapping[str, ArrayLike]) -> dict[str, np.ndarray]:
    """Convert derivatives between Scanlan's and the paper's Ls convention (eqs. 65-69); an involution."""
    return {n: (-np.asarray(v) if n in PAPER_FLIPPED else np.asarray(v)) for n, v in d.items()}


def stacked_derivatives(derivs, K: ArrayLike) -> np.ndarray:
    """The 18 derivatives of ``derivs`` at K as one ``(..., 18)`` array in the order of :data:`NAMES`
    (Scanlan's convention); uses ``derivs.stacked`` when the source has it (no dict)."""
    fast = getattr(derivs, "stacked", None)
    if fast is not None:
        return fast(K)
    d = derivs(K)
    out = np.zeros((*np.shape(K), len(NAMES)))
    for i, n in enumerate(NAMES):
        v = d.get(n)
        if v is not None:
            out[..., i] = v
    return out


class Derivatives:
    """A source of Scanlan derivatives: ``d(K) -> {'P1': ..., ..., 'A6': ...}`` (Scanlan's convention).

    Attributes
    ----------
    frequency_dependent : bool
        False when ``K * X1`` (X = P1, P2, P5, H1, H2, H5, A1, A2, A5) and ``K^2 * X3`` (the rest) do not
        depend on K, i.e. the self-excited forces are frequency independent (quasi-static derivatives);
        solvers then skip the frequency iteration.
    name : str
        For reports and plots.
    """

    frequency_dependent: bool = True
    name: str = "derivatives"

    def __call__(self, K: ArrayLike) -> dict[str, np.ndarray]:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class FlatPlateDerivatives(Derivatives):
    """Theodorsen flat plate, :func:`flat_plate_derivatives` with reference axis ``a`` [half chords]."""

    a: float = 0.0
    name: str = "flat plate (Theodorsen)"

    def __call__(self, K: ArrayLike) -> dict[str, np.ndarray]:
        return flat_plate_derivatives(K, self.a)


@dataclass(frozen=True)
class QuasiStaticDerivatives(Derivatives):
    """Quasi-static skew-wind flutter derivatives of the theory core (skew-wind paper eqs. 70-78).

    Wraps ``skewwind_ros.theory.quasi_static_flutter_derivatives(C, dC_dbeta, dC_dtheta, beta, theta, K)``
    (paper convention) and converts to Scanlan's (:func:`scanlan_to_paper`). Because every quasi-static
    P1-type derivative goes as 1/K and every P3-type as 1/K^2, the resulting forces are frequency independent.

    Parameters
    ----------
    C, dC_dbeta, dC_dtheta : array_like, shape (6,)
        Force coefficients in Gw (C_Xu, C_Yv, C_Zw, C_rXu, C_rYv, C_rZw) and their derivatives [1/rad].
    beta, theta : float
        Mean yaw and inclination angle [rad].
    """

    C: tuple = ()
    dC_dbeta: tuple = ()
    dC_dtheta: tuple = ()
    beta: float = 0.0
    theta: float = 0.0
    name: str = "quasi-static skew wind (eqs. 70-78)"
    frequency_dependent: bool = False

    def __call__(self, K: ArrayLike) -> dict[str, np.ndarray]:
        fn = getattr(theory, "quasi_static_flutter_derivatives", None)
        if fn is None:
            raise RuntimeError(
                "QuasiStaticDerivatives needs skewwind_ros.theory.quasi_static_flutter_derivatives, "
                "which the theory package does not provide (yet)"
            )
        Ka = _check_K(K, "QuasiStaticDerivatives")
        d = fn(
            np.asarray(self.C, float),
            np.asarray(self.dC_dbeta, float),
            np.asarray(self.dC_dtheta, float),
            self.beta,
            self.theta,
            Ka,
        )
        return {
            n: np.broadcast_to(np.asarray(v, float), Ka.shape).copy() for n, v in scanlan_to_paper(d).items()
        }


@dataclass(frozen=True)
class TabulatedDerivatives(Derivatives):
    """Measured derivatives versus reduced velocity ``V_r = U/(f B) = 2 pi / K``.

    Between the table points the quantities that enter the forces are interpolated, ``K X`` for the
    damping-type derivatives (P1, P2, P5, H1, H2, H5, A1, A2, A5) and ``K^2 X`` for the stiffness type (eqs.
    68-69: ``1/2 rho U K B X omega-free`` and ``1/2 rho U^2 K^2 X``), by a shape-preserving monotone cubic
    (PCHIP, Fritsch & Carlson 1980) in V_r: they are smooth and bounded in V_r (constant in the quasi-steady
    limit), whereas X itself grows like V_r or V_r^2. On a flat-plate table at V_r = 1, 2, 4, ..., 20 the
    section U_cr is then within 0.01 % of the analytic derivatives' (linear interpolation of X: -1 %).

    Parameters
    ----------
    V_r : array_like, shape (n,)
        Strictly increasing reduced velocities of the table [-].
    values : mapping name -> array_like (n,)
        Any subset of the 18 names; missing ones are zero. No NaN allowed (use :func:`load_derivative_csv`
        with ``on_nan='interpolate'`` to fill interior gaps explicitly).
    outside : {"raise", "hold", "quasi-steady"}
        Behaviour for V_r outside ``[V_r[0], V_r[-1]]``:
        "raise" (default): ValueError naming the V_r and the range;
        "hold": constant end values of the table (a common, conservative-at-low-speed choice);
        "quasi-steady": beyond the LAST point, keep ``K X1`` and ``K^2 X3`` constant (the derivatives scale as
        1/K and 1/K^2, the quasi-steady asymptote); below the first point hold the first values.
    source : str
        Where the numbers come from (shown in reports).
    interpolation : {"pchip", "linear"}
        "pchip" (default): PCHIP of ``K X`` / ``K^2 X`` in V_r (above); "linear": X linear in V_r (the
        behaviour before issue 16, kept to reproduce earlier results).
    """

    V_r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: Mapping[str, np.ndarray] = field(default_factory=dict)
    outside: str = "raise"
    source: str = ""
    name: str = "tabulated"
    interpolation: str = "pchip"

    def __post_init__(self):
        Vr = np.asarray(self.V_r, dtype=float)
        if Vr.ndim != 1 or Vr.size < 2:
            raise ValueError(
                f"TabulatedDerivatives: V_r needs >= 2 points in a 1-D array, got shape {Vr.shape}"
            )
        if np.any(~np.isfinite(Vr)) or np.any(np.diff(Vr) <= 0) or Vr[0] <= 0:
            raise ValueError(
                f"TabulatedDerivatives: V_r must be finite, > 0 and strictly increasing, got {Vr.tolist()}"
            )
        vals = {}
        for n, v in self.values.items():
            if n not in NAMES:
                raise ValueError(
                    f"TabulatedDerivatives: unknown derivative name {n!r}; expected one of {NAMES}"
                )
            arr = np.asarray(v, dtype=float)
            if arr.shape != Vr.shape:
                raise ValueError(f"TabulatedDerivatives: {n} has shape {arr.shape}, V_r has {Vr.shape}")
            if np.any(~np.isfinite(arr)):
                i = int(np.flatnonzero(~np.isfinite(arr))[0])
                raise ValueError(f"TabulatedDerivatives: {n} is NaN/inf at V_r={Vr[i]!r} (row {i})")
            vals[n] = arr
        if self.outside not in ("raise", "hold", "quasi-steady"):
            raise ValueError(
                "TabulatedDerivatives: outside must be 'raise', 'hold' or 'quasi-steady', "
                f"got {self.outside!r}"
            )
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"TabulatedDerivatives: interpolation must be one of {INTERPOLATIONS}, "
                             f"got {self.interpolation!r}")
        object.__setattr__(self, "V_r", Vr)
        object.__setattr__(self, "values", vals)
        names = tuple(n for n in NAMES if n in vals)  # the order of NAMES (all 18: no scatter in stacked)
        p = np.array([force_power(n) for n in names], float)
        object.__setattr__(self, "_names", names)
        object.__setattr__(self, "_power", p)
        object.__setattr__(self, "_cols", np.array([NAMES.index(n) for n in names], int))
        object.__setattr__(self, "_ends", np.array([vals[n][-1] for n in names]))
        if names and self.interpolation == "pchip":
            Y = np.stack([vals[n] for n in names], axis=-1) * (2.0 * np.pi / Vr[:, None]) ** p
            # the PCHIP's local power-basis coefficients (4, n - 1, n_names), evaluated in :meth:`stacked`
            # exactly as scipy's PPoly does (the same sum, bit for bit) without its per-call overhead
            pc = PchipInterpolator(Vr, Y, axis=0, extrapolate=False)
            object.__setattr__(self, "_pchip", pc)
            object.__setattr__(self, "_coef", np.ascontiguousarray(pc.c))
        object.__setattr__(self, "_all18", names == NAMES)

    @property
    def K_range(self) -> tuple[float, float]:
        """(K_min, K_max) covered by the table."""
        return 2.0 * np.pi / self.V_r[-1], 2.0 * np.pi / self.V_r[0]

    def __call__(self, K: ArrayLike) -> dict[str, np.ndarray]:
        X = self.stacked(K)
        return {n: X[..., i] for i, n in enumerate(NAMES)}

    def stacked(self, K: ArrayLike) -> np.ndarray:
        """All 18 derivatives at K as one ``(..., 18)`` array (order :data:`NAMES`; missing ones zero)."""
        Ka = np.asarray(K, dtype=float)
        if not ((Ka > 0) & (Ka < np.inf)).all():
            _check_K(Ka, "TabulatedDerivatives")  # raises, naming the value
        Vr = 2.0 * np.pi / Ka
        xv = self.V_r
        lo, hi = xv[0], xv[-1]
        if self.outside == "raise":
            outside = (Vr < lo * (1 - 1e-12)) | (Vr > hi * (1 + 1e-12))
            if outside.any():
                v = Vr[outside].flat[0]
                raise ValueError(
                    f"TabulatedDerivatives ({self.source or self.name}): reduced velocity V_r={v:.4g} "
                    f"(K={2 * np.pi / v:.4g}) is outside the table range [{lo:.4g}, {hi:.4g}]; "
                    "choose outside='hold' or 'quasi-steady' to extrapolate explicitly"
                )
        if not self._names:
            return np.zeros((*Ka.shape, len(NAMES)))
        Vc = np.minimum(np.maximum(Vr, lo), hi)
        if self.interpolation == "pchip":
            # scipy's PPoly sum c3 + c2 s + c1 s^2 + c0 s^3 on the interval x_i <= V < x_(i+1) (the last one
            # closed), one gather for all points and names
            i = np.minimum(np.searchsorted(xv, Vc, side="right") - 1, xv.size - 2)
            c = self._coef[:, i]  # (4, ..., n_names)
            s = (Vc - xv[i])[..., None]
            s2 = s * s
            Y = c[3] + c[2] * s + c[1] * s2 + c[0] * (s2 * s)
            X = Y / (2.0 * np.pi / Vc[..., None]) ** self._power  # (..., n_names)
        else:
            X = np.stack([np.interp(Vc, self.V_r, self.values[n]) for n in self._names], axis=-1)
        if self.outside == "quasi-steady":
            # K X1 (or K^2 X3) constant beyond the last point: X(K) = X_end (V_r / V_r,end)^p
            beyond = Vr > hi
            if beyond.any():
                X = np.where(beyond[..., None],
                             self._ends * (np.maximum(Vr, hi)[..., None] / hi) ** self._power, X)
        if self._all18:
            return X
        out = np.zeros((*Ka.shape, len(NAMES)))
        out[..., self._cols] = X
        return out


def load_derivative_csv(
    path: str | Path, outside: str = "raise", on_nan: str = "raise", interpolation: str = "pchip"
) -> TabulatedDerivatives:
    """Load a measured-derivative table.

    Format: UTF-8 CSV, ``#`` comment lines (the first ``# source:`` line is kept as the source), a header row
    with ``V_r`` (reduced velocity U/(f B)) and any of the 18 names (``H1``, ``A2``... or ``H1*``), one row
    per V_r, sorted or not. Values in Scanlan's convention unless a ``# convention: paper`` line says they
    are in the paper's Ls convention (then converted).

    Parameters
    ----------
    path : str or Path
    outside, interpolation : str
        See :class:`TabulatedDerivatives`.
    on_nan : {"raise", "interpolate"}
        Empty or NaN cells: "raise" names file, column and row; "interpolate" fills INTERIOR gaps linearly
        from the neighbours in V_r (a gap at either end of a column still raises: that would be
        extrapolation).

    Raises
    ------
    ValueError
        Naming the file, the column and the row (1-based data line) of the first problem.
    """
    path = Path(path)
    if on_nan not in ("raise", "interpolate"):
        raise ValueError(f"load_derivative_csv: on_nan must be 'raise' or 'interpolate', got {on_nan!r}")
    source, convention, rows = _read_csv(path)
    header, data, line_of = _parse_rows(path, rows, convention)
    iv = header.index("V_r")
    Vr = data[:, iv]
    if np.any(~np.isfinite(Vr)):
        r = int(np.flatnonzero(~np.isfinite(Vr))[0])
        raise ValueError(f"{path}: line {line_of[r]}: V_r is missing or NaN")
    order = np.argsort(Vr, kind="stable")
    data, Vr = data[order], Vr[order]
    lines = [line_of[i] for i in order]
    if np.any(np.diff(Vr) <= 0):
        i = int(np.flatnonzero(np.diff(Vr) <= 0)[0])
        raise ValueError(f"{path}: duplicate V_r={float(Vr[i]):g} (lines {lines[i]} and {lines[i + 1]})")
    values = {h: _column(path, h, data[:, j].copy(), Vr, lines, on_nan)
              for j, h in enumerate(header) if j != iv}
    if convention == "paper":
        values = scanlan_to_paper(values)
    return TabulatedDerivatives(
        V_r=Vr, values=values, outside=outside, source=source or str(path), name=path.stem,
        interpolation=interpolation,
    )


def _read_csv(path: Path) -> tuple[str, str, list[list]]:
    """``# source:``, ``# convention:`` and the non-comment rows ``[line number, cells...]`` of a table."""
    source, convention = "", "scanlan"
    rows: list[list] = []
    with path.open(newline="", encoding="utf-8") as fh:
        for line_no, line in enumerate(fh, start=1):
            s = line.strip()
            if not s:
                continue
            if s.startswith("#"):
                body = s.lstrip("#").strip()
                if body.lower().startswith("source:") and not source:
                    source = body.split(":", 1)[1].strip()
                if body.lower().startswith("convention:"):
                    words = body.split(":", 1)[1].split()
                    convention = words[0].lower() if words else ""
                continue
            rows.append([line_no, *next(csv.reader([s]))])
    return source, convention, rows


def _parse_rows(path: Path, rows: list[list], convention: str) -> tuple[list[str], np.ndarray, list[int]]:
    """Header names, the (n_rows, n_columns) values (NaN where empty) and the file line of each row."""
    if len(rows) < 3:
        raise ValueError(
            f"{path}: needs a header and at least 2 data rows, found {max(len(rows) - 1, 0)} data rows"
        )
    header = [h.strip().rstrip("*") for h in rows[0][1:]]
    if "V_r" not in header:
        raise ValueError(f"{path}: header {header} has no 'V_r' column")
    for h in header:
        if h != "V_r" and h not in NAMES:
            raise ValueError(f"{path}: unknown column {h!r}; expected V_r and any of {', '.join(NAMES)}")
    if convention not in ("scanlan", "paper"):
        raise ValueError(f"{path}: '# convention:' must be 'scanlan' or 'paper', got {convention!r}")
    data = np.full((len(rows) - 1, len(header)), np.nan)
    line_of = []
    for r, row in enumerate(rows[1:]):
        line_of.append(row[0])
        cells = row[1:]
        if len(cells) != len(header):
            raise ValueError(f"{path}: line {row[0]} has {len(cells)} cells, the header has {len(header)}")
        for j, cell in enumerate(cells):
            cell = cell.strip()
            if cell == "" or cell.lower() == "nan":
                continue
            try:
                data[r, j] = float(cell)
            except ValueError:
                raise ValueError(
                    f"{path}: line {row[0]}, column {header[j]!r}: {cell!r} is not a number"
                ) from None
    return header, data, line_of


def _column(path: Path, h: str, col: np.ndarray, Vr: np.ndarray, lines: list[int], on_nan: str) -> np.ndarray:
    """Column ``h`` (sorted by V_r) with its empty cells raised on or interpolated (``on_nan``)."""
    nan = ~np.isfinite(col)
    if np.any(nan):
        first = int(np.flatnonzero(nan)[0])
        if on_nan == "raise" or nan[0] or nan[-1]:
            where = "at an end of the table" if (nan[0] or nan[-1]) and on_nan == "interpolate" else ""
            raise ValueError(
                f"{path}: column {h!r} is empty/NaN at line {lines[first]} (V_r={float(Vr[first]):g}) "
                f"{where}".rstrip()
            )
        col[nan] = np.interp(Vr[nan], Vr[~nan], col[~nan])
    return col


def write_derivative_csv(
    path: str | Path,
    V_r: ArrayLike,
    derivs: Callable[[np.ndarray], Mapping[str, np.ndarray]],
    source: str,
    names: tuple[str, ...] = ("H1", "H2", "H3", "H4", "A1", "A2", "A3", "A4"),
    fmt: str = "{:.6f}",
) -> Path:
    """Write a derivative table in the format :func:`load_derivative_csv` reads (Scanlan's convention)."""
    path = Path(path)
    Vr = np.asarray(V_r, dtype=float)
    d = derivs(2.0 * np.pi / Vr)
    with path.open("w", encoding="utf-8", newline="") as fh:
        fh.write(f"# source: {source}\n# convention: scanlan (K = B omega / U, h down, alpha nose-up)\n")
        fh.write(",".join(("V_r", *names)) + "\n")
        for i, v in enumerate(Vr):
            fh.write(",".join([fmt.format(v), *(fmt.format(float(d[n][i])) for n in names)]) + "\n")
    return path
