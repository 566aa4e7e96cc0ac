"""The state_estimator node as a process: twin-generated Imu and GNSS samples in, estimated response tables
with standard deviations out, a sensor that goes silent named and left out, the model re-solved at the
anemometers' mean wind (every process cleaned up)."""

from __future__ import annotations

from pathlib import Path
import sys

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "twin"))

from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised  # noqa: E402

N_STEPS, SILENT_FROM = 600, 300  # 30 s at 20 Hz; A4 stops at 15 s


def _twin_samples(cfg_path):
    from skewwind_ros.twin import Twin, load_twin_config

    cfg = load_twin_config(cfg_path).replace(duration=N_STEPS * 0.05 + 20.0, spinup=20.0)
    tw = Twin(cfg, with_flutter=False)
    acc, dis, k = [], [], 0
    while k < cfg.n_steps:
        n = min(tw.block, cfg.n_steps - k)
        _a, _w, o, _f = tw.advance(n)
        acc.append(o.sensor_accel_local)
        dis.append(o.sensors[..., 3:])
        k += n
    sl = slice(cfg.n_spinup, cfg.n_spinup + N_STEPS)
    return tw.layout, np.concatenate(acc)[sl], np.concatenate(dis)[sl]


@pytest.mark.timeout(300)
def test_state_estimator_node_publishes_estimates_and_names_a_dead_sensor(ros_env, tmp_path):
    from skewwind_ros import msgs
    from skewwind_ros.contract import (
        DIAGNOSTICS_TOPIC,
        ESTIMATED_NODES_TOPIC,
        ESTIMATED_SENSORS_TOPIC,
        TABLES,
        sensor_topic,
    )
    from skewwind_ros.msgs import DiagnosticArray, Imu, PointCloud2, PointStamped, Vector3Stamped, qos

    cfg_path = small_config(tmp_path)
    L, acc, dis = _twin_samples(cfg_path)
    args = node_args(cfg_path, mode="lockstep", dead_after_s=1.0, late_s=0.5, nis_window_s=5.0,
                     nodes_every=10, virtual_sensors="mid@2500.0,edge@1000.0@14.0@0.0", wind_window_s=5.0)
    with supervised([{"name": "state_estimator", "node": "state_estimator", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        est, nodes, diags = [], [], []
        node.create_subscription(PointCloud2, ESTIMATED_SENSORS_TOPIC, est.append, qos.LOCKSTEP)
        node.create_subscription(PointCloud2, ESTIMATED_NODES_TOPIC, nodes.append, qos.LOCKSTEP)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, diags.append, qos.RELIABLE)
        pubs = {s.id: node.create_publisher(Imu if s.kind == "accelerometer" else PointStamped,
                                            sensor_topic(s.kind, s.id), qos.LOCKSTEP) for s in L.sensors}
        wpubs = [node.create_publisher(Vector3Stamped, sensor_topic("anemometer", a.id), qos.LOCKSTEP)
                 for a in L.anemometers]
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in [*pubs.values(), *wpubs]),
                          120.0), log.getvalue()
        t0 = 10**12
        for k in range(N_STEPS):
            t_ns = t0 + k * 50_000_000
            for j, s in enumerate(L.sensors):
                if s.id == "A4" and k >= SILENT_FROM:
                    continue
                m = msgs.imu_from_accel(acc[k, j], t_ns, s.id) if s.kind == "accelerometer" else \
                    msgs.point_stamped(dis[k, j], t_ns, "bridge")
                pubs[s.id].publish(m)
            for w in wpubs:  # the measured mean wind: 20 m/s from the west (the config's is 30 m/s)
                w.publish(msgs.vector3_stamped([20.0, 0.0, 0.0], t_ns, "enu"))
            if k % 20 == 0:
                ex.spin_once(timeout_sec=0.0)

        def named_dead():
            return any(s.name == "skewwind/state_estimator/sensors" and "A4/x" in s.message
                       and "dead" in s.message for d in diags for s in d.status)

        def rows():
            return sum(m.height for m in est)

        def resolved():  # the model re-solved at the measured mean wind, in its worker thread
            return any(s.name == "skewwind/state_estimator/model" and "mean wind 20.0 m/s from 270.0 deg"
                       in s.message for d in diags for s in d.status)

        ok = spin_until(ex, lambda: rows() >= N_STEPS - 40 and nodes and named_dead() and resolved(), 150.0)
        assert ok, f"{rows()} rows, {len(nodes)} node tables\n{log.getvalue()[-3000:]}"
        assert sup.procs["state_estimator"].popen.poll() is None
    fields = TABLES[ESTIMATED_SENSORS_TOPIC].fields
    tabs = [msgs.cloud_to_table(m, fields, width=2, frame_id="bridge") for m in est]
    allrows = np.concatenate(tabs)
    assert np.all(np.isfinite(allrows)) and np.all(allrows[..., 6:] > 0)  # estimates and their std
    assert np.abs(allrows[..., :6]).max() < 100.0
    nt = msgs.cloud_to_table(nodes[-1], TABLES[ESTIMATED_NODES_TOPIC].fields, width=L.n_nodes,
                             frame_id="bridge")
    assert nt.shape == (1, L.n_nodes, 12) and np.all(nt[0, 1:-1, 6:9] > 0)
