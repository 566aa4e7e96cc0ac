"""`skewwind run` with a recorder beside it: the run's tail reaches the bag even when the recorder is behind
when the run stops its nodes (their writers wait for the recorder's acknowledgements before exiting)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message  # noqa: E402

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import SENSORS_TOPIC, sensor_topic  # noqa: E402
from skewwind_ros.msgs import PointCloud2  # noqa: E402

DURATION_S, FS = 120.0, 20.0  # the run's storm [s], sample rate [Hz]
#: per-sample topics and the run's decimation of each (the predictions every 5th sample, the anemometers
#: every sample), beside the prediction table
PER_SAMPLE = {sensor_topic("accelerometer", "A1W", predicted=True): 5,
              sensor_topic("gnss", "G3", predicted=True): 5, sensor_topic("anemometer", "W1"): 1}
CHECKED = (SENSORS_TOPIC, *PER_SAMPLE)


def _wait_for(pred, timeout_s: float, what: str) -> None:
    t_end = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > t_end:
            raise AssertionError(f"timeout waiting for {what}")
        time.sleep(0.05)


def _stamp_ns(data) -> int:
    return int.from_bytes(data[4:8], "little") * 1_000_000_000 + int.from_bytes(data[8:12], "little")


@pytest.mark.ros
@pytest.mark.timeout(420)
def test_run_tail_reaches_a_recorder_that_was_behind(ros_env, tmp_path):
    """The recorder records the checked topics by name, so it announces itself ready once it matched them,
    and the run (``--wait-for-node recorder``) steps only after that (the start gate: before it, a recorder
    that subscribed slowly on a loaded machine could miss the whole 120 s run). The recorder is frozen
    (SIGSTOP) when the clock master starts, so every sample of the run after that waits unacknowledged in the
    twin's writers; it continues (SIGCONT) only when the run says it stops the nodes (or, on the old code,
    which said nothing, when the run has exited). Independent truth: the run's own steps: the last
    prediction row and each per-sample topic's last stamp are in the bag, and nothing in between is
    missing."""
    out = tmp_path / "bag"
    rec_log = tmp_path / "recorder.log"
    with open(rec_log, "w") as fh:
        rec = subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                                f"output:={out}", "-p", f"topics:=[{','.join(CHECKED)}]", "-p",
                                "discovery_period_s:=0.05"], env=ros_env, stdout=fh, stderr=subprocess.STDOUT)
    run_log = tmp_path / "run.log"
    run = None
    frozen = False
    try:
        _wait_for(lambda: "recording to" in rec_log.read_text(), 120, "the recorder to start")
        with open(run_log, "w") as fh:
            run = subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "run", "--duration",
                                    str(DURATION_S), "--spinup", "0", "--out", str(tmp_path / "run"),
                                    "--wait-for-node", "recorder"],
                                   env=ros_env, stdout=fh, stderr=subprocess.STDOUT)
        master_log = tmp_path / "run" / "logs" / "anemometer.log"
        _wait_for(lambda: (master_log.exists() and "lockstep: all of" in master_log.read_text())
                  or run.poll() is not None, 240, "the clock master to start")
        assert run.poll() is None, run_log.read_text()[-3000:]
        assert "lockstep: ready" in rec_log.read_text()  # it started because the recorder was ready
        assert re.search(r"lockstep: all of \[.*'recorder'.*\] ready", master_log.read_text())
        os.kill(rec.pid, signal.SIGSTOP)
        frozen = True
        _wait_for(lambda: "stopping the nodes" in run_log.read_text() or run.poll() is not None, 300,
                  "the run to finish its steps")
        os.kill(rec.pid, signal.SIGCONT)
        frozen = False
        assert run.wait(timeout=120) == 0, run_log.read_text()[-3000:]
        rec.send_signal(signal.SIGINT)
        assert rec.wait(timeout=60) == 0, rec_log.read_text()[-3000:]
    finally:
        for p in (run, rec):
            if p is not None and p.poll() is None:
                if frozen and p is rec:
                    os.kill(rec.pid, signal.SIGCONT)
                p.kill()
                p.wait(timeout=30)
    n_steps = int(DURATION_S * FS)
    dt_ns = int(1e9 / FS)
    r = BagReader(out)
    assert r.report.intact
    rows: list[tuple[int, int]] = []  # (first step, rows) of every prediction table
    for m in r.messages([SENSORS_TOPIC]):
        rows.append((_stamp_ns(m.data) // dt_ns, deserialize_message(m.data, PointCloud2).height))
    rows.sort()
    assert rows, "no prediction table recorded"
    k_first = rows[0][0]
    assert sum(n for _, n in rows) == n_steps - k_first  # contiguous from the first recorded to the last step
    assert rows[-1][0] + rows[-1][1] == n_steps
    for topic, dec in PER_SAMPLE.items():
        last_k = (n_steps - 1) // dec * dec
        stamps = sorted(_stamp_ns(m.data) // dt_ns for m in r.messages([topic]))
        assert stamps and stamps[-1] == last_k, (topic, stamps[-3:])
        assert stamps == list(range(stamps[0], last_k + 1, dec)), topic  # nothing missing in between
    assert re.search(r"\[recorder\] wrote \d+ messages", rec_log.read_text())
