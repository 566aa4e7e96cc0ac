"""Direct CDR reads of Vector3Stamped / PointStamped / Imu against rclpy's own serializer (the truth)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
import pytest

serialization = pytest.importorskip("rclpy.serialization")

from skewwind_ros import msgs as sm  # noqa: E402
from skewwind_ros.dashboard.cdr import stamped_vector  # noqa: E402

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
frame = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_0123456789", min_size=0, max_size=40)
t_ns = st.integers(0, 2**31 * 10**9 - 1)


@settings(max_examples=150, deadline=None)
@given(st.tuples(finite, finite, finite), frame, t_ns, st.sampled_from(["v3", "point", "imu"]))
def test_direct_read_equals_rclpy_serialization(v, frame_id, t, kind):
    if kind == "v3":
        msg, type_name = sm.vector3_stamped(v, t, frame_id), "geometry_msgs/msg/Vector3Stamped"
    elif kind == "point":
        msg, type_name = sm.point_stamped(v, t, frame_id), "geometry_msgs/msg/PointStamped"
    else:
        msg, type_name = sm.imu_from_accel(v, t, frame_id), "sensor_msgs/msg/Imu"
        msg.orientation.w = 0.5  # other fields must not leak into the read
        msg.angular_velocity.x = 123.0
    data = serialization.serialize_message(msg)
    ts, x, y, z = stamped_vector(data, type_name)
    assert (x, y, z) == v
    assert ts == pytest.approx((t // 10**9) + (t % 10**9) * 1e-9, abs=1e-9, rel=1e-15)


def test_bad_bytes_are_refused():
    data = serialization.serialize_message(sm.vector3_stamped([1.0, 2.0, 3.0], 5, "enu"))
    with pytest.raises(ValueError, match="truncated"):
        stamped_vector(data[:-1], "geometry_msgs/msg/Vector3Stamped")
    with pytest.raises(ValueError, match="little-endian"):
        stamped_vector(b"\x00\x00" + data[2:], "geometry_msgs/msg/Vector3Stamped")
    with pytest.raises(ValueError, match="frame_id length"):
        bad = data[:12] + (10**6).to_bytes(4, "little") + data[16:]
        stamped_vector(bad, "geometry_msgs/msg/Vector3Stamped")
    with pytest.raises(ValueError, match="no direct CDR reader"):
        stamped_vector(data, "std_msgs/msg/String")
    imu = serialization.serialize_message(sm.imu_from_accel([1.0, 2.0, 3.0], 5, "S1"))
    with pytest.raises(ValueError, match="truncated"):
        stamped_vector(imu[:200], "sensor_msgs/msg/Imu")


_TYPE = {"v3": ("geometry_msgs/msg/Vector3Stamped", sm.vector3_stamped),
         "point": ("geometry_msgs/msg/PointStamped", sm.point_stamped),
         "imu": ("sensor_msgs/msg/Imu", sm.imu_from_accel)}


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.tuples(finite, finite, finite), t_ns), min_size=1, max_size=6), frame,
       st.sampled_from(sorted(_TYPE)))
def test_records_written_in_place_deserialize_to_the_messages(rows, frame_id, kind):
    """stamped_records (the importer's writer): each row deserializes (rclpy) to the message built with that
    stamp and vector, the template's other fields kept (an Imu's unmeasured axis); stamped_rows reads it
    back."""
    import numpy as np

    from skewwind_ros.dashboard.cdr import stamped_records, stamped_rows

    type_name, build = _TYPE[kind]

    def message(v, t):
        m = build(v, t, frame_id)
        if kind == "imu":
            m.linear_acceleration_covariance[4] = -1.0
        return m

    recs = stamped_records(serialization.serialize_message(message([7.0, 8.0, 9.0], 123)), type_name,
                           np.array([t for _v, t in rows]), np.array([v for v, _t in rows]))
    cls = type(message([0.0, 0.0, 0.0], 0))
    for (v, t), r in zip(rows, recs):
        assert serialization.deserialize_message(r.tobytes(), cls) == message(v, t)
    t, vec, _cov, fr, bad = stamped_rows([r.tobytes() for r in recs], type_name)
    assert not len(bad) and list(t) == [t for _v, t in rows] and list(fr) == [frame_id] * len(rows)
    assert [tuple(x) for x in vec] == [v for v, _t in rows]


def test_records_refuse_what_they_cannot_write():
    import numpy as np

    from skewwind_ros.dashboard.cdr import stamped_records

    tmpl = serialization.serialize_message(sm.vector3_stamped([1.0, 2.0, 3.0], 5, "enu"))
    with pytest.raises(ValueError, match="stamps must be in"):
        stamped_records(tmpl, "geometry_msgs/msg/Vector3Stamped", np.array([-1]), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="stamps must be in"):
        stamped_records(tmpl, "geometry_msgs/msg/Vector3Stamped", np.array([2**31 * 10**9]), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="template"):
        stamped_records(tmpl[:-8], "geometry_msgs/msg/Vector3Stamped", np.array([1]), np.zeros((1, 3)))
