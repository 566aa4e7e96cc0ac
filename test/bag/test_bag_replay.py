"""The replay node as a real process, observed by the recorder node (message for message)."""

from __future__ import annotations

import json
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys

from proc_helpers import LineProc
import pytest

pytest.importorskip("rclpy")

from bag_fixtures import as_plain, write_bag  # noqa: E402

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import CLOCK_TOPIC, NAMESPACE, sensor_topic

HERE = Path(__file__).parent


class _Recorder(LineProc):
    """The recorder node as a process; its output read in a thread, so that a test waits on what it says
    (never on a sleep: under load a node takes seconds to start)."""

    def __init__(self, env, out, regex):
        super().__init__([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                          f"output:={out}", "-p", f"regex:={regex}", "-p", "discovery_period_s:=0.05", "-p",
                          "chunk_interval_s:=0.2"], env)

    def wait_started(self):
        self.wait_for(lambda ls: any("recording to" in ln for ln in ls), "recorder start")

    def wait_flushed(self, n: int):
        """Until at least ``n`` messages are in closed chunks ("[recorder] flushed N")."""
        def flushed(ls):
            got = [int(m.group(1)) for ln in ls if (m := re.match(r"\[recorder\] flushed (\d+)", ln))]
            return bool(got) and got[-1] >= n

        self.wait_for(flushed, f"{n} messages flushed by the recorder")

    def stop(self) -> str:
        """SIGINT (the recorder takes what was delivered, closes the bag); returns its output."""
        return self.finish()


def _start_recorder(env, out, regex) -> _Recorder:
    rec = _Recorder(env, out, regex)
    rec.wait_started()
    return rec


def _replay(env, bag, *params, timeout=120):
    cmd = [sys.executable, "-m", "skewwind_ros.nodes.replay", "--ros-args", "-p", f"bag:={bag}",
           *sum((["-p", p] for p in params), [])]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)


