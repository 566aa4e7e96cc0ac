"""The ROS-free state aggregator: statistics against numpy, directions against the paper's eq. (10),
alarm bookkeeping, and every bad input the aggregator refuses."""

from __future__ import annotations

import json
import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from skewwind_ros.contract import BATCH_TOPIC, sensor_topic
from skewwind_ros.dashboard.description import plan_en
from skewwind_ros.dashboard.state import (
    MAX_PENDING_TABLES,
    DashboardState,
    direction_from_deg_of_beta_G,
    polar_at,
)
from skewwind_ros.dashboard.stats import WindowStats, direction_from_deg, wind_summary


def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


@given(st.floats(0.0, 360.0, exclude_max=True), st.floats(0.5, 80.0))
@settings(deadline=None)
def test_direction_from_is_opposite_of_direction_to(to_az_deg, speed):
    a = math.radians(to_az_deg)
    v_e, v_n = speed * math.sin(a), speed * math.cos(a)  # air moving TO azimuth to_az_deg
    d = direction_from_deg(v_e, v_n)
    assert 0.0 <= d < 360.0
    assert _angle_diff(d, to_az_deg + 180.0) < 1e-9


def test_direction_from_cardinal_points():
    assert direction_from_deg(0.0, 5.0) == pytest.approx(180.0)  # blowing north: a southerly
    assert direction_from_deg(5.0, 0.0) == pytest.approx(270.0)  # blowing east: a westerly
    assert direction_from_deg(0.0, -5.0) == pytest.approx(0.0)


@settings(max_examples=200, deadline=None)
@given(st.floats(-math.pi, math.pi), st.floats(0.0, 360.0, exclude_max=True))
def test_beta_G_direction_matches_eq10_transformation(beta_G, az_deg):
    # X_u in Gs: first row of T_GwGs (eq. 10) with theta_G = 0
    X_u_Gs = np.array([-math.sin(beta_G), math.cos(beta_G), 0.0])
    a = math.radians(az_deg)
    X_enu = np.array([math.sin(a), math.cos(a), 0.0])  # Gs X at azimuth az from north
    Z = np.array([0.0, 0.0, 1.0])
    Y_enu = np.cross(Z, X_enu)  # right-handed, Z up
    v = X_u_Gs[0] * X_enu + X_u_Gs[1] * Y_enu
    expected = direction_from_deg(v[0], v[1])
    assert _angle_diff(float(direction_from_deg_of_beta_G(beta_G, az_deg)), expected) < 1e-7


def test_window_stats_match_numpy_over_a_sliding_window():
    rng = np.random.default_rng(1)
    ws = WindowStats(window_s=5.0)
    t = np.cumsum(rng.uniform(0.01, 0.1, 3000))
    v = rng.normal(size=(3000, 3)) * [1.0, 2.0, 0.5] + [1000.0, -500.0, 3.0]  # large mean: no cancellation
    for k in range(3000):
        ws.add(t[k], *v[k])
        if k % 397 == 0 or k == 2999:
            inside = t[: k + 1] >= t[k] - 5.0
            m, C = ws.mean_cov()
            np.testing.assert_allclose(m, v[: k + 1][inside].mean(0), rtol=1e-12)
            np.testing.assert_allclose(C, np.cov(v[: k + 1][inside].T, bias=True), rtol=1e-8, atol=1e-10)
            assert ws.n == inside.sum()


def test_window_stats_cap_shortens_span_visibly():
    ws = WindowStats(window_s=100.0, max_samples=50)
    for k in range(200):
        ws.add(k * 0.1, 1.0, 0.0, 0.0)
    assert ws.n == 50
    assert ws.span_s == pytest.approx(4.9)


def test_window_stats_time_backwards_is_refused():
    ws = WindowStats(1.0)
    ws.add(2.0, 0, 0, 0)
    with pytest.raises(ValueError, match="backwards"):
        ws.add(1.0, 0, 0, 0)


