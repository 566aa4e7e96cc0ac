"""The recorder node as a real process: discovery by regex, zero loss, clean close, kill -9 + repair."""

from __future__ import annotations

import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy")

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.contract import DESCRIPTION_TOPIC, NAMESPACE

HERE = Path(__file__).parent
PUB = str(HERE / "bag_pub_script.py")
VENV_BIN = Path(sys.executable).parent


def _recorder(env, out: Path, *params: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p", f"output:={out}",
           *sum((["-p", p] for p in params), [])]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _wait_line(proc, pattern, timeout):
    t0 = time.time()
    lines = []
    while time.time() - t0 < timeout:
        line = proc.stdout.readline()
        if not line:
            if proc.poll() is not None:
                break
            continue
        lines.append(line)
        if re.search(pattern, line):
            return line, lines
    raise AssertionError(f"no line matching {pattern!r} within {timeout} s:\n{''.join(lines)}")


def _kill(*procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait(timeout=10)


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_recorder_regex_discovery_zero_loss_and_clean_close(ros_env, tmp_path):
    out = tmp_path / "rec"
    rec = _recorder(ros_env, out, f"regex:=^/test/|^{NAMESPACE}bridge/", "chunk_interval_s:=0.2")
    pub = other = None
    try:
        other = subprocess.Popen([sys.executable, PUB, "0", "50", "/other"], env=ros_env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        pub = subprocess.Popen([sys.executable, PUB, "3000", "0"], env=ros_env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
        pub_out = pub.communicate(timeout=40)[0]
        done = [ln for ln in pub_out.splitlines() if ln.startswith("done")]
        assert done, f"publisher did not finish (exit {pub.returncode}): {pub_out[-2000:]}"
        time.sleep(0.5)
        rec.send_signal(signal.SIGINT)
        log = rec.communicate(timeout=20)[0]
        assert rec.returncode == 0, log
    finally:
        _kill(*(p for p in (rec, pub, other) if p is not None))
    r = BagReader(out)
    assert r.report.intact
    assert set(r.topics) == {"/test/acc", "/test/wind", DESCRIPTION_TOPIC}  # not /other/*
    xs = [r.decode(m).linear_acceleration.x for m in r.messages(["/test/acc"])]
    assert xs == [float(k) for k in range(3000)]  # every message, in order
    assert r.topics["/test/wind"].count == 3000
    desc = r.topics[DESCRIPTION_TOPIC]
    assert desc.count == 1 and "transient_local" in desc.qos_yaml  # latched: transient-local QoS
    assert "reliable" in r.topics["/test/acc"].qos_yaml
    assert r.topics["/test/acc"].type == "sensor_msgs/msg/Imu"
    import yaml

    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["package_version"] and info["message_count"] == 6001
    assert info["custom_data"]["bridge_id"] == "test_bridge"  # provenance from the recorded description


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_kill9_then_repair_recovers_everything_flushed(ros_env, tmp_path):
    out = tmp_path / "crash"
    # through the CLI wrapper, topics by exact name
    cmd = [sys.executable, "-m", "skewwind_ros.cli.main", "record", "/test/acc", "/test/wind", "-o", str(out),
           "--chunk-interval-s", "0.1"]
    rec = subprocess.Popen(cmd, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pub = subprocess.Popen([sys.executable, PUB, "0", "1000"], env=ros_env, stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    try:
        flushed = 0
        t0 = time.time()
        while flushed < 1500 and time.time() - t0 < 30:
            line, _ = _wait_line(rec, r"\[recorder\] flushed (\d+)", 30)
            flushed = int(re.search(r"flushed (\d+)", line).group(1))
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
    finally:
        _kill(rec, pub)
    assert not (out / "metadata.yaml").exists()  # it died without closing
    res = subprocess.run([str(VENV_BIN / "skewwind"), "repair", str(out)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    # the unflushed tail cannot be known: never "lost 0"; the flush log bounds it (its measured cadence)
    m = re.search(r"lost: (\d+) known.*, plus unknown, at most the last ([\d.]+) s", res.stdout)
    assert m, res.stdout
    assert float(m.group(2)) < 5.0
    assert (out / "flush_log.jsonl").is_file()
    r = BagReader(out)
    assert r.report.files_complete and not r.report.intact
    assert not r.report.loss.exact and r.report.loss.lost == int(m.group(1))  # kept by the repair
    assert set(r.topics) == {"/test/acc", "/test/wind"}  # exact names: the latched description is not one
    assert r.report.recovered >= flushed  # nothing that was flushed is lost
    for topic, field in (("/test/acc", "linear_acceleration"), ("/test/wind", "vector")):
        xs = [getattr(r.decode(m), field).x for m in r.messages([topic])]
        assert xs == [float(k) for k in range(len(xs))], topic  # a gap-free prefix of what was published
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as ar:
        assert sum(1 for _ in ar.messages()) == r.report.recovered


@pytest.mark.ros
@pytest.mark.timeout(60)
def test_bad_parameters_are_named(ros_env, tmp_path):
    from skewwind_ros.nodes.replay import parse_remaps

    res = subprocess.run([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                          f"output:={tmp_path / 'r'}", "-p", "regex:=^/(unclosed"], env=ros_env,
                         capture_output=True, text=True, timeout=30)
    assert res.returncode == 2 and "regex" in res.stderr and "unclosed" in res.stderr
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("x")
    res = subprocess.run([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                          f"output:={tmp_path / 'full'}"], env=ros_env, capture_output=True, text=True,
                         timeout=30)
    assert res.returncode == 2 and "output" in res.stderr and "not empty" in res.stderr
    with pytest.raises(ValueError, match="/a-/b"):
        parse_remaps(["/a-/b"])
    with pytest.raises(ValueError, match="absolute"):
        parse_remaps(["a:=/b"])
    assert parse_remaps(["/a:=/b", ""]) == {"/a": "/b"}
    res = subprocess.run([sys.executable, "-m", "skewwind_ros.nodes.replay", "--ros-args", "-p",
                          f"bag:={tmp_path}", "-p", "remap:=['/a-/b']"], env=ros_env, capture_output=True,
                         text=True, timeout=30)
    assert res.returncode == 2 and "/a-/b" in res.stderr
