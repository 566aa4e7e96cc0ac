"""Plausibility gates, future stamps and sliding statistics of the ROS-free stages (twin.gates, the measured
buffer, the flutter stage): absurd finite values are dropped and named, clean storm data pass untouched, a
past fault is forgotten after the documented window and the alarm it raised clears by itself."""

from __future__ import annotations

import numpy as np
import pytest

from skewwind_ros.twin import FlutterStage, WindStage, build_layout, load_twin_config


@pytest.fixture(scope="module")
def cfg():
    return load_twin_config().replace(duration=20.0, spinup=0.0, n_modes=20, stream_hop_s=30.0)


@pytest.fixture(scope="module")
def layout(cfg):
    return build_layout(cfg)


@pytest.fixture(scope="module")
def storm(cfg, layout):
    """120 s of the design storm: anemometers (n, A, 3) ENU and element tables (n, E, 6)."""
    return WindStage(cfg, layout).next_block(2400)


class _Health:
    def __init__(self):
        self.log = []

    def fault(self, item, message, values=None, error=False):
        self.log.append((item, message, dict(values or {})))

    def ok(self, item, message="ok", values=None):
        pass

    def level(self, item):
        return ""

    def has(self, item, text):
        return any(i == item and text in m for i, m, _v in self.log)


def test_clean_storm_passes_every_gate(storm):
    from skewwind_ros.twin import gates

    anem, W = storm
    lim = gates.Limits()
    assert gates.wind_samples(anem.reshape(-1, 3), lim).all_ok
    assert gates.wind_table(W, lim).all_ok
    for j in range(anem.shape[1]):
        f = gates.SpikeFilter(3, 40, lim.spike_k, lim.spike_floor_mps)
        assert all(f.check(anem[k, j])[0] for k in range(anem.shape[0]))


def test_absurd_finite_values_fail_their_gate_and_are_named(storm):
    from skewwind_ros.twin import gates

    anem, W = storm
    lim = gates.Limits()
    V = anem[:10, 0].copy()
    V[3, 2] = 80.0                                       # a huge vertical component (speed below the limit)
    V[5, 2] = 1e4                                        # and a huge one
    v = gates.wind_samples(V, lim)
    assert list(np.flatnonzero(~v.ok)) == [3, 5] and "vertical wind 80 m/s above" in v.reason
    assert "sample 3 of 10, 2 failing" in v.reason
    T = W[:5].copy()
    T[2, 7, 3] = 1e6                                     # an enormous mean speed in a wind table
    v = gates.wind_table(T, lim)
    assert list(v.ok) == [True, True, False, True, True] and "element 7" in v.reason
    F = np.zeros((4, 3, 6))
    F[1, 0, 1] = 1e190                                   # absurd force per unit length
    F[3, 2, 5] = -1e12                                   # absurd moment
    v = gates.loads(F, lim)
    assert list(v.ok) == [True, False, True, False] and "force 1e+190 N/m" in v.reason
    S = np.zeros((2, 3, 6))
    S[1, 1, 4] = 1e194                                   # a prediction of 1e194 m
    assert list(gates.responses(S, lim).ok) == [True, False]
    held = gates.hold_last(F, gates.loads(F, lim).ok, None)
    assert np.all(np.abs(held) <= lim.force_npm) and np.array_equal(held[1], F[0])


def test_spike_rule_drops_isolated_spikes_and_follows_a_level_change(storm):
    from skewwind_ros.twin import gates

    anem, _ = storm
    x = anem[:400, 0].copy()
    x[200, 0] += 25.0                                    # one-sample spike of 25 m/s
    x[300:, 0] += 15.0                                   # a sustained step of 15 m/s
    f = gates.SpikeFilter(3, 40, 8.0, 10.0)
    ok = np.array([f.check(x[k])[0] for k in range(len(x))])
    assert not ok[200] and ok[:200].all() and ok[201:300].all()
    assert ok[300 + 21:].all()                           # accepted once it is the window's median