def _stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        return proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.fixture
def bag20(tmp_path):
    """A 20 s bag of the twin's topic types (conftest.write_bag)."""
    path = tmp_path / "src"
    return path, write_bag(path, n=400, chunk_size=16_000)


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_fast_replay_is_received_message_for_message(ros_env, tmp_path, bag20):
    src, written = bag20
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{NAMESPACE}|^{CLOCK_TOPIC}$")
    try:
        res = _replay(ros_env, src, "mode:=fast", "wait_for_subscribers_s:=60.0")
        assert res.returncode == 0, res.stdout + res.stderr
        assert re.search(r"published \d+ messages", res.stdout)
    finally:
        log = rec.stop()
    got = BagReader(tmp_path / "got")
    assert got.report.intact, log
    src_reader = BagReader(src)
    for topic in {t for t, _d, _ts in written if t != CLOCK_TOPIC}:
        # compare decoded values: DDS may pad the CDR payload to 4 bytes, so raw bytes can grow
        sent = [as_plain(src_reader.decoder(topic)(d)) for t, d, _ts in written if t == topic]
        assert [as_plain(got.decode(m)) for m in got.messages([topic])] == sent, topic
    # /clock is replay's own (the bag's /clock is not replayed twice), non-decreasing, one per block
    clocks = [got.decode(m).clock for m in got.messages([CLOCK_TOPIC])]
    ns = [c.sec * 10**9 + c.nanosec for c in clocks]
    assert ns == sorted(ns) and 30 <= len(ns) <= 50  # 20 s of bag time in 0.5 s blocks


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_timed_window_rate_filter_and_remap(ros_env, tmp_path, bag20):
    src, written = bag20
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{NAMESPACE}|^/replayed/")
    try:
        # through the CLI wrapper (skewwind replay -> the replay node's --ros-args)
        res = subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "replay", str(src), "--mode",
                              "timed", "--rate", "4", "--start", "3", "--end", "11", "--regex",
                              f"^{NAMESPACE}(anemometer|accelerometer)/", "--remap",
                              f"{sensor_topic('anemometer', 'a1')}:=/replayed/a1",
                              "--wait-subscribers", "60"],
                             env=ros_env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
    finally:
        rec.stop()
    got = BagReader(tmp_path / "got")
    assert set(got.topics) == {"/replayed/a1", sensor_topic("accelerometer", "s1")}
    t0 = min(ts for _t, _d, ts in written)
    window = [(t, d) for t, d, ts in written if t0 + 3e9 <= ts <= t0 + 11e9]
    assert [m.data for m in got.messages(["/replayed/a1"])] == [
        d for t, d in window if t == sensor_topic("anemometer", "a1")]
    assert got.topics[sensor_topic("accelerometer", "s1")].count == sum(
        1 for t, _ in window if t == sensor_topic("accelerometer", "s1"))
    # original timing at rate 4: 8 s of bag time in about 2 s of wall time
    el = float(re.search(r"in ([\d.]+) s", res.stdout).group(1))
    # (never faster than the rate; the upper bounds only catch a replay that ignores it: a loaded machine
    # stretches wall time, so they leave room)
    assert 1.9 < el < 20.0, res.stdout
    rx = [m.log_time for m in got.messages(["/replayed/a1"])]
    span = (rx[-1] - rx[0]) / 1e9
    assert 1.7 < span < 20.0  # receive times of the recorder (system clock)


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_damaged_bag_replays_every_intact_message_and_reports(ros_env, tmp_path, bag20):
    src, _written = bag20
    bad = tmp_path / "bad"
    shutil.copytree(src, bad)
    f = bad / "src_0.mcap"
    data = f.read_bytes()
    f.write_bytes(data[: int(len(data) * 0.6)])
    expect = BagReader(bad)
    n_ok = sum(1 for m in expect.messages() if m.topic != CLOCK_TOPIC)
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{NAMESPACE}")
    try:
        rep = tmp_path / "loss.json"
        res = _replay(ros_env, bad, "mode:=fast", "wait_for_subscribers_s:=60.0", f"report_file:={rep}",
                      f"topics_regex:=^{NAMESPACE}", "publish_clock:=false")  # the recorder takes no /clock
        assert res.returncode == 0, res.stdout + res.stderr
        assert "LOST truncated_chunk" in res.stdout
        # the same loss account as the reader's: exact from the bag's metadata.yaml
        assert f"lost: {expect.report.lost_known} messages (exact, from metadata.yaml)" in res.stdout
    finally:
        rec.stop()
    got = BagReader(tmp_path / "got")
    assert got.report.recovered == n_ok
    loss = json.loads(rep.read_text())
    assert loss["recovered"] == expect.report.recovered and not loss["intact"]
    assert loss["loss"]["exact"] and loss["loss"]["lost"] == expect.report.lost_known > 0
    assert loss["files"][0]["losses"][0]["kind"] == "truncated_chunk"
    # nothing readable: non-zero exit
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 100)
    res = _replay(ros_env, junk, "mode:=fast")
    assert res.returncode == 1 and "nothing could be read" in res.stderr
    res = _replay(ros_env, tmp_path / "absent", "mode:=fast")
    assert res.returncode == 2 and "absent" in res.stderr


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_lockstep_waits_for_the_twin(ros_env, tmp_path, bag20):
    src, written = bag20
    n_a1 = sum(1 for t, _d, _ts in written if t == sensor_topic("anemometer", "a1"))
    twin = subprocess.Popen([sys.executable, str(HERE / "bag_echo_twin.py"), "0.002", "60.0"], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert twin.stdout.readline().strip() == "ready"
        res = _replay(ros_env, src, "mode:=lockstep", "block_s:=0.5", "lockstep_window:=1",
                      f"topics:=['{sensor_topic('anemometer', 'a1')}']", "wait_for_subscribers_s:=60.0",
                      "publish_clock:=false")  # the echo twin takes no /clock
        assert res.returncode == 0, res.stdout + res.stderr
        assert "lockstep gaps" not in res.stdout
    finally:
        out = _stop(twin)
    m = re.search(r"processed (\d+) max_backlog (\d+)", out)
    assert m, out
    assert int(m.group(1)) == n_a1
    # with window 1 the twin never holds more than one block (0.5 s at 20 Hz = 10 samples)
    assert int(m.group(2)) <= 10
    # without a twin: every block times out -> gaps reported, replay still ends (exit 0)
    res = _replay(ros_env, src, "mode:=lockstep", "block_s:=5.0", "lockstep_timeout_s:=0.2",
                  f"topics:=['{sensor_topic('anemometer', 'a1')}']")
    assert res.returncode == 0 and re.search(r"(\d+) lockstep gaps", res.stdout), res.stdout


def test_restamp_patches_the_header_stamp_only():
    from rclpy.serialization import deserialize_message, serialize_message

    from skewwind_ros import msgs
    from skewwind_ros.nodes.replay import _has_header, _shift_header

    assert _has_header(msgs.Imu) and _has_header(msgs.PointCloud2) and _has_header(msgs.Vector3Stamped)
    assert not _has_header(msgs.Clock) and not _has_header(msgs.String)
    t = 1_767_225_600_123_456_789
    m = msgs.imu_from_accel([1.5, -2.0, 3.25], t, "A1W")
    out = deserialize_message(_shift_header(serialize_message(m), t - 2_000_000_001), msgs.Imu)
    assert msgs.ns_from_stamp(out.header.stamp) == 2_000_000_001
    assert out.header.frame_id == "A1W" and out.linear_acceleration.z == 3.25
    out = deserialize_message(_shift_header(serialize_message(m), t + 5), msgs.Imu)
    assert msgs.ns_from_stamp(out.header.stamp) == 0  # clamped: stamps are never negative


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_loop_replays_again_until_stopped(ros_env, tmp_path):
    src = tmp_path / "tiny"
    written = write_bag(src, n=20)  # 1 s of bag time
    n_a1 = sum(1 for t, _d, _ts in written if t == sensor_topic("anemometer", "a1"))
    rec = _start_recorder(ros_env, tmp_path / "got", "^" + sensor_topic("anemometer", ""))
    rep = None
    try:
        rep = subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.replay", "--ros-args", "-p",
                                f"bag:={src}", "-p", "mode:=timed", "-p", "rate:=4.0", "-p", "loop:=true",
                                "-p", f"topics:=['{sensor_topic('anemometer', 'a1')}']", "-p",
                                "wait_for_subscribers_s:=60.0", "-p", "publish_clock:=false"], env=ros_env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        rec.wait_flushed(3 * n_a1)  # at least three passes recorded (a count, not a time: load stretches it)
        out = _stop(rep)
        assert rep.returncode == 0, out
    finally:
        if rep is not None and rep.poll() is None:
            rep.kill()
        rec.stop()
    got = BagReader(tmp_path / "got")
    xs = [got.decode(m).vector.x for m in got.messages([sensor_topic("anemometer", "a1")])]
    assert len(xs) >= 3 * n_a1  # 1 s of bag at rate 4 is 0.25 s a pass
    first = xs[:n_a1]
    assert xs[n_a1:2 * n_a1] == first  # the same messages again, in the same order


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_replays_a_bag_written_by_another_tool(ros_env, tmp_path):
    """A rosbag2 MCAP bag written by the rosbags library (no skewwind metadata) is replayed completely."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    src = tmp_path / "other"
    with Writer(src, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection(sensor_topic("anemometer", "x"), "geometry_msgs/msg/Vector3Stamped",
                             typestore=store)
        for k in range(200):
            header = T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](k, 0), "enu")
            vec = T["geometry_msgs/msg/Vector3"](float(k), 0.0, 1.0)
            m = T["geometry_msgs/msg/Vector3Stamped"](header, vec)
            w.write(c, k * 10_000_000, store.serialize_cdr(m, "geometry_msgs/msg/Vector3Stamped"))
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{NAMESPACE}")
    try:
        res = _replay(ros_env, src, "mode:=fast", "wait_for_subscribers_s:=60.0", "publish_clock:=false")
        assert res.returncode == 0, res.stdout + res.stderr
    finally:
        rec.stop()
    got = BagReader(tmp_path / "got")
    assert [got.decode(m).vector.x for m in got.messages()] == [float(k) for k in range(200)]


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_wait_for_subscribers_counts_the_clock_publisher(ros_env, tmp_path, bag20):
    """/clock is one of the publishers waited for: with no /clock subscriber the wait runs out and names it
    (on the old code replay started as soon as the data topics had subscribers, and a /clock subscriber
    that joined later lost the first /clock messages)."""
    src, _written = bag20
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{NAMESPACE}")
    try:
        res = _replay(ros_env, src, "mode:=fast", "wait_for_subscribers_s:=2.0")
        assert res.returncode == 0, res.stdout + res.stderr
    finally:
        rec.stop()
    waited = [ln for ln in res.stderr.splitlines() if "starting without subscribers on" in ln]
    assert waited and f"'{CLOCK_TOPIC}'" in waited[0], res.stderr
