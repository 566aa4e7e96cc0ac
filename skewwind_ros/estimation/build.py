"""One way to build the estimator from a modal model and (optionally) the twin's mean-wind aerodynamics.

Used by ``skewwind estimate`` and the ``state_estimator`` node, so both run the same model.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
import time

import numpy as np

from skewwind_ros.estimation.kalman import SteadyStateFilter, fit_load_scale
from skewwind_ros.estimation.loads import (
    LoadModel,
    buffeting_load_model,
    flat_load_model,
    unknown_input_load_model,
)
from skewwind_ros.estimation.model import EstimatorModel, twin_parts

__all__ = ["VARIANTS", "base_load_model", "model_factory", "initial_flat_level", "fitted_scale",
           "PreparedFilter", "prepare_filter"]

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


@dataclass
class PreparedFilter:
    """Everything the ``state_estimator`` node swaps in at once for one mean-wind state.

    ``model`` and its solved filter ``kf`` (the model's stationary covariance cached on it), the mean wind
    ``(U [m/s], direction_from [deg])``, the output rows and steady-state standard deviations of the virtual
    sensors (``rows_v (6 n_v, n)``: acceleration x3 then displacement x3 per sensor, Gs) and of the girder
    nodes (``rows_n (6 N, n)``, displacement and rotation, Gs), and the wall time it took [s].
    """

    model: EstimatorModel
    kf: SteadyStateFilter
    wind: tuple
    rows_v: np.ndarray
    std_v: np.ndarray
    rows_n: np.ndarray
    std_n: np.ndarray
    seconds: float


def prepare_filter(cfg, layout, sensors: Sequence, virtual: Sequence, noise_std: Mapping[str, float],
                   make_stage: Callable, storm_of: Callable,
                   progress: Callable[[str], None] | None = None) -> PreparedFilter:
    """Build the model at the mean wind of the twin config ``cfg`` and solve its filter (seconds to a
    minute on the default bridge: the Riccati solution); what the node runs in its solver process.

    ``make_stage(cfg, layout)`` is the twin's structure stage and ``storm_of(cfg, layout)`` its storm
    (passed in: this package does not import the twin); ``progress(stage)`` is told each stage.
    """
    say = progress or (lambda _s: None)
    t0 = time.perf_counter()
    say("structure and aeroelastic terms")
    parts = twin_parts(make_stage(cfg, layout))
    say("buffeting load model")
    make = model_factory(parts, base_load_model(parts, storm_of(cfg, layout)), sensors, cfg.dt, noise_std)
    model = make(1.0)
    say("discretisation")
    _ = model.discrete
    say(f"Riccati equation ({model.n} states, {len(model.channels)} channels)")
    kf = SteadyStateFilter(model)
    say("stationary covariance")
    try:
        model.prior_covariance()  # cached on the model: the node's state bound, without a solve there
    except ValueError:
        pass
    acc = model.rows(virtual, "acceleration", "Gs").reshape(-1, 3, model.n)
    dis = model.rows(virtual, "displacement", "Gs").reshape(-1, 3, model.n)
    rows_v = np.concatenate([acc, dis], axis=1).reshape(-1, model.n)
    rows_n = model.node_rows("displacement")
    wind = (float(cfg.wind.get("U", 0.0)), float(cfg.wind.get("direction_from_deg", 0.0)))
    return PreparedFilter(model, kf, wind, rows_v, kf.std(rows_v).reshape(-1, 6), rows_n,
                          kf.std(rows_n).reshape(-1, 6), time.perf_counter() - t0)
