"""``skewwind record`` / ``skewwind replay`` under rosbag2's option names (Kilted): selection and exclusion,
overwrite, loop, delay, --clock opt-in and start-paused with resume by parameter. Counts, not timings."""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys

from proc_helpers import LineProc
import pytest

pytest.importorskip("rclpy")

from bag_fixtures import write_bag  # noqa: E402
from test_bag_replay import _start_recorder  # noqa: E402

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import CLOCK_TOPIC, DESCRIPTION_TOPIC, DIAGNOSTICS_TOPIC, sensor_topic  # noqa: E402

HERE = Path(__file__).parent
CLI = [sys.executable, "-m", "skewwind_ros.cli.main"]
A1 = sensor_topic("anemometer", "a1")


def _record_while_publishing(env, record_args: list[str], n: int, topics: str, wait: str) -> str:
    """``skewwind record RECORD_ARGS`` while bag_topics_pub.py publishes ``n`` messages on each of ``topics``
    (once every topic of ``wait`` has a subscriber); returns the recorder's output after its clean exit."""
    rec = LineProc([*CLI, "record", *record_args], env)
    try:
        rec.wait_line("recording to")
        pub = subprocess.run([sys.executable, str(HERE / "bag_topics_pub.py"), str(n), topics, wait], env=env,
                             capture_output=True, text=True, timeout=120)
        assert pub.returncode == 0, pub.stdout + pub.stderr
        log = rec.finish()
        assert rec.proc.returncode == 0, log
    finally:
        rec.finish()
    return log


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_record_all_with_exclude_topics_and_exclude_regex(ros_env, tmp_path):
    out = tmp_path / "rec"
    args = ["-a", "--exclude-topics", "/t/b", DIAGNOSTICS_TOPIC, "--exclude-regex", "^/u/b$", "-o", str(out),
            "--chunk-interval-s", "0.2"]
    log = _record_while_publishing(ros_env, args, 300, "/t/a,/t/b,/u/a,/u/b", "/t/a,/u/a")
    got = BagReader(out)
    # /t/b and the recorder's own /diagnostics by name, /u/b by regex, /rosout by default
    assert set(got.topics) == {"/t/a", "/u/a"}, log
    assert got.topics["/t/a"].count == got.topics["/u/a"].count == 300


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_record_regex_and_overwrite(ros_env, tmp_path):
    out = tmp_path / "rec"
    out.mkdir()
    (out / "rec_0.mcap").write_bytes(b"an old bag")
    (out / "notes.txt").write_text("mine")
    res = subprocess.run([*CLI, "record", "-e", "^/t/", "-o", str(out), "--max-duration-s", "0.1"],
                         env=ros_env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    err = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and "is not empty" in err[0] and "--overwrite" in err[0], res.stderr
    assert (out / "rec_0.mcap").read_bytes() == b"an old bag"  # refused: nothing touched
    args = ["-e", "^/t/", "-o", str(out), "--overwrite", "--chunk-interval-s", "0.2"]
    _record_while_publishing(ros_env, args, 200, "/t/a,/u/a", "/t/a")
    got = BagReader(out)
    assert got.report.intact and set(got.topics) == {"/t/a"} and got.topics["/t/a"].count == 200
    assert (out / "notes.txt").read_text() == "mine"  # only the old bag's files are replaced


@pytest.fixture
def bag5(tmp_path):
    """A 2 s bag of the twin's topic types (40 steps at 20 Hz, a recorded /clock among them)."""
    path = tmp_path / "src"
    return path, write_bag(path, n=40)


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_replay_loop_delay_and_clock(ros_env, tmp_path, bag5):
    src, written = bag5
    sent = [d for t, d, _ts in written if t == A1]
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{A1}$|^{CLOCK_TOPIC}$")
    rp = LineProc([*CLI, "replay", str(src), "-l", "-r", "20", "-d", "0.2", "--clock", "100", "-e", f"^{A1}$",
                "--wait-subscribers", "60"], ros_env)
    try:
        rp.wait_line(r"\[replay\] loop: pass 2 done")
        out = rp.finish()
    finally:
        rp.finish()
        log = rec.stop()
    assert out.count("[replay] delay 0.2 s before playing") >= 2, out  # before every pass
    got = BagReader(tmp_path / "got")
    xs = [got.decode(m).vector.x for m in got.messages([A1])]
    n = len(sent)
    assert len(xs) >= 2 * n, log
    assert xs[n: 2 * n] == xs[:n]  # the second pass is the first again
    clock = [got.decode(m).clock for m in got.messages([CLOCK_TOPIC])]
    assert clock, "--clock: /clock published"
    ns = [c.sec * 10**9 + c.nanosec for c in clock]
    t_a1 = [ts for t, _d, ts in written if t == A1]
    assert min(t_a1) <= min(ns) and max(ns) <= max(t_a1)  # bag time, not the bag's recorded /clock


@pytest.mark.ros
@pytest.mark.timeout(300)
def test_replay_start_paused_resumes_by_parameter_and_has_no_clock_by_default(ros_env, tmp_path, bag5):
    src, written = bag5
    n = sum(1 for t, _d, _ts in written if t == A1)
    # the recorder takes both replayed topics: replay's --wait-subscribers finds a subscriber on each at once
    rec = _start_recorder(ros_env, tmp_path / "got", f"^{A1}$|^{CLOCK_TOPIC}$|^{DESCRIPTION_TOPIC}$")
    rp = LineProc([*CLI, "replay", str(src), "-p", "-r", "10", "--topics", A1, DESCRIPTION_TOPIC,
                "--wait-subscribers", "60"], ros_env)
    try:
        rp.wait_line(r"\[replay\] paused after 0 messages")
        res = subprocess.run([sys.executable, str(HERE / "bag_param_set.py"), "/replay", "paused", "false"],
                             env=ros_env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        rp.wait_line(r"\[replay\] published \d+ messages")
        out = rp.finish(sigint=False)
        assert rp.proc.returncode == 0, out
    finally:
        rp.finish()
        log = rec.stop()
    assert "[replay] resumed after 0 messages" in out and "without subscribers" not in out, out
    got = BagReader(tmp_path / "got")
    assert got.topics[A1].count == n, log  # everything, once, after the resume
    assert got.topics[DESCRIPTION_TOPIC].count == 1, log
    assert CLOCK_TOPIC not in got.topics  # no /clock unless --clock (rosbag2's default)