@given(st.floats(0.0, 360.0, exclude_max=True))
@settings(max_examples=30, deadline=None)
def test_turbulence_intensity_is_along_and_across_the_mean_wind(to_az_deg):
    rng = np.random.default_rng(7)
    U = 12.0
    a = math.radians(to_az_deg)
    e_u = np.array([math.sin(a), math.cos(a), 0.0])
    e_v = np.array([-e_u[1], e_u[0], 0.0])
    u = rng.normal(0, 1.5, 600)
    vv = rng.normal(0, 0.8, 600)
    w = rng.normal(0, 0.4, 600)
    u -= u.mean()
    vv -= vv.mean()
    w -= w.mean()
    ws = WindowStats(1e6)
    for k in range(600):
        vec = (U + u[k]) * e_u + vv[k] * e_v + np.array([0, 0, w[k]])
        ws.add(float(k), *vec)
    s = wind_summary(ws)
    assert s["U_mean_mps"] == pytest.approx(U, rel=1e-9)
    assert s["I_u"] == pytest.approx(u.std() / U, rel=1e-6)
    assert s["I_v"] == pytest.approx(vv.std() / U, rel=1e-6)
    assert s["I_w"] == pytest.approx(w.std() / U, rel=1e-6)
    assert _angle_diff(s["mean_direction_from_deg"], to_az_deg + 180) < 1e-6


def test_calm_wind_has_no_direction_or_intensity():
    ws = WindowStats(10.0)
    ws.add(0.0, 0.01, 0.0, 0.0)
    ws.add(1.0, -0.01, 0.0, 0.0)
    s = wind_summary(ws)
    assert s["direction_from_deg"] is None and s["I_u"] is None and s["mean_direction_from_deg"] is None


def test_polar_interpolation_wraps_and_keeps_inf():
    d = np.array([0.0, 90.0, 180.0, 270.0])
    u = np.array([10.0, 20.0, 30.0, 40.0])
    assert polar_at(d, u, 45.0) == pytest.approx(15.0)
    assert polar_at(d, u, 315.0) == pytest.approx(25.0)  # between 270 (40) and 360 (10)
    assert polar_at(d, u, 90.0) == pytest.approx(20.0)
    assert polar_at(d, np.array([10.0, math.inf, 30.0, 40.0]), 45.0) == math.inf


def test_snapshot_is_strict_json_with_inf_as_string():
    s = DashboardState(window_s=60.0)
    s.add_wind("A1", 0.0, [3.0, 4.0, 0.0])
    beta = np.radians([0.0, 90.0, 180.0, 270.0])
    s.set_polar(0.0, beta, np.array([50.0, math.inf, 60.0, 70.0]), np.array([55.0, 60.0, 66.0, 77.0]))
    s.set_flutter(1.0, 0, "ok", {"margin": "inf", "U_cr_mps": "inf", "applicable": "false"})
    snap = s.snapshot()
    text = json.dumps(snap, allow_nan=False)
    back = json.loads(text)
    assert back["polar"]["U_cr_3d_mps"][1] == "inf"
    assert back["flutter"]["margin"] == "inf" and back["flutter"]["applicable"] is False


def test_polar_marks_flutter_direction_and_interpolates_u_cr():
    s = DashboardState()
    s.set_description(json.dumps({"bridge_id": "b1", "gs_azimuth_deg": 30.0}))
    beta = np.linspace(-np.pi, np.pi, 72, endpoint=False)
    s.set_polar(0.0, beta, 60 + 20 * np.cos(beta), 66 + 22 * np.cos(beta))
    s.set_flutter(1.0, 1, "low", {"direction_from_deg": "200.0", "U_mean_mps": "30"})
    p = s.snapshot()["polar"]
    assert p["current_direction_from_deg"] == pytest.approx(200.0)
    beta_cur = math.radians(30.0 + 90.0 - 200.0)
    assert p["U_cr_3d_at_current_mps"] == pytest.approx(60 + 20 * math.cos(beta_cur), abs=0.1)


def test_alarm_strip_records_level_changes_only():
    s = DashboardState(max_alarms=3)
    s.set_flutter(0.0, 0, "ok", {})
    assert s.snapshot()["alarms"] == []  # starting OK is not an alarm
    s.set_flutter(1.0, 1, "margin low", {})
    s.set_flutter(2.0, 1, "margin low", {})
    s.set_flutter(3.0, 2, "flutter", {})
    s.add_health(3.5, "skewwind/structure/step", 2, "slow")
    s.set_flutter(4.0, 0, "ok", {})
    alarms = s.snapshot()["alarms"]
    assert [a["level_name"] for a in alarms] == ["OK", "ERROR", "ERROR"]
    assert alarms[1]["source"] == "skewwind/structure/step"


