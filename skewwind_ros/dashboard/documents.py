"""The documents and tables the dashboard shows beside the twin's streams, parsed and checked (no ROS, no
state): the measured-margin trend document of the flutter monitor, the state estimator's sensor table and the
flutter polar read at a wind direction.
Units: speeds [m/s], accelerations [m/s^2], displacements [m] (docs/topics.md)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import json
import math
from typing import Any

import numpy as np

from skewwind_ros.contract import ESTIMATED_SENSORS_TOPIC, FLUTTER_TREND_TOPIC
from skewwind_ros.wind.directions import meteo_from_beta_G

__all__ = ["parse_trend", "estimated_items", "polar_at", "direction_from_deg_of_beta_G", "MAX_TREND_WINDOWS",
           "TREND_CURVE_POINTS"]

#: Most OMA windows accepted in one measured-trend document.
MAX_TREND_WINDOWS = 10000
#: Points of the fit curve the snapshot gives for the trend chart.
TREND_CURVE_POINTS = 101


def parse_trend(text: str | bytes) -> dict[str, Any]:
    """The measured-margin trend document (``/skewwind/flutter/measured_trend``, JSON; docs/topics.md) as
    the dashboard keeps it: ``U_mps`` [m/s], ``y``, ``y_std``, the fit (``coef`` in increasing powers of
    ``variable``, ``U`` or ``U2``) sampled into ``fit_U_mps``/``fit_y`` for the chart, ``U_cr_mps``,
    ``U_lo_mps``, ``U_hi_mps`` (None: unknown / unbounded), ``U_cr_predicted_mps``, ``method`` (the named
    regression, flutter/measured_methods.py; '' when the document has none). ValueError naming the
    problem for NaN anywhere, unequal or overlong lists, a malformed fit.
    """
    if isinstance(text, bytes):
        text = text.decode("utf-8")

    def no_constant(c: str):
        raise ValueError(f"{FLUTTER_TREND_TOPIC}: {c} is not allowed (null marks unknown)")

    try:
        doc = json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{FLUTTER_TREND_TOPIC} is not JSON: {exc}") from exc
    if not isinstance(doc, dict):
        raise ValueError(f"{FLUTTER_TREND_TOPIC} must be a JSON object")

    def nums(key: str) -> list[float]:
        v = doc.get(key, [])
        if not isinstance(v, list) or len(v) > MAX_TREND_WINDOWS:
            raise ValueError(f"{FLUTTER_TREND_TOPIC} {key} must be a list of at most {MAX_TREND_WINDOWS}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise ValueError(f"{FLUTTER_TREND_TOPIC} {key}[{i}] = {x!r} is not a finite number")
        return [float(x) for x in v]

    def opt(key: str, positive: bool = True) -> float | None:
        x = doc.get(key)
        if x is None:
            return None
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) \
                or (positive and x <= 0):
            raise ValueError(f"{FLUTTER_TREND_TOPIC} {key} = {x!r} is not a "
                             f"{'positive ' if positive else ''}finite number or null")
        return float(x)

    U, y, y_std, coef = nums("U_mps"), nums("y"), nums("y_std"), nums("coef")
    if not len(U) == len(y) == len(y_std):
        raise ValueError(f"{FLUTTER_TREND_TOPIC} U_mps, y, y_std have lengths {len(U)}, {len(y)}, "
                         f"{len(y_std)} (must be equal)")
    if any(s < 0 for s in y_std):
        raise ValueError(f"{FLUTTER_TREND_TOPIC} y_std has a negative value")
    variable = doc.get("variable", "U")
    if variable not in ("U", "U2") or len(coef) > 4:
        raise ValueError(f"{FLUTTER_TREND_TOPIC} fit: variable {variable!r} (U or U2) with at most 4 "
                         f"coefficients, got {len(coef)}")
    out = {"usable": bool(doc.get("usable", False)), "reason": str(doc.get("reason", ""))[:300],
           "indicator": str(doc.get("indicator", ""))[:64], "variable": variable,
           "method": str(doc.get("method", ""))[:64],
           "U_mps": U, "y": y, "y_std": y_std, "coef": coef,
           **{k: opt(k) for k in ("U_cr_mps", "U_lo_mps", "U_hi_mps", "U_data_max_mps",
                                  "U_cr_predicted_mps")},
           "direction_from_deg": opt("direction_from_deg", positive=False),
           "level": opt("level"), "windows": len(U)}
    ends = [x for x in (max(U, default=None), out["U_cr_mps"], out["U_hi_mps"], out["U_cr_predicted_mps"])
            if x is not None]
    out["fit_U_mps"], out["fit_y"] = [], []
    if coef and ends:
        u = np.linspace(0.0, 1.1 * max(ends), TREND_CURVE_POINTS)
        x = u if variable == "U" else u * u
        out["fit_U_mps"] = u.tolist()
        out["fit_y"] = np.polynomial.polynomial.polyval(x, coef).tolist()
    return out


def estimated_items(a: np.ndarray, order: Sequence[str], by_id: Mapping[str, Mapping]) -> list:
    """``/skewwind/estimated/sensors`` rows ``(T, N, 12)`` as ``[(kind, id, rows (T, 6) list)]``: per item the
    estimate and its std, an accelerometer's in its own axes (``a_S = T_GsS^T a_Gs``; std
    ``sqrt((T_GsS^T)^2 s_Gs^2)``), a GNSS sensor's displacement in ``bridge``; items of no known kind are
    skipped. ValueError for a wrong shape, a non-finite value or a negative std."""
    if a.ndim != 3 or a.shape[1] != len(order) or a.shape[2] != 12:
        raise ValueError(f"{ESTIMATED_SENSORS_TOPIC} has shape {a.shape}; expected (rows, {len(order)} "
                         f"estimated sensors {list(order)[:8]}, 12 fields)")
    if not np.isfinite(a).all():
        raise ValueError(f"{ESTIMATED_SENSORS_TOPIC} has a non-finite value")
    if (a[..., 6:] < 0).any():
        raise ValueError(f"{ESTIMATED_SENSORS_TOPIC} has a negative standard deviation")
    out = []
    for k, sid in enumerate(order):
        info = by_id.get(sid, {})
        kind = info.get("kind")
        if kind == "accelerometer":
            T = info.get("T_GsS")
            est, sd = a[:, k, 0:3], a[:, k, 6:9]
            if T is not None:
                est, sd = est @ T, np.sqrt(sd ** 2 @ T ** 2)
        elif kind == "gnss":
            est, sd = a[:, k, 3:6], a[:, k, 9:12]
        else:
            continue
        out.append((kind, sid, np.concatenate([est, sd], axis=1).tolist()))
    return out


def polar_at(directions_deg: np.ndarray, U_cr: np.ndarray, direction_deg: float) -> float:
    """U_cr [m/s] at ``direction_deg``: periodic linear interpolation between the two nearest polar points.

    +inf stays +inf when either neighbour is +inf (no finite flutter speed to interpolate toward).
    """
    d = np.mod(np.asarray(directions_deg, float), 360.0)
    u = np.asarray(U_cr, float)
    order = np.argsort(d)
    d, u = d[order], u[order]
    x = direction_deg % 360.0
    if d.size == 1:
        return float(u[0])
    k = int(np.searchsorted(d, x))
    lo, hi = (k - 1) % d.size, k % d.size
    d_lo, d_hi = d[lo], d[hi]
    span = (d_hi - d_lo) % 360.0
    if span == 0.0:
        return float(u[lo])
    f = ((x - d_lo) % 360.0) / span
    if not (math.isfinite(u[lo]) and math.isfinite(u[hi])):
        return math.inf
    return float(u[lo] + f * (u[hi] - u[lo]))


def direction_from_deg_of_beta_G(beta_G: np.ndarray | float, gs_azimuth_deg: float) -> np.ndarray:
    """Direction FROM [deg, in [0, 360)] of the global mean yaw angle ``beta_G`` [rad] (paper eq. 10).

    ``direction_from_deg = gs_azimuth_deg + 90 - degrees(beta_G)`` (module docstring derives it;
    :func:`skewwind_ros.wind.directions.meteo_from_beta_G` computes it).
    """
    return np.degrees(meteo_from_beta_G(beta_G, math.radians(gs_azimuth_deg)))
