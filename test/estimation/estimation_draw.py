"""Helper of the estimation tests: states and measurements drawn from an estimator model itself (its own
truth), and the small two-sensor model of the streaming tests. Imported by name (``from estimation_draw
import draw_from_model``); a uniquely named module, not a
conftest, so that other folders' conftest modules cannot shadow it."""

from __future__ import annotations

import numpy as np


def draw_from_model(model, n_t: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(X, y): ``n_t`` states ``x_{k+1} = Phi x_k + w_k``, w ~ N(0, Qd) from x = 0, and the measurements
    ``y_k = H x_k + v_k``, v ~ N(0, R), of ``model`` (an EstimatorModel: its ``discrete`` (Phi, Qd), H, R)
    in its units; the process noise drawn first, then the measurement noise, from ``rng``."""
    Phi, Qd = model.discrete
    n = Phi.shape[0]
    L = np.linalg.cholesky(Qd + 1e-30 * np.eye(n))
    x, X = np.zeros(n), np.empty((n_t, n))
    for k, w in enumerate(rng.standard_normal((n_t, n)) @ L.T):
        x = Phi @ x + w
        X[k] = x
    y = X @ model.H.T + rng.standard_normal((n_t, len(model.channels))) * np.sqrt(model.R)
    return X, y


def small_streaming_model():
    """The streaming tests' model: section_3dof, one accelerometer and one GNSS receiver, dt = 0.05 s, a flat
    load model (level 1e4)."""
    # lazy: the model's imports only for the tests that use it
    from skewwind_ros.estimation import EstimatorModel, flat_load_model, make_sensor
    from skewwind_ros.structure import load_bridge, modal_model

    modal = modal_model(load_bridge("section_3dof"))
    br = modal.bridge
    sens = [make_sensor(br, "a0", "accelerometer", 0.3 * br.length, (0.0, 3.0, 0.0)),
            make_sensor(br, "g0", "gnss", 0.7 * br.length)]
    return EstimatorModel(modal, 0.05, flat_load_model(modal, 1e4), sens,
                          {"accelerometer": 0.01, "gnss": 0.002})
