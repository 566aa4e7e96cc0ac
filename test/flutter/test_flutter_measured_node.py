"""The flutter_monitor node's measured margin as a process: OMA window documents in (as the modal
tracker publishes them), the measured U_cr beside the predicted one out, a disagreement diagnostic that clears
by itself once newer windows agree (every process cleaned up by the helpers, even on failure)."""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "twin"))

from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised  # noqa: E402

MODE = 3  # the model mode index the synthetic windows are paired with


def _doc(k: int, U: float, zeta: float, d_from: float) -> dict:
    return {"window": k, "t_start_s": 600.0 * k, "t_end_s": 600.0 * (k + 1),
            "wind": {"U_mps": U, "direction_from_deg": d_from, "samples": 100},
            "modes": [{"f_hz": 0.4, "f_std_hz": 0.001, "zeta": zeta, "zeta_std": 0.0005,
                       "model": {"mode": MODE}},
                      {"f_hz": 0.9, "f_std_hz": 0.001, "zeta": 0.01, "zeta_std": 0.001, "model": None}]}


@pytest.mark.timeout(300)
def test_flutter_monitor_publishes_the_measured_margin_and_its_disagreement(ros_env, tmp_path):
    from std_msgs.msg import Float64MultiArray

    from skewwind_ros import msgs
    from skewwind_ros.contract import (
        DIAGNOSTICS_TOPIC,
        FLUTTER_MEASURED_TOPIC,
        FLUTTER_TREND_TOPIC,
        MODAL_MODES_TOPIC,
    )
    from skewwind_ros.msgs import DiagnosticArray, String, qos
    from skewwind_ros.twin import FlutterStage, build_layout
    from skewwind_ros.twin.config import load_twin_config
    from skewwind_ros.twin.flutter_stage import MEASURED_FIELDS, MeasuredStage

    cfg_path = small_config(tmp_path, flutter={"measured_method": "damping_line_u"})  # one critical mode
    cfg = load_twin_config(cfg_path)
    stage = FlutterStage(cfg, build_layout(cfg))  # the node's polar (cached on disk, shared)
    ms = MeasuredStage(stage, [MODE])
    dirs = np.arange(0.0, 360.0, 10.0)
    U_pred = np.array([ms.predicted(math.radians(d)) for d in dirs])
    d_from = float(dirs[np.argmin(U_pred)])
    Up = float(U_pred.min())
    assert math.isfinite(Up)
    args = node_args(cfg_path, mode="lockstep", measured_modes=f"'{MODE}'", measured_max_windows=10)
    with supervised([{"name": "flutter_monitor", "node": "flutter_monitor", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        meas, diags = [], []
        node.create_subscription(Float64MultiArray, FLUTTER_MEASURED_TOPIC, meas.append, qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        trend = []
        node.create_subscription(String, FLUTTER_TREND_TOPIC, trend.append, qos.LATCHED)
        pub = node.create_publisher(String, MODAL_MODES_TOPIC, qos.LOCKSTEP)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 150.0), log.getvalue()[-3000:]

        def item(name, level=None, text=""):
            return any(s.name == f"skewwind/flutter_monitor/{name}" and (level is None or s.level == level)
                       and text in s.message for d in diags for s in d.status)

        pub.publish(String(data="{not json"))  # a broken document: dropped and named
        # phase 1: damping falling to zero at 60 % of the prediction (the model is wrong)
        k = 0
        for U in np.linspace(10.0, 35.0, 10):
            pub.publish(msgs.json_string(_doc(k, float(U), 0.02 * (1 - U / (0.6 * Up)), d_from)))
            k += 1
        ok = spin_until(ex, lambda: len(meas) >= 5 and item("measured", msgs.WARN, "disagree")
                        and item("measured", msgs.WARN, ", damping_line_u)")  # the configured regression
                        and item("modal", msgs.WARN, "dropped"), 120.0)
        assert ok, f"{len(meas)} measured\n{log.getvalue()[-3000:]}"
        last = dict(zip(MEASURED_FIELDS, meas[-1].data))
        assert meas[-1].layout.dim[0].label == ",".join(MEASURED_FIELDS)
        assert last["U_cr_mps"] == pytest.approx(0.6 * Up, rel=1e-3) and last["agree"] == 0.0
        assert last["U_cr_predicted_mps"] == pytest.approx(Up, rel=1e-9)
        assert last["direction_from_deg"] == pytest.approx(d_from)
        # phase 2: newer windows agree with the prediction; the history (10 windows) slides: it clears
        for U in np.linspace(15.0, 40.0, 10):
            pub.publish(msgs.json_string(_doc(k, float(U), 0.02 * (1 - U / Up), d_from)))
            k += 1
        ok = spin_until(ex, lambda: abs(meas[-1].data[0] / Up - 1) < 1e-3 and meas[-1].data[-1] == 1.0
                        and any(s.name == "skewwind/flutter_monitor/measured" and s.level == msgs.OK
                                and "agree" in s.message and "disagree" not in s.message
                                for d in diags[-5:] for s in d.status), 120.0)
        assert ok, f"{len(meas)} measured\n{log.getvalue()[-3000:]}"
        assert spin_until(ex, lambda: trend and json.loads(trend[-1].data)["windows"] == 10
                          and json.loads(trend[-1].data)["U_cr_mps"] is not None
                          and abs(json.loads(trend[-1].data)["U_cr_mps"] / Up - 1) < 1e-3, 60.0)
        assert sup.procs["flutter_monitor"].popen.poll() is None

    def strict(text):  # the trend document: JSON without NaN/Infinity
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the trend document"))

    docs = [strict(m.data) for m in trend]
    tr = docs[-1]
    assert len(tr["U_mps"]) == len(tr["y"]) == len(tr["y_std"]) == 10 and tr["usable"]
    assert tr["U_cr_predicted_mps"] == pytest.approx(Up, rel=1e-9)
    assert tr["direction_from_deg"] == pytest.approx(d_from)
    assert tr["U_lo_mps"] <= tr["U_cr_mps"] and (tr["U_hi_mps"] is None or tr["U_hi_mps"] >= tr["U_cr_mps"])
    last = dict(zip(MEASURED_FIELDS, meas[-1].data))
    assert last["U_cr_mps"] == pytest.approx(Up, rel=1e-3) and last["windows"] == 10
    assert all(np.all(np.isfinite(m.data)) for m in meas)
