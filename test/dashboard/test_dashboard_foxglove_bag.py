"""The shipped Foxglove layout against recorded bags: every panel's topic is in a bag of a real twin run
(default options, so the per-sensor topics at the plotting rate; lockstep node processes, recorded by the
recorder node) with messages, and every message path resolves through the bag's own message definitions
(rosbags) to a field, numeric for every Plot path. Measured-sensor paths (field data, not produced by the
twin) are checked against the project's sample bag (bags/sample)."""

from __future__ import annotations

import json
import math
from pathlib import Path
import signal
import subprocess
import sys

import numpy as np
import pytest

from skewwind_ros.contract import FLUTTER_NUMBER_TOPICS, NAMESPACE, sensor_topic
from skewwind_ros.dashboard.foxglove import NUMERIC_TYPES, message_paths, path_field_type
from skewwind_ros.nodes.parameters import node_defaults
from skewwind_ros.twin import load_twin_config

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "config" / "foxglove" / "skewwind.json"
SAMPLE_BAG = ROOT / "bags" / "sample"


def _bag_types(bag: Path, stamps_of: tuple[str, ...] = ()):
    """(topic -> type of the topics with messages, the bag's fielddefs, the flutter numbers, header stamps
    [ns] of the ``stamps_of`` topics)."""
    from rosbags.highlevel import AnyReader  # lazy: rosbags is a test dependency

    with AnyReader([bag]) as r:
        types = {c.topic: c.msgtype for c in r.connections if c.msgcount > 0}
        stamps: dict[str, list[int]] = {}
        conns = [c for c in r.connections if c.topic in stamps_of]
        for c, _, raw in r.messages(conns) if conns else ():
            h = r.deserialize(raw, c.msgtype).header.stamp
            stamps.setdefault(c.topic, []).append(h.sec * 10**9 + h.nanosec)
        numbers: dict[str, list[float]] = {}
        conns = [c for c in r.connections if c.topic in FLUTTER_NUMBER_TOPICS.values()]
        for c, _, raw in r.messages(conns) if conns else ():  # (no connections would mean all of them)
            numbers.setdefault(c.topic, []).append(r.deserialize(raw, c.msgtype).data)
        return types, dict(r.typestore.fielddefs), numbers, stamps


def _measured(path: str) -> bool:
    topic = path.split(".", 1)[0]
    return topic.startswith((NAMESPACE + "accelerometer/", NAMESPACE + "gnss/"))


def test_path_resolution_names_the_bad_step():
    from rosbags.typesys import Stores, get_typestore

    fd = get_typestore(Stores.ROS2_KILTED).fielddefs
    types = {"/a": "sensor_msgs/msg/Imu", "/d": "diagnostic_msgs/msg/DiagnosticArray"}
    assert path_field_type("/a.linear_acceleration.z", types, fd) == "float64"
    assert path_field_type('/d.status[:]{name=="x"}.values[:]{key=="k"}.value', types, fd) == "string"
    assert path_field_type('/d.status[:]{name=="x"}.level', types, fd) == "byte"
    for path, match in (("/b.x", "not in the bag"), ("/a.linear_acceleration.w", "no field 'w'"),
                        ("/d.status.level", "is an array"), ("/a.header[:].stamp", "not an array"),
                        ('/d.status[:]{nom=="x"}.level', "filter on 'nom'")):
        with pytest.raises(ValueError, match=match):
            path_field_type(path, types, fd)


@pytest.mark.ros
@pytest.mark.timeout(420)
def test_every_panel_path_is_in_a_twin_bag_and_numeric_where_plotted(ros_env, tmp_path):
    pytest.importorskip("rosbags")
    bag = tmp_path / "twin_bag"
    rec = subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                            f"output:={bag}", "-p", f"regex:=^{NAMESPACE}|^/diagnostics$", "-p",
                            "discovery_period_s:=0.05", "-p", "chunk_interval_s:=0.2"],
                           env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = rec.stdout.readline()
        while line and "recording to" not in line:
            line = rec.stdout.readline()
        assert "recording to" in line, "the recorder did not start"
        # default run: the per-sensor topics at the plotting rate (every 5th sample)
        run = subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "run", "--duration", "12",
                              "--spinup", "3", "--out", str(tmp_path / "out")],
                             env=ros_env, capture_output=True, text=True, timeout=360)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    finally:
        if rec.poll() is None:
            rec.send_signal(signal.SIGINT)
        out = rec.communicate(timeout=60)[0]
    assert rec.returncode == 0, out[-3000:]
    per_sample = (sensor_topic("anemometer", "W1"), sensor_topic("accelerometer", "A1W", predicted=True))
    types, fd, numbers, stamps = _bag_types(bag, per_sample)
    s_types, s_fd, _, _ = _bag_types(SAMPLE_BAG)
    doc = json.loads(SHIPPED.read_text())
    checked = 0
    for pid, path, numeric in message_paths(doc):
        t, f = (s_types, s_fd) if _measured(path) else (types, fd)
        typ = path_field_type(path, t, f)
        if numeric:
            assert typ in NUMERIC_TYPES, f"{pid}: {path} ends at {typ}, which a Plot cannot draw"
        checked += 1
    assert checked >= 20
    # the numeric flutter topics: one number per status (1 Hz of data time; the recorder, started first,
    # may still miss the first seconds under load), never NaN
    for topic in FLUTTER_NUMBER_TOPICS.values():
        vals = numbers.get(topic, [])
        assert len(vals) >= 5 and not any(math.isnan(v) for v in vals), (topic, vals[:5])
    assert all(v > 0 for v in numbers[FLUTTER_NUMBER_TOPICS["U_mean_mps"]])
    # per-sensor topics at each node's per_sample_decimation (the predicted ones at the plotting rate, the
    # anemometer's at every sample: they are the stream a recorded bag replays), none missing in between
    dt = int(round(load_twin_config().dt * 1e9))
    for topic, kind in zip(per_sample, ("anemometer", "structure")):
        every = int(node_defaults(kind)["per_sample_decimation"])
        st = np.asarray(stamps[topic])
        assert st.size >= 20 and set(np.round(st / dt).astype(int) % every) == {0}, topic
        steps = set(np.diff(st))
        assert steps <= {every * dt - 1, every * dt, every * dt + 1}, (topic, sorted(steps)[:5])
