"""``read_series`` against rclpy's deserialization of every record: the in-place CDR read gives the same
stamps, values, NaN axes and frame ids, and a record it cannot read in place is deserialized, never
misread."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from skewwind_ros import msgs  # noqa: E402
from skewwind_ros.bag.series import read_series  # noqa: E402
from skewwind_ros.bag.writer import BagWriter  # noqa: E402
from skewwind_ros.contract import sensor_topic  # noqa: E402

T0 = 1_700_000_000 * 10**9 + 123_456_789
TYPES = {"accelerometer": ("sensor_msgs/msg/Imu", msgs.Imu),
         "anemometer": ("geometry_msgs/msg/Vector3Stamped", msgs.Vector3Stamped),
         "gnss": ("geometry_msgs/msg/PointStamped", msgs.PointStamped)}


def _message(kind: str, k: int, frame: str):
    v = [0.1 * k, -1.5 - k, 9.81 + 1e-3 * k]
    t = T0 + 50_000_017 * k
    if kind == "accelerometer":
        m = msgs.imu_from_accel(v, t, frame)
        if k % 7 == 3:
            m.linear_acceleration_covariance[4 * (k % 3)] = -1.0  # that axis not measured: NaN
        return m
    return msgs.vector3_stamped(v, t, frame) if kind == "anemometer" else msgs.point_stamped(v, t, frame)


def _truth(kind: str, m) -> tuple[int, list[float], str]:
    """What a record means, from rclpy's message object (docs: covariance -1 -> the axis is NaN)."""
    if kind == "accelerometer":
        a, cov = m.linear_acceleration, m.linear_acceleration_covariance
        v = [np.nan if cov[4 * i] == -1.0 else x for i, x in enumerate((a.x, a.y, a.z))]
    else:
        p = m.vector if kind == "anemometer" else m.point
        v = [p.x, p.y, p.z]
    return msgs.ns_from_stamp(m.header.stamp), v, m.header.frame_id


def test_read_series_equals_rclpy_deserialization_of_every_record(tmp_path):
    w = BagWriter(tmp_path / "b")
    truth: dict[str, list] = {}
    for kind, (typ, cls) in TYPES.items():
        for sid in ("S1", "S22"):
            topic = sensor_topic(kind, sid)
            ch = w.add_topic(topic, typ)
            for k in range(60):
                # frame ids of every length (another CDR padding each), one of them not ASCII
                frame = "é" if k == 11 else "f" * (1 + k % 13)
                data = serialize_message(_message(kind, k, frame))
                if k in (20, 33):
                    data += bytes(4 if k == 20 else 8)  # trailing bytes: not read in place, deserialized
                w.write(ch, data, T0 + k * 1000 + (sid == "S22"))
                truth.setdefault(topic, []).append(_truth(kind, deserialize_message(data, cls)))
    w.close()
    bs = read_series(tmp_path / "b")
    assert len(bs.measured) == 6 and not bs.predicted
    for (kind, sid), s in bs.measured.items():
        rows = truth[sensor_topic(kind, sid)]
        assert s.kind == kind and s.topic == sensor_topic(kind, sid)
        np.testing.assert_array_equal(s.t_ns, [r[0] for r in rows])  # already in stamp order
        assert s.t_ns.dtype == np.int64
        np.testing.assert_array_equal(s.values, [r[1] for r in rows])  # bit for bit, NaN where -1
        assert s.frame == rows[-1][2]
    acc = bs.measured[("accelerometer", "S1")].values
    assert np.isnan(acc).sum() == sum(1 for k in range(60) if k % 7 == 3)


def test_a_record_no_reader_can_read_is_an_error_not_a_misread_value(tmp_path):
    typ, _cls = TYPES["accelerometer"]
    w = BagWriter(tmp_path / "b")
    ch = w.add_topic(sensor_topic("accelerometer", "S1"), typ)
    for k in range(5):
        data = serialize_message(_message("accelerometer", k, "s1"))
        w.write(ch, data[:-40] if k == 2 else data, T0 + k)  # record 2 truncated inside its last array
    w.close()
    with pytest.raises(Exception) as exc:
        deserialize_message(serialize_message(_message("accelerometer", 2, "s1"))[:-40], msgs.Imu)
    with pytest.raises(type(exc.value)):
        read_series(tmp_path / "b")
