"""The streaming estimator's fault handling (ROS-free): the innovation test that fires on a wrong sign and
clears by itself, a dead channel degrading to the others and coming back, and no NaN or unbounded estimate."""

from __future__ import annotations

from estimation_draw import draw_from_model
import numpy as np
import pytest

from skewwind_ros.estimation import (
    EstimatorModel,
    SteadyStateFilter,
    flat_load_model,
    unknown_input_load_model,
)
from skewwind_ros.estimation.model import make_sensor
from skewwind_ros.estimation.stream import StreamingEstimator
from skewwind_ros.structure import load_bridge, modal_model


@pytest.fixture(scope="module")
def drawn():
    modal = modal_model(load_bridge("section_3dof"))
    br = modal.bridge
    sens = [make_sensor(br, f"a{i}", "accelerometer", br.length * f, (0.0, y, 0.0))
            for i, (f, y) in enumerate(((0.3, 3.0), (0.7, -3.0)))]
    model = EstimatorModel(modal, 0.05, flat_load_model(modal, 1e4), sens, {"accelerometer": 0.01})
    X, y = draw_from_model(model, 6000, np.random.default_rng(4))
    return model, X, y


def _run(est, y):
    return [est.step(row) for row in y]


def test_innovation_test_fires_on_a_wrong_sign_and_clears(drawn):
    model, _X, y = drawn
    est = StreamingEstimator(model, dead_after=50, nis_window=400, mean_tau_s=0.0)
    yy = y.copy()
    yy[2000:3000, 2] *= -1.0  # a0/z mounted upside down for 50 s
    levels = [st.nis_level for _x, st in _run(est, yy)]
    assert set(levels[500:2000]) == {"ok"}
    assert levels[2600] == "high" and levels[2999] == "high"  # (the state may be reset meanwhile)
    assert set(levels[4500:]) == {"ok"}  # cleared by itself: window past it, the filter re-converged


@pytest.fixture(scope="module")
def four():
    """Four accelerometers the model tells apart (offsets 3, -3, 1, -1.5 m from the girder axis)."""
    modal = modal_model(load_bridge("section_3dof"))
    br = modal.bridge
    sens = [make_sensor(br, f"a{i}", "accelerometer", br.length * f, (0.0, yo, 0.0))
            for i, (f, yo) in enumerate(((0.2, 3.0), (0.4, -3.0), (0.6, 1.0), (0.8, -1.5)))]
    model = EstimatorModel(modal, 0.05, flat_load_model(modal, 1e4), sens, {"accelerometer": 0.01})
    return model, draw_from_model(model, 3000, np.random.default_rng(4))[1]


@pytest.mark.parametrize("bad, cols", [("a0", [2]), ("a2", [8]), ("a1", [4]), ("a0", [0, 2])],
                         ids=["a0 z sign", "a2 z sign", "a1 y sign", "a0 x-z swap"])
def test_the_innovation_test_names_the_faulty_sensor_first(four, bad, cols):
    """The test fires and names the sensor whose innovations disagree first (the others' conditional
    innovations carry some of its error: they may follow, never lead); quiet before, nothing named."""
    model, y = four
    yy = y.copy()
    if len(cols) == 2:
        yy[2000:, cols] = yy[2000:, cols[::-1]]
    else:
        yy[2000:, cols] *= -1.0
    est = StreamingEstimator(model, nis_window=400, mean_tau_s=0.0)
    out = [st for _x, st in _run(est, yy)]
    assert {st.nis_level for st in out[500:2000]} == {"ok"} and not any(st.nis_sensors for st in out[:2000])
    for st in out[2300::100]:
        assert st.nis_level == "high" and st.nis_sensors[0][0] == bad, st.nis_sensors
        assert 1 <= len(st.nis_sensors) <= 3 and st.nis_sensors[0][1] > 10.0
        assert [r for _s, r in st.nis_sensors] == sorted((r for _s, r in st.nis_sensors), reverse=True)


def test_the_node_names_the_worst_sensor_on_diagnostics():
    """The state_estimator node's innovation item carries the sensors the test named."""
    from types import SimpleNamespace

    from skewwind_ros.estimation.stream import StepStatus
    from skewwind_ros.nodes.state_estimator import StateEstimatorNode

    faults = []
    health = SimpleNamespace(fault=lambda item, msg, vals=None, error=False: faults.append((item, msg, vals)),
                             ok=lambda *a, **k: None, level=lambda item: "")
    node = SimpleNamespace(health=health, p={"nis_window_s": 20.0, "dead_after_s": 5.0})
    st = StepStatus(ok=True, nis_sum=9000.0, nis_band=(1000.0, 1400.0), nis_level="high",
                    nis_sensors=[("a2", 40.2), ("a0", 12.5)])
    StateEstimatorNode._report(node, st)
    (item, msg, vals), = faults
    assert item == "innovation" and "a2 (40.2), a0 (12.5)" in msg and vals["worst_sensor"] == "a2"


