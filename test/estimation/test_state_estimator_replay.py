"""The state_estimator node keeps up live with a 1x ``skewwind replay`` of a short twin-made bag (the first
20 s of the shipped bags/sample: the default bridge's twin, 5 Hz, sensor noise): every sample of the slice
estimated once, none lost, no input dropped, no reset (processes, counts, a generous timeout; the
benchmark's figures at 20 Hz are in BENCHMARKS.md ``## estimation``).

The node's input QoS is ``reliable`` here: on this shared machine a stall of the whole machine can outlast
the sensor-data profile's 5-sample queue (a loss of the transport, not of the node); the benchmark measures
the default profile. The node runs the bag's model and rate (100 modes, 5 Hz: its Riccati solution takes
5-70 s here).
"""

from __future__ import annotations

from pathlib import Path
import re
import subprocess
import sys

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "twin"))

from twin_ros_helpers import node_args, ros_node, small_config, spin_until, supervised  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SLICE_S = 20.0


@pytest.mark.timeout(900)
def test_node_estimates_every_sample_of_a_1x_replay(ros_env, tmp_path):
    from skewwind_ros import msgs
    from skewwind_ros.bench.estimation import _bag_rows, _stamp
    from skewwind_ros.contract import DIAGNOSTICS_TOPIC, ESTIMATED_SENSORS_TOPIC, sensor_topic
    from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
    from skewwind_ros.twin import build_layout, load_twin_config

    # the bag's model and rate: 100 modes (a 20-mode model leaves its states on the 100-mode twin's data),
    # 5 Hz (the 20 Hz steady-state gain applied every 4th step, predicted through the others, is not stable)
    cfg_path = small_config(tmp_path, n_modes=100, sample_rate_hz=5.0)
    cfg = load_twin_config(cfg_path)
    bag = ROOT / "bags" / "sample"
    topics = [sensor_topic(s.kind, s.id) for s in build_layout(cfg).bridge.sensors
              if s.kind in ("accelerometer", "gnss")]
    rows = _bag_rows(bag, topics)
    stamps = [_stamp(items[0][1]) for lt, items in rows if lt - rows[0][0] <= SLICE_S * 1e9]
    assert len(stamps) == SLICE_S * 5 + 1 and all(len(items) == len(topics) for _lt, items in rows[:10])
    args = node_args(cfg_path, mode="live", sensor_qos="reliable")
    with supervised([{"name": "state_estimator", "node": "state_estimator", "args": args}], ros_env,
                    tmp_path) as (sup, log), ros_node(ros_env) as (node, ex):
        est, status = {}, {}

        def on_est(m) -> None:
            s0 = msgs.ns_from_stamp(m.header.stamp)
            for i in range(m.height):
                est[s0 + i * cfg.dt_ns] = est.get(s0 + i * cfg.dt_ns, 0) + 1

        def on_diag(d) -> None:
            for s in d.status:
                if s.name.startswith("skewwind/state_estimator/"):
                    status.setdefault(s.name.rsplit("/", 1)[1], []).append((s.level[0], s.message))

        node.create_subscription(PointCloud2, ESTIMATED_SENSORS_TOPIC, on_est, qos.RELIABLE)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos.RELIABLE)
        assert spin_until(ex, lambda: any(lv == 0 and "Riccati solved" in m
                                          for lv, m in status.get("model", [])), 400.0), \
            (status.get("model", [])[-3:], log.getvalue()[-3000:])
        # the measured sensor topics of the bag (the per-sensor topics' prefixes, from the contract)
        prefixes = [re.escape(sensor_topic(k, "X")[:-1]) for k in ("accelerometer", "gnss")]
        measured_re = "^(" + "|".join(prefixes) + ")"
        # the test's node has no subscription on the sensor topics: replay waits for the estimator's
        rp = subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "replay", str(bag), "--end",
                               f"{SLICE_S:g}", "-e", measured_re,
                               "--wait-subscribers", "300"],
                              env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            ok = spin_until(ex, lambda: rp.poll() is not None and len(est) >= len(stamps), 600.0)
        finally:
            if rp.poll() is None:
                rp.kill()
            replay_out = rp.communicate()[0]
        assert ok, (len(est), len(stamps), replay_out[-2000:], log.getvalue()[-3000:])
        assert rp.returncode == 0, replay_out[-2000:]
        assert sup.procs["state_estimator"].popen.poll() is None
    assert sorted(est) == stamps and set(est.values()) == {1}  # every sample estimated, once
    assert all(lv == 0 for lv, _m in status.get("input", [])), status["input"]   # nothing dropped
    assert all(lv == 0 for lv, _m in status.get("state", [])), status["state"]   # no reset
