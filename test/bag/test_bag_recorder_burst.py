"""The recorder under a fast burst (issue 16): every sample the writers sent is in the bag, and the bag's
loss account says so. Counts only: the publisher is as fast as it can be on whatever machine runs this."""

from __future__ import annotations

from pathlib import Path
import re
import signal
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

pytest.importorskip("rclpy")

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.nodes.dds_profile import PROFILE_XML  # noqa: E402

HERE = Path(__file__).parent


def test_profile_makes_reliable_writers_wait_seconds_not_100_ms():
    """Fast DDS refuses a keep-all sample after max_blocking_time (100 ms by default: shorter than a busy
    machine's stalls, the 'cannot publish data' of issue 16); the project's default writer profile waits."""
    ns = {"d": "http://www.eprosima.com"}
    root = ET.fromstring(PROFILE_XML)
    writers = [w for w in root.iterfind(".//d:data_writer", ns) if w.get("is_default_profile") == "true"]
    assert len(writers) == 1
    mbt = writers[0].find("d:qos/d:reliability/d:max_blocking_time", ns)
    assert float(mbt.find("d:sec", ns).text) + 1e-9 * float(mbt.find("d:nanosec", ns).text) >= 1.0


@pytest.mark.ros
@pytest.mark.timeout(240)
def test_recorder_under_a_fast_burst_loses_nothing(ros_env, tmp_path):
    out = tmp_path / "burst"
    n_samples, n_tables = 30000, 1500  # 3x the writer history Fast DDS keeps (10,000 samples)
    rec = subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args",
                            "-p", f"output:={out}", "-p", "regex:=^/burst/",
                            "-p", "discovery_period_s:=0.05"], env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
    try:
        pub = subprocess.run([sys.executable, str(HERE / "bag_burst_pub.py"), str(n_samples), str(n_tables)],
                             env=ros_env, capture_output=True, text=True, timeout=200)
        done = re.search(r"done (\d+) (\d+) refused (\d+) acked (\w+)", pub.stdout)
        assert done, pub.stdout + pub.stderr
        rec.send_signal(signal.SIGINT)
        log = rec.communicate(timeout=60)[0]
        assert rec.returncode == 0, log
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait(timeout=10)
    assert done.group(4) == "True", "the recorder did not acknowledge every sample"
    assert done.group(3) == "0", "a writer refused samples instead of waiting for the recorder"
    sent = {"/burst/acc": int(done.group(1)), "/burst/table": int(done.group(2))}
    r = BagReader(out)
    assert {t: r.topics[t].count for t in sent} == sent  # the publisher's own counts
    xs = [r.decode(m).linear_acceleration.x for m in r.messages(["/burst/acc"])]
    assert xs == [float(k) for k in range(n_samples)]  # every sample once, in order
    assert r.report.intact and r.report.loss.exact and r.report.loss.lost == 0
    assert r.report.loss.text().startswith("lost: 0 messages (exact")
