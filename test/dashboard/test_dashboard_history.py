"""The charts' bounded time histories (dashboard/history.py, DashboardState.history, /history.json) against
numpy binning of the same samples."""

from __future__ import annotations

import http.client
import json
import math

import numpy as np
import pytest

from skewwind_ros.dashboard.history import Series
from skewwind_ros.dashboard.server import DashboardServer
from skewwind_ros.dashboard.state import DashboardState
from skewwind_ros.dashboard.stats import direction_from_deg


def _filled(t: np.ndarray, v: np.ndarray, **kw) -> Series:
    s = Series(v.shape[1], **kw)
    for ti, vi in zip(t, v):
        s.add(float(ti), vi)
    return s


def test_recent_span_is_the_raw_samples():
    t = np.arange(500) * 0.1
    v = np.column_stack([np.sin(t), np.cos(t)])
    q = _filled(t, v).query(10.0, 20.0, max_points=1000)
    sel = (t >= 10.0) & (t <= 20.0)
    assert q["resolution_s"] == 0.0
    assert q["t"] == pytest.approx(t[sel])
    assert q["mean"][1] == pytest.approx(v[sel, 1]) and q["min"][0] == pytest.approx(v[sel, 0])


def test_long_span_is_decimated_with_the_envelope_and_mean_of_every_sample():
    rng = np.random.default_rng(1)
    dt = 0.5
    t = np.arange(int(3 * 3600 / dt)) * dt  # 3 h at 2 Hz: beyond the raw buffer and the 1 s tier (30 min)
    v = rng.normal(size=(t.size, 1)).cumsum(axis=0)
    s = _filled(t, v, raw_cap=1000)
    q = s.query(t[-1] - 2.5 * 3600, t[-1], max_points=300)
    assert len(q["t"]) <= 300
    w = q["resolution_s"]
    assert w >= 30.0 and w % 10.0 == 0  # 10 s bins (the tier reaching 2.5 h back), merged
    # independent truth: numpy over the samples of each reported bin [t_k, t_k + w)
    starts = np.asarray(q["t"])
    for k in (0, len(starts) // 2, len(starts) - 2):
        m = (t >= starts[k]) & (t < starts[k] + w)
        assert q["min"][0][k] == pytest.approx(v[m, 0].min())
        assert q["max"][0][k] == pytest.approx(v[m, 0].max())
        assert q["mean"][0][k] == pytest.approx(v[m, 0].mean())
    # the envelope covers the extremes of the whole span
    m = t >= starts[1]
    assert max(q["max"][0]) >= v[m, 0].max() - 1e-12


def test_memory_is_bounded_and_the_coarsest_tier_keeps_24_h():
    s = Series(1, raw_cap=100, tiers=((1.0, 60), (10.0, 60), (60.0, 1440)))
    t = np.arange(0, 2 * 86400, 5.0)  # two days at one sample per 5 s
    for ti in t:
        s.add(float(ti), (math.sin(ti / 3600),))
    assert len(s.raw) == 100 and all(tier.count <= tier.cap for tier in s.tiers)
    q = s.query(t[-1] - 86400 + 60, t[-1], max_points=2000)
    assert q["resolution_s"] == 60.0 and len(q["t"]) >= 1400
    # older than the coarsest tier: answered with what is kept (24 h of 60 s bins)
    q = s.query(0.0, t[-1], max_points=2000)
    assert q["t"][0] >= t[-1] - 86400 - 60


@pytest.mark.parametrize("raw_cap", [100, 1])  # from the raw samples, and from the 1 s bins
def test_missing_values_are_not_counted_and_inf_is_kept(raw_cap):
    s = Series(2, raw_cap=raw_cap)
    s.add(0.1, (1.0, math.nan))
    s.add(0.2, (3.0, math.inf))
    s.add(0.3, (2.0, math.nan))
    q = s.query(0.0, 1.0, max_points=1)
    assert q["resolution_s"] == (1.0 if raw_cap == 1 else pytest.approx(0.3))  # 3 samples 0.1 s apart
    assert q["mean"][0] == [pytest.approx(2.0)] and q["min"][0] == [1.0] and q["max"][0] == [3.0]
    assert q["mean"][1] == ["inf"] and q["max"][1] == ["inf"]
    s = Series(1)
    s.add(0.0, (math.nan,))
    assert s.query(0.0, 1.0)["mean"] == [[None]]


def test_a_replay_jumping_back_restarts_the_series():
    s = Series(1)
    for k in range(50):
        s.add(100.0 + k, (1.0,))
    s.add(5.0, (7.0,))
    q = s.query(0.0, 200.0)
    assert q["t"] == [5.0] and q["mean"] == [[7.0]]


@pytest.mark.parametrize("args", [(math.nan, 1.0), (2.0, 1.0), (0.0, math.inf)])
def test_bad_ranges_are_refused(args):
    with pytest.raises(ValueError, match="history range"):
        Series(1).query(*args)


def _state() -> DashboardState:
    st = DashboardState(window_s=60.0)
    for k in range(4000):  # 400 s at 10 Hz: wind from the south-west turning to the north
        t = 0.1 * k
        ve, vn = (6.0, 8.0) if t < 200 else (0.0, -10.0)
        st.add_wind("W1", t, (ve, vn, 0.0))
        st.add_response("accelerometer", "predicted", "A1", t, (math.sin(t), 0.0, 0.1))
        if k % 2 == 0:
            st.add_response("accelerometer", "measured", "A1", t, (1.1 * math.sin(t), 0.0, 0.1))
        if k % 10 == 0:
            st.set_flutter(t, 0, "ok", {"margin": str(60.0 / 10.0), "U_cr_mps": "60", "U_mean_mps": "10"})
    st.set_flutter(400.0, 0, "no flutter", {"margin": "inf", "U_cr_mps": "inf", "U_mean_mps": "10"})
    return st


def test_state_history_of_wind_response_and_margin():
    h = _state().history(span_s=400.0, points=40, sensor="accelerometer/A1")
    w = h["wind"]["W1"]
    assert len(w["t"]) <= 40 and w["speed_mps"]["mean"] == pytest.approx([10.0] * len(w["t"]))
    assert w["direction_from_deg"][0] == pytest.approx(direction_from_deg(6.0, 8.0))
    assert w["direction_from_deg"][-1] == pytest.approx(0.0)
    r = h["response"]
    assert r["unit"] == "m/s^2" and h["sensors"] == ["accelerometer/A1"]
    assert max(r["predicted"]["max"][0]) == pytest.approx(1.0, abs=1e-3)
    assert max(r["measured"]["max"][0]) == pytest.approx(1.1, abs=2e-3)
    f = h["flutter"]
    assert f["margin"]["mean"][0] == pytest.approx(6.0) and f["margin"]["max"][-1] == "inf"
    assert f["U_cr_mps"]["min"][0] == pytest.approx(60.0)
    json.dumps(h, allow_nan=False)  # JSON-ready: no NaN anywhere


@pytest.mark.parametrize("kw, match", [({"span_s": 0.0}, "span_s"), ({"span_s": 1e9}, "span_s"),
                                       ({"points": 3}, "points"), ({"sensor": "lidar/X"}, "kind"),
                                       ({"sensor": "gnss/1bad"}, "id"), ({"t1": math.nan}, "finite")])
def test_state_history_refuses_bad_requests(kw, match):
    with pytest.raises(ValueError, match=match):
        DashboardState().history(**kw)


def test_history_route():
    srv = DashboardServer(_state(), port=0, min_interval_s=0.0).start()
    try:
        host, port = srv.server_address[:2]

        def get(path):
            c = http.client.HTTPConnection(host, port, timeout=5)
            c.request("GET", path)
            r = c.getresponse()
            return r.status, r.read()

        status, body = get("/history.json?span_s=100&points=50&sensor=accelerometer/A1")
        h = json.loads(body)
        assert status == 200 and h["t1"] == pytest.approx(400.0) and h["t0"] == pytest.approx(300.0)
        assert h["response"]["predicted"]["t"][0] >= 300.0 - 1.0
        for path, text in (("/history.json?points=zero", b"points"), ("/history.json?span=1", b"unknown"),
                           ("/history.json?sensor=x/y", b"kind")):
            status, body = get(path)
            assert status == 400 and text in body, (path, body)
    finally:
        srv.stop()
