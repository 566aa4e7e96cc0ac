"""Real node processes driven in lockstep: published predictions equal the in-process computation exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised

from skewwind_ros.contract import (
    DESCRIPTION_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    SENSORS_TOPIC,
    sensor_topic,
)

pytestmark = pytest.mark.ros


def _run_pipeline(ros_env, tmp_path, cfg_path, n_total, aero_mode, composed=False):
    from skewwind_ros import msgs
    from skewwind_ros.msgs import DiagnosticArray, Imu, PointCloud2, String, qos
    from skewwind_ros.nodes.lockstep import Readiness
    from skewwind_ros.nodes.parameters import node_defaults

    common = node_args(cfg_path, aero_mode=aero_mode)
    nodes = [
        {"name": "structure", "node": "structure", "args": common},
        {"name": "aero_forces", "node": "aero_forces", "args": common},
        {"name": "flutter_monitor", "node": "flutter_monitor", "args": common},
        {"name": "anemometer", "node": "anemometer",
         "args": common + ["-p", "expected_nodes:=[aero_forces,structure,flutter_monitor,collector]",
                           "-p", "gap_timeout_s:=60.0"]},
    ]
    if composed:  # the four nodes in one process, one executor
        nodes = [{"name": "twin", "cmd": ["python", "-m", "skewwind_ros.nodes.composed", "--ros-args",
                                          *common, "-p", "anemometer:expected_nodes:="
                                          "[aero_forces,structure,flutter_monitor,collector]"]}]
    got = {"sensors": {}, "imu": {}, "flutter": [], "desc": []}
    with supervised(nodes, ros_env, tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        S = qos.LOCKSTEP

        def on_sensors(m):
            got["sensors"][msgs.ns_from_stamp(m.header.stamp)] = msgs.cloud_to_table(m)

        node.create_subscription(PointCloud2, SENSORS_TOPIC, on_sensors, S)
        node.create_subscription(Imu, sensor_topic("accelerometer", "A2W", predicted=True),
                                 lambda m: got["imu"].__setitem__(msgs.ns_from_stamp(m.header.stamp),
                                                                  msgs.accel_from_imu(m)), S)
        node.create_subscription(DiagnosticArray, FLUTTER_STATUS_TOPIC,
                                 lambda m: got["flutter"].append(m), S)
        node.create_subscription(String, DESCRIPTION_TOPIC, lambda m: got["desc"].append(m),
                                 qos.LATCHED_READERS)
        subs = list(node.subscriptions)
        Readiness(node, lambda: all(s.get_publisher_count() >= 1 for s in subs[:3]))
        ok = spin_until(ex, lambda: sum(v.shape[0] for v in got["sensors"].values()) >= n_total, 120.0)
        every = node_defaults("structure")["per_sample_decimation"]
        # the Imu topic, the description and the flutter statuses (one per simulated second, from the
        # monitor's background solver: under load they may trail the last prediction table), by count
        spin_until(ex, lambda: len(got["imu"]) >= n_total // every and len(got["desc"]) > 0
                   and len(got["flutter"]) >= n_total // 20, 60.0)
        assert ok, "pipeline did not deliver all steps:\n" + log.getvalue()[-4000:]
        got["log"] = log.getvalue()[-4000:]  # for the messages below (a CI run once got no flutter status)
    return got


@pytest.mark.timeout(240)
@pytest.mark.parametrize(("aero_mode", "composed"), [("linear", False), ("nonlinear", False),
                                                     ("linear", True), ("nonlinear", True)])
def test_lockstep_nodes_equal_in_process_twin(ros_env, tmp_path, aero_mode, composed):
    from skewwind_ros.nodes.parameters import node_defaults
    from skewwind_ros.twin import Twin, load_twin_config

    n_total = 100 if aero_mode == "nonlinear" else 200
    cfg_path = small_config(tmp_path, duration_s=n_total / 20.0)
    got = _run_pipeline(ros_env, tmp_path, cfg_path, n_total, aero_mode, composed)

    cfg = load_twin_config(cfg_path).replace(aero_mode=aero_mode)
    twin = Twin(cfg)
    ref = twin.run(n_total)
    keys = sorted(got["sensors"])
    pub = np.concatenate([got["sensors"][k] for k in keys])
    assert keys[0] == 0 and pub.shape == ref.sensors.shape
    assert np.all(np.isfinite(pub))
    assert np.array_equal(pub, ref.sensors), f"max diff {np.abs(pub - ref.sensors).max()}"
    # per-sample Imu topic: the same acceleration, in the sensor's own axes, one message per
    # per_sample_decimation-th step (the plotting rate; the table has every step)
    j = [s.id for s in twin.layout.sensors].index("A2W")
    T = twin.layout.sensors[j].T_GsS
    every = node_defaults("structure")["per_sample_decimation"]
    assert sorted(got["imu"]) == [k * cfg.dt_ns for k in range(0, n_total, every)]
    imu = np.array([got["imu"][k * cfg.dt_ns] for k in range(0, n_total, every)])
    assert np.allclose(imu, ref.sensors[::every, j, :3] @ T, rtol=0, atol=1e-12)
    # flutter status once per simulated second, NaN-free, the same as in process
    assert len(got["flutter"]) == n_total // 20, got["log"]
    st = got["flutter"][-1].status[0]
    vals = {kv.key: kv.value for kv in st.values}
    assert st.name == FLUTTER_STATUS_NAME and "nan" not in " ".join(vals.values()).lower()
    ref_last = ref.flutter[-1][1]
    assert math.isclose(float(vals["U_mean_mps"]), ref_last["U_mean_mps"], rel_tol=1e-12)
    assert got["desc"] and "wave loads" in got["desc"][0].data
