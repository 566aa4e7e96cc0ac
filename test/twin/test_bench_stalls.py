"""The stall monitor of the latency benchmarks (skewwind_ros.bench._stalls): it must see a pause it did not
cause, place it in time, and classify intervals against it."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from skewwind_ros.bench._stalls import StallMonitor, timer_floor


def test_overlaps_and_summary_on_known_stalls():
    mon = StallMonitor()
    mon.stalls = np.array([[10.0, 0.05, 0], [20.0, 0.01, 1]])
    mon.span_s, mon.cpus = 100.0, [0, 1]
    t0 = np.array([9.0, 10.02, 10.06, 19.998, 30.0])
    t1 = t0 + 0.004
    assert mon.overlaps(t0, t1).tolist() == [False, True, False, True, False]
    s = mon.summary()
    assert s["stalls"] == 2 and s["stall_max_ms"] == pytest.approx(50.0)
    assert s["stalled_pct"] == pytest.approx(100 * 0.06 / 200.0)


@pytest.mark.timeout(60)
def test_monitor_records_a_pause_of_its_cpu():
    """Freezing the monitor pinned to one CPU (SIGSTOP, 150 ms) is exactly a stall of that CPU as the monitor
    sees it: it must be recorded with about that length, at about that time."""
    with StallMonitor() as mon:
        cpu, proc = mon._procs[0]
        time.sleep(0.3)
        t_stop = time.time()
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(0.15)
        os.kill(proc.pid, signal.SIGCONT)
        time.sleep(0.3)
    mine = mon.stalls[mon.stalls[:, 2] == cpu]
    assert mine.size, "the frozen monitor reported no stall"
    k = int(np.argmax(mine[:, 1]))
    assert 0.14 <= mine[k, 1] <= 0.5
    assert abs(mine[k, 0] - t_stop) < 0.05
    assert mon.overlaps(np.array([t_stop + 0.05]), np.array([t_stop + 0.06]))[0]
    assert mon.span_s > 0.5


def test_timer_floor_measures_lateness():
    r = timer_floor(0.5, rate_hz=20.0)
    assert r["samples"] == 10
    assert 0.0 <= r["late_p50_ms"] <= r["late_p99_ms"] <= r["late_max_ms"]


@pytest.mark.timeout(60)
def test_pipe_hop_floor_measures_a_real_hop():
    from skewwind_ros.bench._stalls import pipe_hop_floor

    r = pipe_hop_floor(1.0, rate_hz=20.0)
    assert r["samples"] == 20
    assert 0.0 < r["lat_p50_ms"] <= r["lat_p99_ms"]
    assert 0.0 <= r["touched_pct"] <= 100.0


def test_ros_environment_is_restored(monkeypatch):
    from skewwind_ros.nodes.rosenv import apply_ros_environment

    monkeypatch.setenv("ROS_DOMAIN_ID", "7")
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    restore = apply_ros_environment({"ROS_DOMAIN_ID": "42", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert os.environ["ROS_DOMAIN_ID"] == "42" and os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    restore()
    assert os.environ["ROS_DOMAIN_ID"] == "7" and "ROS_AUTOMATIC_DISCOVERY_RANGE" not in os.environ
