"""The named regressions of the measured flutter margin (``method=`` of
:func:`~skewwind_ros.flutter.measured.measured_margin`): one home for the bench's (``skewwind bench flutter
--measured-twin``), the twin's (``twin.flutter.measured_method``) and the CLI's (``skewwind flutter measured
--method``) choice.

The extrapolant is local and model-dependent, and the interval holds the scatter, not the bias of the
polynomial (docs/flutter.md "Which regression"): on the Theodorsen flat plate (section_2dof, p-k roots) the
critical mode's damping rises up to 60 % of U_cr and ZW's margin F is convex in U (a line in U^2 misses by
-7 %, a quadratic in U hits within 0.7 %); on the twin's quasi-steady model F peaks near 10 % of U_cr and then
falls almost linearly (a line in U above a third of the highest speed). ZW's quadratic in the dynamic pressure
is no law for a bridge (at constant air density the damping grows with U, the stiffness with U^2). Each
method says where it was validated: the coverage of the solver's U_cr by its 95 % interval over seeds, a
refusal counted as a miss (BENCHMARKS.md ``## flutter``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["AUTO_METHOD", "MarginMethod", "MARGIN_METHODS", "margin_method", "regression", "resolve_method"]


@dataclass(frozen=True)
class MarginMethod:
    """A named regression (:data:`MARGIN_METHODS`): the ``measured_margin`` keywords and where it was
    validated (coverage of the solver's U_cr by the 95 % interval, a refusal counted as a miss)."""

    indicator: str
    degree: int
    variable: str = "U"
    weights: str = "stated"
    U_min_rel: float = 0.0
    validated: str = ""

    @property
    def n_modes(self) -> int:
        """Modes the indicator needs: the coupled pair for ``zw``, one otherwise."""
        return 2 if self.indicator == "zw" else 1

    def keywords(self) -> dict[str, Any]:
        return {"indicator": self.indicator, "degree": self.degree, "variable": self.variable,
                "weights": self.weights, "U_min_rel": self.U_min_rel}


#: The named regressions (module docstring): name -> method, with where it was validated.
MARGIN_METHODS: dict[str, MarginMethod] = {
    "zw_line_u": MarginMethod("zw", 1, U_min_rel=1.0 / 3.0, weights="pooled", validated=(
        "the twin's quasi-steady aerodynamics (section_2dof structure, bjornafjorden_box coefficients, 3D): "
        "twin bags, pre-registered, fresh seeds 100-139: coverage 1.00 (40/40), half-width 16.1 %; the "
        "Theodorsen flat plate: 3 of 20 usable")),
    "zw_quadratic": MarginMethod("zw", 2, validated=(
        "the Theodorsen flat plate (section_2dof, p-k roots): coverage 0.95, half-width 14.1 %; the twin's "
        "quasi-steady bags: coverage 0.35 (not met)")),
    "damping_line_u": MarginMethod("damping", 1, validated=(
        "one mode's damping (single-mode flutter): no coverage check (the flat plate's critical damping "
        "rises: refused)")),
}


def margin_method(name: str, n_modes: int | None = None) -> MarginMethod:
    """The method ``name`` of :data:`MARGIN_METHODS`; ValueError naming the choices for an unknown one, or
    naming the modes it needs when ``n_modes`` (the critical modes given) does not fit."""
    m = MARGIN_METHODS.get(name) if isinstance(name, str) else None
    if m is None:
        raise ValueError(f"measured margin: method must be one of {list(MARGIN_METHODS)}, got {name!r}")
    if n_modes is not None and n_modes != m.n_modes:
        fit = [k for k, v in MARGIN_METHODS.items() if v.n_modes == n_modes]
        raise ValueError(f"measured margin: method {name!r} ({m.indicator}) needs {m.n_modes} critical "
                         f"mode(s), {n_modes} given (methods for {n_modes}: {fit})")
    return m


#: the twin's default (``twin.flutter.measured_method``): by the number of critical modes
AUTO_METHOD = "auto"


def resolve_method(name: str, n_modes: int) -> str:
    """``name``, or for :data:`AUTO_METHOD` the method for ``n_modes`` critical modes: ``zw_line_u`` for a
    pair (validated on the twin's quasi-steady aerodynamics, docs/flutter.md "Which method where"),
    ``damping_line_u`` for one mode (the library's line; not validated on twin bags)."""
    if name != AUTO_METHOD:
        return name
    return "zw_line_u" if n_modes == 2 else "damping_line_u"


def regression(method: str | None, n_modes: int, **own: Any) -> tuple[str, dict[str, Any]]:
    """(method name or ``""``, the keywords ``indicator, variable, degree, weights, U_min_rel``) for
    :func:`~skewwind_ros.flutter.measured.measured_margin`.

    ``own``: the caller's keywords (None = not given). A ``method`` excludes them (ValueError naming them);
    without either the library default is the named ``zw_quadratic`` for a pair, ``damping_line_u`` for one
    mode; with some of them the others take the library defaults (``zw`` for a pair, else ``damping``;
    degree 2 for ``zw``, else 1; ``U``; ``stated``; 0) and the method is ``""``. ValueError for a
    ``U_min_rel`` outside [0, 1).
    """
    given = sorted(k for k, v in own.items() if v is not None)
    if method is not None and given:
        raise ValueError(f"measured margin: method {method!r} sets {given} itself: give one or the other")
    if method is None and not given:
        method = "zw_quadratic" if n_modes == 2 else "damping_line_u"
    if method is not None:
        return method, margin_method(method, n_modes).keywords()
    kw = dict(own)
    if kw.get("indicator") is None:
        kw["indicator"] = "zw" if n_modes == 2 else "damping"
    for key, default in (("degree", 2 if kw["indicator"] == "zw" else 1), ("variable", "U"),
                         ("weights", "stated"), ("U_min_rel", 0.0)):
        if kw.get(key) is None:
            kw[key] = default
    if not 0.0 <= kw["U_min_rel"] < 1.0:
        raise ValueError(f"measured margin: U_min_rel must be in [0, 1), got {kw['U_min_rel']!r}")
    return "", kw
