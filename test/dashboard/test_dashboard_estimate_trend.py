"""The dashboard state's estimate-versus-measured history (``/skewwind/estimated/sensors``) and measured
damping trend (``/skewwind/flutter/measured_trend``): values against hand-computed truths, bad input refused
and named."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from skewwind_ros.dashboard.state import DashboardState

# accelerometer A1 with its axes rotated 90 deg about Z (x_S = Y_Gs, y_S = -X_Gs), GNSS G1, anemometer W1
_T = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
DESCRIPTION = json.dumps({
    "bridge_id": "b1", "gs_azimuth_deg": 0.0, "dt_s": 0.05,
    "sensors": [{"id": "W1", "kind": "anemometer"},
                {"id": "A1", "kind": "accelerometer", "axes_in_bridge": _T}, {"id": "G1", "kind": "gnss"}],
})


def _table(rows: int = 4) -> np.ndarray:
    a = np.zeros((rows, 2, 12))
    a[:, 0, 0:3] = [1.0, 2.0, 3.0]      # A1 acceleration in Gs
    a[:, 0, 6:9] = [0.1, 0.2, 0.3]      # its std
    a[:, 1, 3:6] = [0.01, 0.02, 0.03]   # G1 displacement in Gs
    a[:, 1, 9:12] = [0.001, 0.002, 0.003]
    a[:, 0, 0] += np.arange(rows)       # a visible trend over the rows
    return a


def test_estimate_history_beside_measured_in_the_sensor_axes():
    s = DashboardState()
    s.set_description(DESCRIPTION)
    s.add_estimated_table(10.0, _table())
    for i in range(4):
        s.add_response("accelerometer", "measured", "A1", 10.0 + 0.05 * i, (2.0, -1.0 - i, 3.0))
    h = s.history(span_s=10.0, sensor="accelerometer/A1")
    assert h["estimated_sensors"] == ["accelerometer/A1", "gnss/G1"]
    est = h["response"]["estimated"]
    assert est["t"] == pytest.approx([10.0, 10.05, 10.1, 10.15])
    # a_S = T^T a_Gs: x_S = a_Y, y_S = -a_X
    assert est["mean"][0] == pytest.approx([2.0] * 4)
    assert est["mean"][1] == pytest.approx([-1.0, -2.0, -3.0, -4.0])
    assert est["mean"][2] == pytest.approx([3.0] * 4)
    assert [c[0] for c in est["std"]] == pytest.approx([0.2, 0.1, 0.3])  # axis-aligned: the stds permute
    assert h["response"]["measured"]["mean"][1] == pytest.approx(est["mean"][1])
    g = s.history(span_s=10.0, sensor="gnss/G1")["response"]["estimated"]
    assert [c[-1] for c in g["mean"]] == pytest.approx([0.01, 0.02, 0.03])
    assert [c[-1] for c in g["std"]] == pytest.approx([0.001, 0.002, 0.003])


def test_estimate_table_before_the_description_is_held_then_applied():
    s = DashboardState()
    s.add_estimated_table(0.0, _table(2))
    s.set_description(DESCRIPTION)
    assert s.history(span_s=5.0, sensor="gnss/G1")["response"]["estimated"]["t"] == pytest.approx([0.0, 0.05])


def test_estimated_sensor_order_is_configurable():
    s = DashboardState(estimated_sensors=["G1"])
    s.set_description(DESCRIPTION)
    s.add_estimated_table(0.0, _table(1)[:, 1:])
    assert s.history(span_s=5.0)["estimated_sensors"] == ["gnss/G1"]


@pytest.mark.parametrize("table, match", [
    (np.zeros((3, 3, 12)), r"expected \(rows, 2 estimated sensors"),
    (np.zeros((3, 2, 6)), "12 fields"),
    (np.where(np.arange(12) == 4, np.nan, 0.0) * np.ones((2, 2, 12)), "non-finite"),
    (np.where(np.arange(12) == 7, -1.0, 0.0) * np.ones((2, 2, 12)), "negative standard deviation"),
])
def test_bad_estimate_tables_are_refused_and_named(table, match):
    s = DashboardState()
    s.set_description(DESCRIPTION)
    with pytest.raises(ValueError, match=match):
        s.add_estimated_table(0.0, table)
    assert s.history(span_s=5.0)["estimated_sensors"] == []


def _trend(**over) -> dict:
    doc = {"usable": True, "reason": "", "indicator": "damping", "variable": "U", "degree": 1, "level": 0.95,
           "U_cr_mps": 50.0, "U_lo_mps": 45.0, "U_hi_mps": None, "windows": 3, "U_data_max_mps": 30.0,
           "birge": 1.1, "U_mps": [10.0, 20.0, 30.0], "y": [0.04, 0.03, 0.02], "y_std": [0.002, 0.002, 0.003],
           "coef": [0.05, -0.001], "notes": [], "U_cr_predicted_mps": 55.0, "direction_from_deg": 270.0}
    doc.update(over)
    return doc


def test_trend_keeps_the_windows_and_samples_the_fit():
    s = DashboardState()
    s.set_flutter_trend(json.dumps(_trend()))
    tr = s.snapshot()["flutter_trend"]
    assert tr["U_mps"] == [10.0, 20.0, 30.0] and tr["y_std"] == [0.002, 0.002, 0.003]
    assert tr["U_cr_mps"] == 50.0 and tr["U_lo_mps"] == 45.0 and tr["U_hi_mps"] is None
    assert tr["U_cr_predicted_mps"] == 55.0
    u, y = np.array(tr["fit_U_mps"]), np.array(tr["fit_y"])
    assert u[0] == 0.0 and u[-1] == pytest.approx(1.1 * 55.0)
    np.testing.assert_allclose(y, 0.05 - 0.001 * u)
    # the fit crosses zero at the stated U_cr (independent: the root of the line)
    assert float(np.interp(0.0, -y, u)) == pytest.approx(50.0)
    json.dumps(s.snapshot(), allow_nan=False)
    assert tr["method"] == ""  # a document without a named regression
    s.set_flutter_trend(json.dumps(_trend(method="zw_line_u")))
    assert s.snapshot()["flutter_trend"]["method"] == "zw_line_u"  # the dashboard names the regression


def test_trend_in_U_squared():
    s = DashboardState()
    s.set_flutter_trend(json.dumps(_trend(variable="U2", coef=[0.05, -2e-5])))
    tr = s.snapshot()["flutter_trend"]
    np.testing.assert_allclose(tr["fit_y"], 0.05 - 2e-5 * np.array(tr["fit_U_mps"]) ** 2)


def test_unusable_trend_keeps_its_points_and_reason():
    s = DashboardState()
    s.set_flutter_trend(json.dumps(_trend(usable=False, reason="2 windows (need 4)", U_cr_mps=None,
                                          U_lo_mps=None, coef=[])))
    tr = s.snapshot()["flutter_trend"]
    assert not tr["usable"] and tr["reason"] == "2 windows (need 4)" and tr["fit_y"] == []
    assert len(tr["U_mps"]) == 3


@pytest.mark.parametrize("text, match", [
    ('{"U_mps": [NaN], "y": [0], "y_std": [1]}', "NaN is not allowed"),
    (json.dumps(_trend(y=[0.04, None, 0.02])), r"y\[1\] = None is not a finite number"),
    (json.dumps(_trend(y_std=[0.1])), "lengths 3, 3, 1"),
    (json.dumps(_trend(y_std=[0.1, -0.1, 0.1])), "y_std has a negative"),
    (json.dumps(_trend(U_cr_mps=-3.0)), "U_cr_mps = -3.0 is not a positive"),
    (json.dumps(_trend(U_lo_mps="fast")), "U_lo_mps = 'fast'"),
    (json.dumps(_trend(variable="V")), "variable 'V'"),
    ("{oops", "not JSON"),
    ("[1]", "JSON object"),
])
def test_bad_trend_documents_are_refused_and_named(text, match):
    s = DashboardState()
    s.set_flutter_trend(json.dumps(_trend()))
    with pytest.raises(ValueError, match=match):
        s.set_flutter_trend(text)
    assert s.snapshot()["flutter_trend"]["U_cr_mps"] == 50.0  # the last good one stays
    assert not math.isnan(s.snapshot()["flutter_trend"]["fit_y"][0])


def test_ros_messages_of_both_topics_feed_the_state_through_the_topic_table():
    """The path both sources take (ros_io and the zenoh raw decode): contract topic -> role -> state."""
    from skewwind_ros import msgs as sm
    from skewwind_ros.contract import ESTIMATED_SENSORS_TOPIC, FLUTTER_TREND_TOPIC, TABLES
    from skewwind_ros.dashboard.topics import apply_message, match_topic

    s = DashboardState()
    s.set_description(DESCRIPTION)
    spec, _ = match_topic(ESTIMATED_SENSORS_TOPIC, "sensor_msgs/msg/PointCloud2")
    assert spec.role == "estimated_table"
    apply_message(s, spec, "", sm.table_to_cloud(_table(3), TABLES[ESTIMATED_SENSORS_TOPIC].fields,
                                                 5_000_000_000, "bridge"))
    assert s.history(span_s=5.0, sensor="gnss/G1")["response"]["estimated"]["t"] == pytest.approx(
        [5.0, 5.05, 5.1])
    spec, _ = match_topic(FLUTTER_TREND_TOPIC, "std_msgs/msg/String")
    assert spec.role == "flutter_trend" and spec.latched
    apply_message(s, spec, "", sm.json_string(_trend()))
    assert s.snapshot()["flutter_trend"]["U_cr_mps"] == 50.0


def test_trend_is_a_zenoh_summary():
    from skewwind_ros.dashboard.zenoh_io import split_snapshot

    s = DashboardState()
    assert not any("flutter_trend" in k for k in split_snapshot("b1", s.snapshot()))
    s.set_flutter_trend(json.dumps(_trend()))
    out = split_snapshot("b1", s.snapshot())
    assert out["skewwind/b1/summary/flutter_trend"]["U_mps"] == [10.0, 20.0, 30.0]


@pytest.mark.parametrize("indicator, variable, degree, slope", [
    ("damping", "U", 1, 0.02 / 50.0),        # falls linearly to zero at 50 m/s
    ("damping", "U", 1, 1e-6),               # nearly flat: no bounded interval (U_hi unbounded)
    ("zw", "U", 2, None),                     # the coupled-pair indicator, quadratic in U
])
def test_the_flutter_monitors_trend_document_is_what_the_state_reads(indicator, variable, degree, slope):
    """flutter.measured.extrapolate -> MeasuredMargin.to_dict -> flutter_monitor's JSON (null for non-finite)
    -> DashboardState: every window and the fit survive; the fit is zero at the stated U_cr."""
    from skewwind_ros import msgs as sm
    from skewwind_ros.flutter.measured import extrapolate
    from skewwind_ros.nodes.flutter_monitor import _finite_or_none

    rng = np.random.default_rng(3)
    U = np.linspace(10.0, 30.0, 12)
    y = 1e4 * (1.0 - (U / 55.0) ** 2) if slope is None else 0.02 - slope * U
    sd = 0.02 * np.abs(y).max() * np.ones_like(U)
    r = extrapolate(U, y + sd * rng.standard_normal(U.size), sd, indicator=indicator, variable=variable,
                    degree=degree)
    doc = {**r.to_dict(), "U_cr_predicted_mps": math.inf, "direction_from_deg": None}
    s = DashboardState()
    s.set_flutter_trend(sm.json_string(_finite_or_none(doc)).data)
    tr = s.snapshot()["flutter_trend"]
    assert tr["U_mps"] == pytest.approx(U.tolist()) and len(tr["y"]) == len(tr["y_std"]) == 12
    assert tr["U_cr_predicted_mps"] is None and tr["usable"] == r.usable
    np.testing.assert_allclose(tr["fit_y"], np.polynomial.polynomial.polyval(np.array(tr["fit_U_mps"]),
                                                                            r.coef), rtol=1e-12)
    if tr["U_cr_mps"] is not None:
        assert float(np.polynomial.polynomial.polyval(tr["U_cr_mps"], r.coef)) == pytest.approx(
            0.0, abs=1e-6 * np.abs(y).max())
    if not math.isfinite(r.U_hi):
        assert tr["U_hi_mps"] is None