def test_dead_channel_degrades_and_returns(drawn):
    model, X, y = drawn
    est = StreamingEstimator(model, dead_after=20, nis_window=400, mean_tau_s=0.0)
    yy = y.copy()
    yy[1000:2000, 0:3] = np.nan  # sensor a0 silent for 50 s
    out = _run(est, yy)
    assert out[1010][1].dead == [] and out[1010][1].missing == ["a0/x", "a0/y", "a0/z"]
    assert out[1500][1].dead == ["a0/x", "a0/y", "a0/z"] and out[1500][0] is not None
    assert out[2100][1].dead == []
    # during the outage the estimate of a0 comes from a1 and the model: within its (larger) stated band
    keep = np.flatnonzero([c.sensor == "a1" for c in model.channels])
    sd = SteadyStateFilter(model, keep).std(model.H[:3])
    est_a0 = np.array([x for x, _s in out[1200:2000]]) @ model.H[:3].T
    truth = X[1200:2000] @ model.H[:3].T
    assert np.mean(np.abs(est_a0 - truth) <= 2 * sd) > 0.9


def test_never_nan_or_unbounded(drawn):
    model, _X, y = drawn
    est = StreamingEstimator(model, dead_after=20, nis_window=400, mean_tau_s=0.0,
                             gate=np.full(len(model.channels), 1e3))
    yy = y[:600].copy()
    yy[300, 1] = np.inf
    yy[301, 2] = 1e9  # beyond the gate: a missing sample
    out = _run(est, yy)
    assert all(x is not None and np.all(np.isfinite(x)) for x, _s in out)
    assert out[300][1].missing == ["a0/y"] and out[301][1].missing == ["a0/z"]
    est.x = est.x + 1e12  # a state no stable filter reaches: reset, no estimate
    x, st = est.step(y[600])
    assert x is None and "stationary standard deviations" in st.reset
    x, st = est.step(y[601])
    assert x is not None and np.all(np.isfinite(x))


def test_tolerated_model_error_keeps_the_innovation_test_quiet(drawn):
    """Sensor noise 20 % above the model's: outside the chi-square band of a perfect model, inside the
    tolerated model error (no alarm that sticks on a model that is merely approximate)."""
    model, X, _y = drawn
    rng = np.random.default_rng(9)
    y = X @ model.H.T + 1.2 * rng.standard_normal((X.shape[0], len(model.channels))) * np.sqrt(model.R)
    strict = [st.nis_level for _x, st in _run(StreamingEstimator(model, nis_window=400, mean_tau_s=0.0,
                                                                 nis_tolerance=0.0), y[:3000])]
    tolerant = [st.nis_level for _x, st in _run(StreamingEstimator(model, nis_window=400, mean_tau_s=0.0),
                                                y[:3000])]
    assert "high" in strict[1000:]
    assert set(tolerant[1000:]) == {"ok"}


def test_a_swapped_axis_and_a_model_far_from_the_data_fire_the_innovation_test(drawn):
    """Bad input beyond the wrong sign: a0 mounted with x and z swapped for 100 s, and a model whose load
    level is a decade too low or too high for the data: the innovation test fires ('high' or 'low'), the
    estimate stays finite and bounded (or is reset, never published beyond the bound)."""
    model, _X, y = drawn
    yy = y.copy()
    yy[2000:4000, [0, 2]] = yy[2000:4000, [2, 0]]
    est = StreamingEstimator(model, nis_window=400, mean_tau_s=0.0)
    out = _run(est, yy)
    levels = [st.nis_level for _x, st in out]
    assert set(levels[500:2000]) == {"ok"} and levels[3000] == "high" and levels[3999] == "high"
    assert all(x is None or (np.all(np.isfinite(x)) and np.all(np.abs(x) <= est.bound)) for x, _s in out)
    modal = model.modal
    for level, want in ((1e3, "high"), (1e5, "low")):  # the data were drawn at 1e4
        far = EstimatorModel(modal, model.dt, flat_load_model(modal, level), model.sensors, model.noise_std)
        est = StreamingEstimator(far, nis_window=400, mean_tau_s=0.0)
        out = _run(est, y[:1500])
        assert {st.nis_level for _x, st in out[1000:]} == {want}, (level, want)
        assert all(x is None or np.all(np.isfinite(x)) for x, _s in out)


def test_a_model_without_a_stationary_covariance_is_bounded_by_the_plausibility_gates():
    """Random-walk loads (the unknown-input variant) have no stationary covariance, so no state bound from
    it: a state predicting a channel beyond its plausibility gate is a filter gone unstable, reset and
    named, not published (the old estimator published any finite state of such a model)."""
    modal = modal_model(load_bridge("section_3dof"))
    br = modal.bridge
    sens = [make_sensor(br, f"{k[0]}{i}", k, br.length * f, (0.0, yo, 0.0))
            for i, (f, yo) in enumerate(((0.3, 3.0), (0.7, -3.0))) for k in ("accelerometer", "gnss")]
    model = EstimatorModel(modal, 0.05, unknown_input_load_model(flat_load_model(modal, 1e4), modal), sens,
                           {"accelerometer": 0.01, "gnss": 0.002})
    m = len(model.channels)
    est = StreamingEstimator(model, mean_tau_s=0.0, gate=np.full(m, 100.0))
    assert est._P0 is None and np.all(np.isinf(est.bound))
    y = np.random.default_rng(3).normal(size=(40, m)) * 0.01
    assert all(est.step(row)[0] is not None for row in y[:20])
    est.x = est.x + 1e6  # finite, far beyond anything the gated channels can show
    x, st = est.step(y[20])
    assert x is None and "beyond its plausibility gate" in st.reset, st.reset
    x, st = est.step(y[21])
    assert x is not None and np.all(np.abs(model.H @ x) <= 100.0)
