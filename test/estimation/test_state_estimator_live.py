"""The state_estimator node off the critical path of its Riccati solutions: it comes up at once and says on
/diagnostics that the filter is being prepared, keeps the samples that arrive meanwhile and estimates every
one of them once the gain is ready; a re-solve for a new mean wind runs in the background while the old gain
goes on estimating, then is swapped in (counts, never sleeps or wall-clock limits).

The solver process's result is held back by the test (``BackgroundCall.poll`` answers "not done" until the
test opens its gate), so "the solve takes long" does not depend on the machine's speed."""

from __future__ import annotations

from pathlib import Path
import sys
import threading

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "twin"))

from twin_ros_helpers import ros_node, small_config, spin_until  # noqa: E402

MODEL = "skewwind/state_estimator/model"


@pytest.mark.timeout(600)
def test_node_is_up_while_the_filter_is_prepared_and_estimates_every_sample_through_a_resolve(
        ros_env, tmp_path, monkeypatch):
    from rclpy.parameter import Parameter

    from skewwind_ros import msgs
    from skewwind_ros.contract import DIAGNOSTICS_TOPIC, ESTIMATED_SENSORS_TOPIC, TABLES, sensor_topic
    from skewwind_ros.estimation import background
    from skewwind_ros.msgs import DiagnosticArray, Imu, PointCloud2, PointStamped, Vector3Stamped, qos
    from skewwind_ros.nodes.state_estimator import StateEstimatorNode

    gate = threading.Event()  # closed: the solver's result is not taken (a solve that takes long)
    real_poll = background.BackgroundCall.poll
    monkeypatch.setattr(background.BackgroundCall, "poll", lambda self: gate.is_set() and real_poll(self))
    cfg_path = small_config(tmp_path)
    over = {"mode": "lockstep", "config": str(cfg_path), "nis_window_s": 5.0, "wind_window_s": 2.0,
            "flush_period_s": 0.05, "diagnostics_period_s": 0.2}
    with ros_node(ros_env) as (node, ex):
        est_node = StateEstimatorNode(None, context=node.context,
                                      parameter_overrides=[Parameter(k, value=v) for k, v in over.items()])
        ex.add_node(est_node)
        try:
            est, model_msgs = [], []
            node.create_subscription(PointCloud2, ESTIMATED_SENSORS_TOPIC, est.append, qos.LOCKSTEP)

            def on_diag(d):
                model_msgs.extend((s.level, s.message) for s in d.status if s.name == MODEL)

            node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos.RELIABLE)
            L = est_node.layout
            pubs = {s.id: node.create_publisher(Imu if s.kind == "accelerometer" else PointStamped,
                                                sensor_topic(s.kind, s.id), qos.LOCKSTEP) for s in L.sensors
                    if s.id in {x.id for x in est_node.sensors}}
            wpubs = [node.create_publisher(Vector3Stamped, sensor_topic("anemometer", a.id), qos.LOCKSTEP)
                     for a in L.anemometers]
            rng = np.random.default_rng(0)
            k_next = [0]

            def publish(n: int, wind=None) -> None:
                for _ in range(n):
                    t_ns = 10**12 + k_next[0] * 50_000_000
                    k_next[0] += 1
                    for s in est_node.sensors:
                        if s.kind == "accelerometer":
                            pubs[s.id].publish(msgs.imu_from_accel(rng.normal(0, 0.01, 3), t_ns, s.id))
                        else:
                            pubs[s.id].publish(msgs.point_stamped(rng.normal(0, 0.05, 3), t_ns, "bridge"))
                    for w in wpubs if wind is not None else ():
                        w.publish(msgs.vector3_stamped(wind, t_ns, "enu"))
                    ex.spin_once(timeout_sec=0.0)

            def rows() -> int:
                return sum(m.height for m in est)

            def seen(level: bytes, text: str) -> bool:
                return any(lv == level and text in m for lv, m in model_msgs)

            # 1. up at once: diagnostics while the filter is prepared (more than one: the executor runs)
            assert spin_until(ex, lambda: len([1 for lv, m in model_msgs if lv == msgs.WARN
                                               and "preparing the filter" in m]) >= 3, 240.0), model_msgs
            assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in [*pubs.values(),
                                                                                      *wpubs]), 120.0)
            # 2. samples while there is no gain: kept, counted, not estimated yet
            n1 = 60
            publish(n1)
            assert spin_until(ex, lambda: seen(msgs.WARN, f"{n1} samples waiting"), 240.0), model_msgs[-3:]
            assert rows() == 0
            preparing = [m for lv, m in model_msgs if "preparing the filter" in m]
            assert len({m.split(" s so far")[0] for m in preparing}) >= 2  # the time so far advances
            # 3. the gain is ready: every waiting sample estimated, none twice
            gate.set()
            assert spin_until(ex, lambda: rows() >= n1 and seen(msgs.OK, "Riccati solved"), 300.0), \
                (rows(), model_msgs[-3:])
            assert rows() == n1
            # 4. a new mean wind (20 m/s from the west; the config's is 30): the re-solve is held, the old
            #    gain estimates every sample meanwhile
            gate.clear()
            n2 = 80
            publish(n2, wind=[20.0, 0.0, 0.0])
            assert spin_until(ex, lambda: rows() >= n1 + n2 and seen(msgs.OK, "re-solving for 20.0 m/s"),
                              300.0), (rows(), model_msgs[-3:])
            assert est_node._solver is not None and "30.0 m/s" in est_node.health.items["model"][1]
            # 5. the re-solve is swapped in; estimating goes on with it
            gate.set()
            assert spin_until(ex, lambda: seen(msgs.OK, "mean wind 20.0 m/s from 270.0 deg: 20 modes, "
                                               "Riccati solved"), 300.0), model_msgs[-3:]
            n3 = 40
            publish(n3, wind=[20.0, 0.0, 0.0])
            assert spin_until(ex, lambda: rows() >= n1 + n2 + n3, 300.0), rows()
            assert rows() == n1 + n2 + n3
            assert est_node.model_wind == (20.0, 270.0)
            assert est_node.health.dropped.get("input", {}) == {}
            assert est_node.health.level("state") in ("", "OK")
        finally:
            ex.remove_node(est_node)
            est_node.close()
            est_node.destroy_node()
    fields = TABLES[ESTIMATED_SENSORS_TOPIC].fields
    table = np.concatenate([msgs.cloud_to_table(m, fields, width=len(est_node.virtual), frame_id="bridge")
                            for m in est])
    assert table.shape[0] == n1 + n2 + n3
    assert np.all(np.isfinite(table)) and np.all(table[..., 6:] > 0)
    stamps = np.concatenate([msgs.ns_from_stamp(m.header.stamp) + 50_000_000 * np.arange(m.height)
                             for m in est])
    assert np.array_equal(stamps, 10**12 + 50_000_000 * np.arange(n1 + n2 + n3))  # each sample once, in order
