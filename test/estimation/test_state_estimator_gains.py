"""The streaming estimator (what the state_estimator node runs) does not solve a Riccati equation in its step
when a channel dies: with ``request_gain`` it asks for the gain of the live channels once, uses the
all-channel gain with zero innovations on the dead one meanwhile, and switches to the solved gain when it is
added (ROS-free; the node solves it in a solver process)."""

from __future__ import annotations

from estimation_draw import small_streaming_model
import numpy as np

from skewwind_ros.estimation import steady_state_gain
from skewwind_ros.estimation.stream import StreamingEstimator


def test_a_dead_channel_asks_for_its_gain_once_and_steps_on_without_solving_it():
    model = small_streaming_model()
    asked = []
    est = StreamingEstimator(model, dead_after=3, nis_window=20, mean_tau_s=0.0, request_gain=asked.append)
    solved = []
    real = est.kf.gain_for
    est.kf.gain_for = lambda present: solved.append(present) or real(present)  # must not be called
    rng = np.random.default_rng(0)
    m = len(model.channels)
    for _k in range(40):
        y = rng.normal(size=m) * 0.01
        y[0] = np.nan  # a0/x dies after 3 samples
        x, st = est.step(y)
        assert x is not None and np.all(np.isfinite(x))
    live = ~est.dead
    assert est.dead[0] and live[1:].all() and st.dead == [model.channels[0].name]
    assert len(asked) == 1 and np.array_equal(asked[0], live) and solved == []
    interim = est._gain(live)
    assert interim.K.shape == (model.n, m - 1)
    exact = steady_state_gain(model, np.flatnonzero(live))
    assert est.add_gain(live, exact, model)
    assert est._gain(live) is exact  # the solved one from now on
    x, _st = est.step(rng.normal(size=m) * 0.01)
    assert x is not None and len(asked) == 1 and solved == []
    # a gain for a model no longer in use is ignored
    assert not est.add_gain(live, exact, small_streaming_model())


def test_without_request_gain_the_step_solves_it_as_before():
    model = small_streaming_model()
    est = StreamingEstimator(model, dead_after=3, nis_window=20, mean_tau_s=0.0)
    y = np.full(len(model.channels), 0.001)
    y[0] = np.nan
    for _ in range(5):
        est.step(y)
    assert est.kf.cached_gain(~est.dead) is not None