def test_stale_uses_receive_time():
    now = [0.0]
    s = DashboardState(stale_after_s=2.0, clock=lambda: now[0])
    s.add_wind("A1", 100.0, [1.0, 0.0, 0.0])
    assert s.snapshot()["wind"]["A1"]["stale"] is False
    now[0] = 3.0
    assert s.snapshot()["wind"]["A1"]["stale"] is True


def test_replay_restart_resets_statistics():
    s = DashboardState(window_s=100.0)
    for k in range(10):
        s.add_wind("A1", 50.0 + k, [10.0, 0.0, 0.0])
    s.add_wind("A1", 1.0, [0.0, 5.0, 0.0])
    w = s.snapshot()["wind"]["A1"]
    assert w["n"] == 1 and w["U_mean_mps"] == pytest.approx(5.0)


@pytest.mark.parametrize("call, match", [
    (lambda s: s.add_wind("A1", 0.0, [math.nan, 0, 0]), "anemometer A1 wind vector has a non-finite"),
    (lambda s: s.add_wind("A1", 0.0, [1.0, 2.0]), "anemometer A1 wind vector must be 3 numbers"),
    (lambda s: s.add_wind("1bad", 0.0, [1.0, 2.0, 0.0]), "invalid anemometer id '1bad'"),
    (lambda s: s.add_wind("A1", math.inf, [1.0, 2.0, 0.0]), "time stamp is not finite"),
    (lambda s: s.add_response("accelerometer", "guessed", "S1", 0.0, [0, 0, 0]), "unknown response source"),
    (lambda s: s.add_response("strain", "predicted", "S1", 0.0, [0, 0, 0]), "unknown response kind"),
    (lambda s: s.add_response("gnss", "measured", "S1", 0.0, [0, math.inf, 0]), "measured gnss S1"),
    (lambda s: s.set_flutter(0.0, 7, "", {}), "level 7"),
    (lambda s: s.set_flutter(0.0, 0, "", {"margin": "lots"}), "margin='lots' is not a number"),
    (lambda s: s.set_flutter(0.0, 0, "", {"U_cr_mps": "nan"}), "U_cr_mps is NaN"),
    (lambda s: s.set_flutter(0.0, 0, "", {"applicable": "maybe"}), "applicable='maybe'"),
    (lambda s: s.add_health(0.0, "x", 9, ""), "level 9"),
    (lambda s: s.set_polar(0.0, [0.0, 1.0], [50.0, math.nan], [50.0, 60.0]), r"U_cr_3d\[1\] = nan"),
    (lambda s: s.set_polar(0.0, [0.0, 1.0], [50.0, 60.0], [50.0, -1.0]), r"U_cr_2d\[1\] = -1.0"),
    (lambda s: s.set_polar(0.0, [0.0, 1.0], [50.0], [50.0, 60.0]), "equal length"),
    (lambda s: s.set_polar(0.0, [0.0, math.nan], [50.0, 1.0], [50.0, 60.0]), "beta_G has a non-finite"),
    (lambda s: s.set_description("{not json"), "not JSON"),
    (lambda s: s.set_description("[1, 2]"), "JSON object"),
    (lambda s: s.set_description('{"gs_azimuth_deg": "north"}'), "gs_azimuth_deg='north'"),
    (lambda s: s.set_description('{"bridge_id": "a b"}'), "invalid bridge id"),
    (lambda s: s.set_description('{"sensors": [{"kind": "x"}]}'), "has no id"),
    (lambda s: s.set_description("x" * 4_000_001), "limit"),
    (lambda s: s.set_description('{"girder_nodes_m": [[0, 0, 0], [1, 2]]}'), "girder_nodes_m must be"),
    (lambda s: s.set_description('{"girder_nodes_m": [[0, 0, 0]]}'), r"shape \(1, 3\)"),
    (lambda s: s.set_description('{"girder_nodes_m": [[0, 0, 0], [1e999, 0, 0]]}'), "non-finite coordinate"),
    (lambda s: s.set_description('{"sensors": [{"id": "W1", "position_m": [0, "a", 0]}]}'),
     r"sensors\[0\] \(W1\) position_m must be 3 numbers"),
])
def test_bad_inputs_are_refused_by_name(call, match):
    s = DashboardState()
    with pytest.raises(ValueError, match=match):
        call(s)
    snap = s.snapshot()
    assert snap["wind"] == {} and snap["response"] == {}


