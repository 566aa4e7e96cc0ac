"""The modal_tracker node as a process: synthetic Imu samples of known modes in, windows of identified modes,
tracks and drift statuses out (every process cleaned up by the helpers, even on failure)."""

from __future__ import annotations

import json
from pathlib import Path
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "twin"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from test_tracker import FS, record  # noqa: E402
from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised  # noqa: E402


@pytest.mark.timeout(240)
def test_modal_tracker_node_publishes_modes_tracks_and_drift(ros_env, tmp_path):
    from skewwind_ros import msgs
    from skewwind_ros.contract import (
        DIAGNOSTICS_TOPIC,
        MODAL_DRIFT_TOPIC,
        MODAL_MODES_TOPIC,
        MODAL_TRACKS_TOPIC,
        sensor_topic,
    )
    from skewwind_ros.msgs import DiagnosticArray, Imu, String, Vector3Stamped, qos

    cfg_path = small_config(tmp_path)
    # wind_wait_s: windows wait for wind up to 100 s of stream past their closing (more than the record)
    args = node_args(cfg_path, mode="lockstep", sensors="T1,T2,T3", axes="z", sample_rate_hz=FS,
                     window_s=100.0, hop_s=25.0, late_s=1.0, f_min_hz=0.5, f_max_hz=4.0, segments=3,
                     max_order=30, pair_with_model="false", wind_wait_s=100.0)
    t, y = record(160.0, seed=5)
    t0 = 1000.0
    with supervised([{"name": "modal_tracker", "node": "modal_tracker", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        modes, tracks, drift, diags = [], [], [], []
        node.create_subscription(String, MODAL_MODES_TOPIC, modes.append, qos.LOCKSTEP)
        node.create_subscription(String, MODAL_TRACKS_TOPIC, tracks.append, qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, MODAL_DRIFT_TOPIC, drift.append, qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        pubs = [node.create_publisher(Imu, sensor_topic("accelerometer", s), qos.LOCKSTEP)
                for s in ("T1", "T2", "T3")]
        wpub = node.create_publisher(Vector3Stamped, sensor_topic("anemometer", "W1"), qos.LOCKSTEP)
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs)
                          and wpub.get_subscription_count() >= 1, 90.0), log.getvalue()
        for k in range(len(t)):
            t_ns = int(round((t0 + t[k]) * 1e9))
            for j, p in enumerate(pubs):
                a = 1e6 if (k, j) == (100, 0) else y[k, j]  # one absurd sample: a gap, named
                p.publish(msgs.imu_from_accel([0.0, 0.0, a], t_ns, f"T{j + 1}"))
            if k % 50 == 0:
                ex.spin_once(timeout_sec=0.0)

        def samples_in():  # the node's count of the samples it took in (3 sensors): none lost
            vals = [msgs.diagnostic_values(s) for d in diags for s in d.status
                    if s.name == "skewwind/modal_tracker/stream"]
            return int(vals[-1]["samples"]) if vals else 0

        # the wind comes only after the tracker has taken in every acceleration (the delivery order that
        # left windows without wind): the windows wait for it
        assert spin_until(ex, lambda: samples_in() == 3 * len(t), 120.0), log.getvalue()[-3000:]
        assert modes == []
        for k in range(0, len(t), 10):
            t_ns = int(round((t0 + t[k]) * 1e9))
            wpub.publish(msgs.vector3_stamped([0.0, -12.0, 0.0], t_ns, "enu"))  # from the north
            if k % 50 == 0:
                ex.spin_once(timeout_sec=0.0)

        def window_item():
            return any(s.name == "skewwind/modal_tracker/window" and "window 2" in s.message
                       for d in diags for s in d.status)

        def gate_item():
            return any(s.name == "skewwind/modal_tracker/input" and "beyond the gate" in s.message
                       for d in diags for s in d.status)

        ok = spin_until(ex, lambda: len(modes) >= 3 and len(tracks) >= 3 and len(drift) >= 3
                        and window_item() and gate_item() and samples_in() == 3 * len(t), 120.0)
        assert ok, f"{len(modes)} windows, {samples_in()} samples\n{log.getvalue()[-3000:]}"
        assert sup.procs["modal_tracker"].popen.poll() is None
    wins = [json.loads(m.data) for m in modes]
    assert [w["window"] for w in wins] == [0, 1, 2]
    assert wins[0]["t_start_s"] == pytest.approx(t0)
    for w in wins:
        assert w["channels"] == ["T1/z", "T2/z", "T3/z"]
        f = sorted(m["f_hz"] for m in w["modes"])  # 100 s windows: zeta w T = 13, both modes not assured
        assert f and all(min(abs(x / f0 - 1) for f0 in (1.0, 2.3)) < 0.02 for x in f), f
        assert w["wind"]["U_mps"] == pytest.approx(12.0)
        assert w["wind"]["direction_from_deg"] == pytest.approx(0.0, abs=1e-6)
    last = json.loads(tracks[-1].data)
    assert any(tr["windows"] == 3 for tr in last["tracks"])
    assert drift[-1].status and all(s.level == msgs.OK for s in drift[-1].status)
    assert not any(s.name == "skewwind/modal_tracker/wind" and s.level != msgs.OK for d in diags
                   for s in d.status)  # every window had all its wind


def test_imu_rows_read_what_rclpy_serializes():
    """The in-place CDR reader against rclpy's deserialization: stamps, accelerations, the covariance
    diagonal (an unmeasured axis), frame ids of every length; bytes it cannot read are named, not misread."""
    import numpy as np
    from rclpy.serialization import serialize_message

    from skewwind_ros import msgs
    from skewwind_ros.nodes.modal_tracker import imu_rows

    datas, truth = [], []
    for k in range(40):
        m = msgs.imu_from_accel([0.1 * k, -1.5, 9.81 + k], 1_700_000_000 * 10**9 + 123_456_789 * k,
                                "s" * (1 + k % 13))
        if k == 7:
            m.linear_acceleration_covariance[4] = -1.0
        datas.append(serialize_message(m))
        truth.append((msgs.ns_from_stamp(m.header.stamp), msgs.accel_from_imu(m),
                      np.asarray(m.linear_acceleration_covariance)[[0, 4, 8]]))
    datas.insert(5, b"\x01\x00" + datas[0][2:])   # big-endian encapsulation
    datas.insert(9, datas[3][:-8])                 # truncated
    t, a, c, bad = imu_rows(datas)
    assert sorted(bad) == [5, 9]
    good = [k for k in range(len(datas)) if k not in (5, 9)]
    np.testing.assert_array_equal(t[good], [x[0] for x in truth])
    np.testing.assert_array_equal(a[good], [x[1] for x in truth])
    np.testing.assert_array_equal(c[good], [x[2] for x in truth])
    assert c[good][7, 1] == -1.0


class _Health:
    def __init__(self):
        self.drops, self.faults = [], []

    def drop(self, item, topic, stamp, reason, kind, values=None, error=False):
        self.drops.append((stamp, kind))

    def fault(self, item, message, values=None, error=False):
        self.faults.append(message)


def test_guard_batch_is_the_guard_stamp_by_stamp():
    """The vectorised stamp check accepts and names exactly what StampGuard.accept does one by one: in-order
    runs, duplicates, out-of-order stamps, a future jump, a restart at 0, with and without a clock."""
    import numpy as np

    from skewwind_ros.nodes.modal_tracker import guard_batch
    from skewwind_ros.nodes.stamps import StampGuard

    s = 10**9
    cases = [np.arange(1, 50) * s // 10, np.array([5, 6, 6, 7, 4, 8]) * s, np.array([1, 2, 500, 3, 4]) * s,
             np.array([7, 8, 0, 1, 2]) * s, np.array([900]) * s]
    for now in (None, 0, 3 * s, 1000 * s):
        ga, gb = StampGuard("/a", 1.0), StampGuard("/a", 1.0)
        ha, hb = _Health(), _Health()
        for t in cases:
            mask = guard_batch(ga, t, ha, "input", now)
            ref = [gb.accept(int(x), hb, "input", now) for x in t]
            assert mask.tolist() == ref, (now, t)
            assert ga.last == gb.last and ha.drops == hb.drops and ha.faults == hb.faults


@pytest.mark.timeout(240)
def test_modal_tracker_node_on_the_predicted_sensor_table(ros_env, tmp_path):
    """input predicted: the structure node's batched table (one message per 10 steps) in, the same modes out,
    every sample counted."""
    import numpy as np

    from skewwind_ros import msgs
    from skewwind_ros.contract import DIAGNOSTICS_TOPIC, MODAL_MODES_TOPIC, SENSORS_TOPIC, TABLES
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, String, qos
    from skewwind_ros.twin import build_layout, load_twin_config

    cfg_path = small_config(tmp_path, sample_rate_hz=FS)
    layout = build_layout(load_twin_config(cfg_path))
    acc = [k for k, s in enumerate(layout.sensors) if s.kind == "accelerometer"][:3]
    ids = [layout.sensors[k].id for k in acc]
    # no anemometer publishes here: the windows wait 1 s of stream for the wind, then go without and say so
    args = node_args(cfg_path, mode="lockstep", input="predicted", sensors=",".join(ids), axes="z",
                     window_s=100.0, hop_s=25.0, late_s=1.0, f_min_hz=0.5, f_max_hz=4.0, segments=3,
                     max_order=30, pair_with_model="false", wind_wait_s=1.0)
    t, y = record(160.0, seed=5)
    t0_ns = 1000 * 10**9
    tab = np.zeros((len(t), len(layout.sensors), 6))
    tab[:, acc, 2] = y
    with supervised([{"name": "modal_tracker", "node": "modal_tracker", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        modes, diags = [], []
        node.create_subscription(String, MODAL_MODES_TOPIC, modes.append, qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        pub = node.create_publisher(PointCloud2, SENSORS_TOPIC, qos.LOCKSTEP)
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 90.0), log.getvalue()
        dt_ns = int(round(1e9 / FS))
        for k in range(0, len(t), 10):
            pub.publish(msgs.table_to_cloud(tab[k:k + 10], TABLES[SENSORS_TOPIC].fields, t0_ns + k * dt_ns,
                                            "bridge"))
            ex.spin_once(timeout_sec=0.0)

        def samples_in():
            vals = [msgs.diagnostic_values(s) for d in diags for s in d.status
                    if s.name == "skewwind/modal_tracker/stream"]
            return int(vals[-1]["samples"]) if vals else 0

        def wind_item():
            return any(s.name == "skewwind/modal_tracker/wind" and s.level == msgs.WARN
                       and "no anemometer sample" in s.message for d in diags for s in d.status)

        ok = spin_until(ex, lambda: len(modes) >= 3 and samples_in() == 3 * len(t) and wind_item(), 120.0)
        assert ok, f"{len(modes)} windows, {samples_in()} samples\n{log.getvalue()[-3000:]}"
    wins = [json.loads(m.data) for m in modes]
    assert all(w["wind"] is None and any("no anemometer sample" in d for d in w["diagnostics"])
               for w in wins)
    assert [w["window"] for w in wins[:3]] == [0, 1, 2]
    assert wins[0]["t_start_s"] == pytest.approx(1000.0)
    for w in wins[:3]:
        assert w["channels"] == [f"{s}/z" for s in ids]
        f = sorted(m["f_hz"] for m in w["modes"])
        assert f and all(min(abs(x / f0 - 1) for f0 in (1.0, 2.3)) < 0.02 for x in f), f


def test_bytes_the_reader_refuses_are_deserialized_in_their_place():
    """A message the in-place reader refuses (here a nanosecond field >= 1e9) is deserialized by rclpy and
    keeps its place in the arrival order (the stamp check's order); unreadable bytes are dropped and named."""
    from types import SimpleNamespace

    from rclpy.serialization import serialize_message

    from skewwind_ros import msgs
    from skewwind_ros.contract import sensor_topic
    from skewwind_ros.nodes.modal_tracker import ModalTrackerNode
    from skewwind_ros.nodes.stamps import StampGuard

    odd = msgs.imu_from_accel([0.0, 0.0, 2.0], 1_000_000_000, "T1")
    odd.header.stamp.nanosec = 1_500_000_000
    datas = [serialize_message(msgs.imu_from_accel([0.0, 0.0, 1.0], 1_000_000_000, "T1")),
             serialize_message(odd),
             serialize_message(msgs.imu_from_accel([0.0, 0.0, 3.0], 3_000_000_000, "T1")),
             b"\x00\x01\x00\x00\x07"]
    health = _Health()
    node = SimpleNamespace(_raw=[list(datas)], _objs=[[]], deserialized=0, health=health,
                           _stamp_guards=[StampGuard(sensor_topic("accelerometer", "T1"))])
    t, a, _c = ModalTrackerNode._take(node, 0)
    assert t.tolist() == [1_000_000_000, 2_500_000_000, 3_000_000_000]
    assert a[:, 2].tolist() == [1.0, 2.0, 3.0]
    assert node.deserialized == 2 and [k for _s, k in health.drops] == ["layout"]
    assert node._raw == [[]]