def test_measured_buffer_future_stamp_never_locks_a_sensor_out(cfg, layout):
    """A sample stamped a day ahead is dropped and named; the sensor's next sane samples are accepted (no
    'out-of-order' lock-out); a sensor whose samples are all dropped goes silent."""
    st = WindStage(cfg, layout)
    ids = [s.id for s in layout.anemometers]
    buf = st.measured_buffer(ids, silent_steps=10)
    h = _Health()
    dt = cfg.dt_ns
    v = np.array([30.0, 0.0, 0.0])
    assert buf.add("W1", 0, "enu", v, h, now_ns=0)
    assert not buf.add("W1", 86400 * 10**9, "enu", v, h, now_ns=dt)          # a day ahead
    assert h.has("anemometer/W1", "ahead of the node clock")
    assert not buf.add("W1", dt // 2, "enu", np.zeros(2), h, now_ns=dt)     # wrong size: named, no raise
    assert h.has("anemometer/W1", "expected (3,)")
    assert all(buf.add("W1", k * dt, "enu", v, h, now_ns=k * dt) for k in range(1, 50))
    assert not h.has("anemometer/W1", "out-of-order")
    for k in range(50):                                                      # W2: every sample a day ahead
        buf.add("W2", 86400 * 10**9 + k * dt, "enu", v, h, now_ns=k * dt)
        buf.add("W3", k * dt, "enu", v * (1e4 if k > 5 else 1.0), h, now_ns=k * dt)  # W3: absurd after 5
    _V, ok = buf.take(40 * dt, 10, dt, h)
    assert list(ok) == [True, False, False]
    assert h.has("anemometer/W2", "silent") and h.has("anemometer/W3", "silent")
    assert h.has("anemometer/W3", "wind speed 3e+05 m/s above the limit")
    drops = [vals for i, _m, vals in h.log if i == "anemometer/W3" and vals.get("reason") == "range"]
    assert drops[-1]["dropped"] == 44                                        # counted


def _flutter_levels(cfg, layout, buf, wind, feed, n_blocks, block=100):
    """Run the measured pipeline (buffer -> element field -> flutter stage) for ``n_blocks``; ``feed(k)``
    gives the (A, 3) sample of step k."""
    polar = (np.linspace(-np.pi, np.pi, 9), np.full(9, 80.0), np.full(9, 80.0), np.full(9, 0.3))
    fs = FlutterStage(cfg, layout, polar=polar)
    fs._solve = lambda U, beta: (U, beta, _Margin(80.0))  # the polar's U_cr: no flutter solve in this test
    h = _Health()
    dt = cfg.dt_ns
    levels = []
    for b in range(n_blocks):
        for k in range(b * block, (b + 1) * block):
            for j, sid in enumerate(buf.ids):
                buf.add(sid, k * dt, "enu", feed(k)[j], h, now_ns=k * dt)
        W = wind.field_from_measured(buf, b * block * dt, block, dt, h)
        levels += [(t * 1e-9, s["level"]) for t, s in fs.update(b * block * dt, W, dt)]
    return levels, h


class _Margin:
    def __init__(self, U_cr):
        self.U_cr, self.margin, self.zeta_now, self.f_cr = U_cr, 1.0, 0.01, 0.3


def test_one_second_of_impossible_wind_never_reaches_the_flutter_alarm(cfg, layout):
    """The issue's case: 1 s of 1e4 m/s on one anemometer. The gate drops it (named), the margin never
    leaves OK (on the old code the whole-run mean kept it in ERROR for good)."""
    c = cfg.replace(flutter=cfg.flutter.__class__(**{**cfg.flutter.__dict__, "window_s": 10.0}))
    wind = WindStage(c, layout)
    buf = wind.measured_buffer([s.id for s in layout.anemometers], silent_steps=10, mean_window_s=10.0)
    rng = np.random.default_rng(0)

    def feed(k):
        v = np.array([[30.0, 0.0, 0.0]] * 3) + rng.standard_normal((3, 3))
        if 100 <= k < 120:
            v[0, 0] = 1e4
        return v

    levels, h = _flutter_levels(c, layout, buf, wind, feed, 6)
    assert h.has("anemometer/W1", "above the limit")
    assert {lv for _t, lv in levels} == {"OK"}, levels


def test_alarm_from_a_past_fault_clears_within_the_window(cfg, layout):
    """With the gates opened wide, 1 s of 1e4 m/s reaches the statistics: ERROR; both windows (measured
    mean 10 s, flutter 10 s) forget it, so the level is OK again within 10 s + 10 s of data time after it."""
    from skewwind_ros.twin.gates import Limits

    c = cfg.replace(flutter=cfg.flutter.__class__(**{**cfg.flutter.__dict__, "window_s": 10.0}))
    wind = WindStage(c, layout)
    wide = Limits(wind_speed_mps=1e9, wind_vertical_mps=1e9, spike_floor_mps=1e9)
    buf = wind.measured_buffer([s.id for s in layout.anemometers], silent_steps=10, mean_window_s=10.0,
                               limits=wide)
    rng = np.random.default_rng(0)

    def feed(k):
        v = np.array([[30.0, 0.0, 0.0]] * 3) + rng.standard_normal((3, 3))
        if 100 <= k < 120:                                   # t = 5..6 s
            v[:, 0] = 1e4
        return v

    levels, _h = _flutter_levels(c, layout, buf, wind, feed, 10)   # 50 s
    assert "ERROR" in {lv for t, lv in levels if t < 10}
    assert {lv for t, lv in levels if t >= 6 + 10 + 10} == {"OK"}, levels


def test_gates_shortcut_for_all_plausible_rows_never_hides_a_bad_value(storm):
    """The gates' shortcut for the common case (every row plausible, found by reductions only) gives the full
    check's verdict: one bad value in any column of one row is still found in that row, and a value exactly
    at a limit still passes."""
    from skewwind_ros.twin import gates

    lim = gates.Limits()
    nan, inf, up = float("nan"), float("inf"), 1.0001
    T = storm[1][:6]
    bad = {0: [nan, inf, lim.wind_speed_mps], 1: [nan, -inf, lim.wind_speed_mps + 1.0],
           2: [nan, up * lim.wind_vertical_mps, -up * lim.wind_vertical_mps], 3: [nan, -1e-9, inf],
           4: [nan, 2 * np.pi + 1e-9, -2 * np.pi - 1e-9],
           5: [nan, up * lim.wind_inclination_rad, -up * lim.wind_inclination_rad]}
    for c, vals in bad.items():
        for x in vals:
            X = T.copy()
            X[4, 11, c] = x
            v = gates.wind_table(X, lim)
            assert list(v.ok) == [True] * 4 + [False, True] and "sample 4 of 6" in v.reason, (c, x)
    X = T.copy()
    X[2, 3, 2], X[3, 3, 5], X[1, 0, 4] = lim.wind_vertical_mps, -lim.wind_inclination_rad, 2 * np.pi
    assert gates.wind_table(X, lim).all_ok                       # at the limits: plausible
    for gate, limits in ((gates.loads, [lim.force_npm] * 3 + [lim.moment_nmpm] * 3),
                         (gates.responses, [lim.acceleration_mps2] * 3 + [lim.displacement_m] * 3)):
        for c in range(6):
            for x in (nan, inf, -inf, up * limits[c], -up * limits[c]):
                X = np.full((3, 4, 6), 0.1)
                X[1, 2, c] = x
                v = gate(X, lim)
                assert list(v.ok) == [True, False, True] and v.reason, (gate.__name__, c, x)
    F = np.zeros((2, 3, 6))
    F[0, 1, :3], F[1, 2, 3:] = -lim.force_npm, lim.moment_nmpm
    assert gates.loads(F, lim).all_ok