def test_stream_cap_protects_memory():
    s = DashboardState(max_streams=3)
    for k in range(3):
        s.add_wind(f"A{k}", 0.0, [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="too many streams"):
        s.add_wind("A9", 0.0, [1.0, 0.0, 0.0])


def test_rejections_are_counted_and_shown():
    s = DashboardState()
    s.reject(sensor_topic("anemometer", "A1"), "NaN")
    s.reject(sensor_topic("anemometer", "A1"), "NaN again")
    r = s.snapshot()["rejected"][sensor_topic("anemometer", "A1")]
    assert r == {"count": 2, "last": "NaN again"}


@given(st.floats(0.0, 360.0, exclude_max=True))
@settings(max_examples=50, deadline=None)
def test_plan_view_uses_the_structure_frames_rotation(az_deg):
    from skewwind_ros.theory.frames import T_EnuGs

    rng = np.random.default_rng(3)
    xyz = rng.normal(0, 100, (20, 3))
    np.testing.assert_allclose(plan_en(xyz, az_deg), (xyz @ T_EnuGs(np.deg2rad(az_deg)).T)[:, :2], atol=1e-9)


def test_description_plan_is_decimated_and_versioned():
    s = DashboardState()
    nodes = [[float(k), 0.0, 0.0] for k in range(1001)]
    s.set_description(json.dumps({"bridge_id": "b1", "gs_azimuth_deg": 90.0, "girder_nodes_m": nodes,
                                  "sensors": [{"id": "W1", "kind": "anemometer", "position_m": [10, 5, 8]}]}))
    p = s.plan()
    assert 300 <= len(p["girder_en_m"]) <= 400
    assert p["girder_en_m"][0] == pytest.approx([0.0, 0.0])
    assert p["girder_en_m"][-1] == pytest.approx([1000.0, 0.0])
    assert p["sensors"][0]["en_m"] == pytest.approx([10.0, 5.0])  # Gs X east, Y at azimuth 0 (north)
    assert s.snapshot()["bridge"]["plan_version"] == 1 and s.snapshot()["bridge"]["n_girder_nodes"] == 1001


def _desc_with_tables(dt=0.05, yaw_deg=0.0):
    c, s_ = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    T = [[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]
    return json.dumps({"bridge_id": "b1", "gs_azimuth_deg": 0.0, "dt_s": dt,
                       "sensors": [{"id": "W1", "kind": "anemometer"}, {"id": "W2", "kind": "anemometer"},
                                   {"id": "A1", "kind": "accelerometer", "axes_in_bridge": T},
                                   {"id": "G1", "kind": "gnss", "axes_in_bridge": T}],
                       "anemometer_table_order": ["W2", "W1"], "sensor_table_order": ["A1", "G1"]})


def test_wind_table_rows_are_the_same_samples_as_per_sample_topics():
    rng = np.random.default_rng(5)
    v = rng.normal([5.0, 1.0, 0.0], 1.0, (40, 2, 3))
    a, b = DashboardState(), DashboardState()
    a.set_description(_desc_with_tables())
    for blk in range(4):
        a.add_wind_table(10.0 + blk * 0.5, v[10 * blk:10 * blk + 10])
    for i in range(40):
        b.add_wind("W2", 10.0 + i * 0.05, v[i, 0])
        b.add_wind("W1", 10.0 + i * 0.05, v[i, 1])
    wa, wb = a.snapshot()["wind"], b.snapshot()["wind"]
    for sid in ("W1", "W2"):
        for key in ("n", "span_s", "t", "U_mean_mps", "I_u", "I_v", "I_w"):
            assert wa[sid][key] == pytest.approx(wb[sid][key], rel=1e-9), (sid, key)


def test_sensor_table_turns_acceleration_into_sensor_axes():
    s = DashboardState()
    s.set_description(_desc_with_tables(yaw_deg=90.0))  # sensor x = bridge y, sensor y = -bridge x
    rows = np.zeros((2, 2, 6))
    rows[0, 0, :3] = [0.0, 0.3, 0.0]   # along bridge y = +x of the sensor
    rows[1, 0, :3] = [-0.2, 0.0, 0.0]  # along -bridge x = +y of the sensor
    rows[:, 1, 3:] = [[0.1, 0.2, 0.3], [0.1, 0.2, 0.5]]
    s.add_sensor_table(1.0, rows)
    r = s.snapshot()["response"]
    assert r["accelerometer/A1"]["predicted"]["latest"] == pytest.approx([0.0, 0.2, 0.0], abs=1e-12)
    assert r["accelerometer/A1"]["predicted"]["mean"] == pytest.approx([0.15, 0.1, 0.0], abs=1e-12)
    assert r["gnss/G1"]["predicted"]["latest"] == pytest.approx([0.1, 0.2, 0.5])
    assert r["gnss/G1"]["predicted"]["t"] == pytest.approx(1.05)


def test_the_table_takes_precedence_over_the_decimated_per_sample_topic():
    s = DashboardState()
    s.set_description(_desc_with_tables())
    s.add_wind("W1", 0.0, [1.0, 0.0, 0.0])  # the per-sample topic first: used until the table appears
    s.add_wind_table(0.0, np.ones((4, 2, 3)))  # every sample of W1 and W2 (W1 restarts: stamp 0 again)
    s.add_wind("W1", 0.1, [9.0, 0.0, 0.0])  # a per-sample message of a tabled stream: a subset, ignored
    snap = s.snapshot()["wind"]
    assert snap["W1"]["n"] == 4 and snap["W2"]["n"] == 4
    assert snap["W1"]["U_mean_mps"] == pytest.approx(math.sqrt(2.0))
    s.add_response("accelerometer", "measured", "A1", 0.0, [1.0, 2.0, 3.0])  # no table: its topic counts
    assert s.snapshot()["response"]["accelerometer/A1"]["measured"]["n"] == 1


def test_tables_before_the_description_are_applied_when_it_comes():
    s = DashboardState()
    s.add_wind_table(0.0, np.ones((4, 2, 3)))  # the latched description can arrive after the first blocks
    s.add_wind_table(0.2, 2 * np.ones((4, 2, 3)))
    assert s.snapshot()["wind"] == {}
    s.set_description(_desc_with_tables())
    w = s.snapshot()["wind"]
    assert w["W1"]["n"] == 8 and w["W1"]["U_mean_mps"] == pytest.approx(1.5 * math.sqrt(2.0))
    t = DashboardState()
    for k in range(MAX_PENDING_TABLES):
        t.add_wind_table(0.2 * k, np.ones((4, 2, 3)))
    with pytest.raises(ValueError, match="no bridge description yet after 256 table blocks"):
        t.add_wind_table(99.0, np.ones((4, 2, 3)))
    u = DashboardState()
    u.add_wind_table(0.0, np.ones((4, 3, 3)))  # held too; refused by name when the description comes
    u.set_description(_desc_with_tables())
    assert "shape (4, 3, 3)" in u.snapshot()["rejected"][BATCH_TOPIC]["last"]


@pytest.mark.parametrize("desc, table, match", [
    ('{"anemometer_table_order": []}', np.ones((1, 0, 3)), "no dt_s"),
    (None, np.ones((1, 3, 3)), r"shape \(1, 3, 3\); the description lists 2 anemometers"),
])
def test_wind_table_errors(desc, table, match):
    s = DashboardState()
    if desc is not None:
        s.set_description(desc)
    elif "shape" in match:
        s.set_description(_desc_with_tables())
    with pytest.raises(ValueError, match=match):
        s.add_wind_table(0.0, table)


@pytest.mark.parametrize("patch, match", [
    ({"dt_s": -1}, "dt_s=-1 is not a positive number"),
    ({"sensor_table_order": ["A9"]}, r"names sensors not in sensors: \['A9'\]"),
    ({"sensors": [{"id": "A1", "kind": "accelerometer", "axes_in_bridge": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}],
      "sensor_table_order": [], "anemometer_table_order": []}, "is not a 3x3 rotation"),
])
def test_description_table_layout_errors(patch, match):
    d = json.loads(_desc_with_tables())
    d.update(patch)
    with pytest.raises(ValueError, match=match):
        DashboardState().set_description(json.dumps(d))


def test_flutter_unknown_marker():
    s = DashboardState()
    s.set_flutter(0.0, 0, "no flutter", {"margin": "inf", "U_cr_mps": "inf", "f_cr_hz": "-1.0",
                                         "critical_damping_ratio": "-0.01"})
    f = s.snapshot()["flutter"]
    assert f["f_cr_hz"] is None and f["margin"] == "inf" and f["critical_damping_ratio"] == -0.01
