"""One way to build the estimator from a modal model and (optionally) the twin's mean-wind aerodynamics.

Used by ``skewwind estimate`` and the ``state_estimator`` node, so both run the same model.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from skewwind_ros.estimation.kalman import fit_load_scale
from skewwind_ros.estimation.loads import (
    LoadModel,
    buffeting_load_model,
    flat_load_model,
    unknown_input_load_model,
)
from skewwind_ros.estimation.model import EstimatorModel

__all__ = ["VARIANTS", "base_load_model", "model_factory", "initial_flat_level", "fitted_scale"]

#: ``buffeting``: the physics load model (or ``flat`` + fitted level without wind); ``unknown-input``: the
#: augmented filter with (leaky) random-walk loads.
VARIANTS = ("buffeting", "unknown-input")


def base_load_model(parts: Mapping, storm=None) -> LoadModel:
    """The buffeting load model at the storm's mean wind, or the flat one (level 1) without a storm."""
    if storm is None or parts.get("P_el") is None:
        return flat_load_model(parts["modal"])
    return buffeting_load_model(parts["modal"], parts["P_el"], parts["points"], storm)


def model_factory(parts: Mapping, load: LoadModel, sensors: Sequence, dt: float,
                  noise_std: Mapping[str, float],
                  variant: str = "buffeting", tau_s: float = np.inf,
                  displacement_frame: str = "Gs") -> Callable[[float], EstimatorModel]:
    """``make(scale) -> EstimatorModel`` with the load intensity times ``scale`` (``variant`` applied)."""
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {VARIANTS}, got {variant!r}")
    base = load if variant == "buffeting" else unknown_input_load_model(load, parts["modal"], tau_s)

    def make(scale: float = 1.0) -> EstimatorModel:
        return EstimatorModel(parts["modal"], float(dt), base.scaled(scale), list(sensors), dict(noise_std),
                              parts.get("K_ae"), parts.get("C_ae"), displacement_frame)

    return make


def initial_flat_level(make: Callable[[float], EstimatorModel], y: np.ndarray, keep: Sequence[int]) -> float:
    """A first guess of the load level from the data: the median over accelerometer channels of measured
    variance / model variance at level 1 (the response variance is linear in the level)."""
    m = make(1.0)
    try:
        P = m.prior_covariance()
    except ValueError:  # random-walk loads: no stationary response to compare with
        return 1.0
    idx = np.asarray(keep, int)
    var_m = np.einsum("ij,jk,ik->i", m.H[idx], P, m.H[idx])
    var_y = np.nanvar(y, axis=0) - m.R[idx]
    acc = np.array([m.channels[i].kind == "accelerometer" for i in idx]) & (var_m > 0) & (var_y > 0)
    if not acc.any():
        return 1.0
    return float(np.median(var_y[acc] / var_m[acc]))


def fitted_scale(make: Callable[[float], EstimatorModel], y: np.ndarray, keep: Sequence[int]) -> float:
    """Load level of maximum likelihood within a decade either side of :func:`initial_flat_level`."""
    s0 = initial_flat_level(make, y, keep)
    lg = np.log10(s0)
    return fit_load_scale(make, y, keep, decades=(lg - 1.0, lg + 1.0), n_grid=5, refine=2)
