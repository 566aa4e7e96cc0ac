"""/tf_static in recorded bags: the structure node's static frames as one tf2_msgs/TFMessage, read back with
rosbags (an independent reader that has tf2_msgs in its type store)."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("rclpy")

from test_bag_recorder import _kill, _recorder, _wait_line  # noqa: E402

from skewwind_ros import msgs  # noqa: E402
from skewwind_ros.bag import tf_static  # noqa: E402
from skewwind_ros.bag.writer import BagWriter  # noqa: E402
from skewwind_ros.contract import DESCRIPTION_TOPIC, NAMESPACE, TF_STATIC_TOPIC  # noqa: E402


def _read_tf(bag):
    """(type, offered QoS text, [transforms], description dict) of the bag, read with rosbags only."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as ar:
        tf = [c for c in ar.connections if c.topic == TF_STATIC_TOPIC]
        assert len(tf) == 1, [c.topic for c in ar.connections]
        qos = tf[0].ext.offered_qos_profiles
        got = [ar.deserialize(raw, c.msgtype) for c, _t, raw in ar.messages(connections=tf)]
        dc = [c for c in ar.connections if c.topic == DESCRIPTION_TOPIC]
        desc = [json.loads(ar.deserialize(raw, c.msgtype).data)
                for c, _t, raw in (ar.messages(connections=dc) if dc else ())]
    assert len(got) == 1, "one /tf_static message with every static transform"
    return tf[0].msgtype, qos, got[0].transforms, (desc[0] if desc else None)


def _q(R):
    return msgs._quat_from_matrix(np.asarray(R))


def test_writer_serialises_tfmessage_without_tf2_msgs(tmp_path):
    b = msgs.transform_stamped("enu", "bridge", [10.0, 20.0, 0.5], np.eye(3), 0)
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    pa = msgs.pose_array(np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]), np.stack([Rz, np.eye(3)]), 0, "bridge")
    frames = tf_static.static_transforms(b, {"sensor_table_order": ["A1", "A2"]}, sensors=pa)
    with BagWriter(tmp_path / "b") as w:
        w.add_topic(TF_STATIC_TOPIC, tf_static.TF_MESSAGE_TYPE, qos=[tf_static.TF_STATIC_QOS])
        w.write(TF_STATIC_TOPIC, tf_static.encode(frames), 1)
    typ, qos, tr, _ = _read_tf(tmp_path / "b")
    assert typ == "tf2_msgs/msg/TFMessage"
    assert [(q.durability.name, q.reliability.name, q.depth) for q in qos] == [("TRANSIENT_LOCAL", "RELIABLE",
                                                                                1)]
    assert [(t.header.frame_id, t.child_frame_id) for t in tr] == [("enu", "bridge"), ("bridge", "A1"),
                                                                   ("bridge", "A2")]
    assert [tr[1].transform.translation.x, tr[1].transform.translation.y] == [1.0, 2.0]
    q = tr[1].transform.rotation
    assert np.allclose([q.x, q.y, q.z, q.w], [0.0, 0.0, np.sqrt(0.5), np.sqrt(0.5)])  # 90 deg about z
    with pytest.raises(ValueError, match="sensor_table_order has 1 ids but the sensors PoseArray has 2"):
        tf_static.static_transforms(b, {"sensor_table_order": ["A1"]}, sensors=pa)


@pytest.mark.ros
@pytest.mark.timeout(180)
def test_recorded_bag_has_tf_static_of_the_structure_nodes_frames(ros_env, tmp_path):
    """With tf2_msgs (built by ./dev) the structure node publishes /tf_static and the recorder records it;
    without, the recorder writes it from the frame topics. The bag holds the same either way."""
    live = tf_static.tf2_msgs_available()
    out = tmp_path / "rec"
    rec = _recorder(ros_env, out, f"regex:=^{NAMESPACE}(frames|bridge)/|^{TF_STATIC_TOPIC}$",
                    "chunk_interval_s:=0.2")
    node = None
    try:
        _wait_line(rec, "recording to", 60)
        node = subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.structure"], env=ros_env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # the five latched frame topics and the description, and /tf_static
        _wait_line(rec, r"\[recorder\] flushed 6" if live else f"wrote {TF_STATIC_TOPIC} with", 150)
        rec.send_signal(signal.SIGINT)
        log = rec.communicate(timeout=30)[0]
        assert rec.returncode == 0, log
    finally:
        _kill(*(p for p in (rec, node) if p is not None))
    typ, qos, tr, desc = _read_tf(out)
    assert typ == "tf2_msgs/msg/TFMessage" and [q.durability.name for q in qos] == ["TRANSIENT_LOCAL"]
    parent = {t.child_frame_id: t.header.frame_id for t in tr}
    assert len(parent) == len(tr), "every child frame once"
    assert parent["bridge"] == "enu"
    n_nodes = len(desc["girder_nodes_m"])
    assert n_nodes > 2
    for i in range(n_nodes):
        assert parent[f"girder_node_{i}"] == "bridge"
    sensors = {s["id"]: s for s in desc["sensors"]}
    for sid in desc["sensor_table_order"] + desc["anemometer_table_order"]:
        assert parent[sid] == "bridge"
        t = next(x for x in tr if x.child_frame_id == sid).transform
        assert np.allclose([t.translation.x, t.translation.y, t.translation.z], sensors[sid]["position_m"])
        q = np.array([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])
        q_ref = np.array(_q(np.array(sensors[sid]["axes_in_bridge"])))
        assert min(np.abs(q - q_ref).max(), np.abs(q + q_ref).max()) < 1e-9  # the sensor's axes
    node0 = next(x for x in tr if x.child_frame_id == "girder_node_0").transform.translation
    assert np.allclose([node0.x, node0.y, node0.z], desc["girder_nodes_m"][0])
    for child in parent:  # every frame reaches enu (no cycle, no orphan)
        seen, f = set(), child
        while f != "enu":
            assert f in parent and f not in seen, f"{child}: broken parent chain at {f}"
            seen.add(f)
            f = parent[f]
