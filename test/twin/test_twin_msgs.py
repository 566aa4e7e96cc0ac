"""numpy <-> ROS message conversions (skewwind_ros.msgs): exact round trips and named rejections."""

from __future__ import annotations

import numpy as np
import pytest

msgs = pytest.importorskip("skewwind_ros.msgs")
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from skewwind_ros.contract import FLUTTER_STATUS_NAME, FORCE_TOPIC  # noqa: E402


def test_table_round_trip_through_cdr_is_exact():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((7, 11, 6))
    m = msgs.table_to_cloud(a, msgs.TABLES[FORCE_TOPIC].fields, 123_456_789_012, "bridge")
    m2 = deserialize_message(serialize_message(m), type(m))
    b = msgs.cloud_to_table(m2, msgs.TABLES[FORCE_TOPIC].fields, 11, "bridge")
    assert np.array_equal(a, b)
    assert msgs.ns_from_stamp(m2.header.stamp) == 123_456_789_012
    assert (m2.height, m2.width, m2.point_step) == (7, 11, 48)


def test_table_rejects_nan_and_names_the_field():
    a = np.zeros((2, 3, 3))
    a[1, 2, 1] = np.nan
    with pytest.raises(ValueError, match=r"\(1, 2, 'v'\)"):
        msgs.table_to_cloud(a, ("u", "v", "w"), 0, "bridge")


def test_local_table_owned_is_handed_over_without_a_copy_and_carries_the_gate_verdict():
    """owned=True: a fresh C-contiguous float64 array is the table itself (made read-only), anything else is
    copied; the producer's verdict (passed) travels with it; the checks stay (non-finite refused)."""
    from skewwind_ros.twin import gates

    fields = msgs.TABLES[FORCE_TOPIC].fields
    a = np.ones((1, 4, 6))
    key = gates.loads_key(gates.Limits())
    lt = msgs.local_table(a, fields, 5, "bridge", owned=True, passed=key)
    assert lt.table is a and not a.flags.writeable and lt.passed == key
    b = np.ones((1, 4, 12))[..., :6]  # a strided view: copied
    lt = msgs.local_table(b, fields, 5, "bridge", owned=True)
    assert not np.shares_memory(lt.table, b) and b.flags.writeable and lt.passed is None
    assert key != gates.loads_key(gates.Limits(force_npm=1e6)) and key == gates.loads_key(gates.Limits())
    with pytest.raises(ValueError, match="non-finite"):
        msgs.local_table(np.full((1, 4, 6), np.nan), fields, 5, "bridge", owned=True)


@pytest.mark.parametrize(("kw", "match"), [
    ({"width": 4}, "wrong array size"),
    ({"frame_id": "enu"}, "wrong frame"),
    ({"fields": ("a", "b", "c")}, "fields"),
])
def test_cloud_to_table_names_layout_problems(kw, match):
    m = msgs.table_to_cloud(np.ones((2, 3, 3)), ("u", "v", "w"), 0, "bridge")
    args = {"fields": ("u", "v", "w"), "width": 3, "frame_id": "bridge"} | kw
    with pytest.raises(ValueError, match=match):
        msgs.cloud_to_table(m, **args)


def test_truncated_cloud_is_rejected():
    m = msgs.table_to_cloud(np.ones((2, 3, 3)), ("u", "v", "w"), 0, "bridge")
    m.data = m.data[:-8]
    with pytest.raises(ValueError, match="inconsistent"):
        msgs.cloud_to_table(m)


def test_stamps_are_exact_integers():
    for t in (0, 1, 999_999_999, 1_000_000_000, 86_400 * 10**9 + 50_000_000):
        assert msgs.ns_from_stamp(msgs.stamp_from_ns(t)) == t
    with pytest.raises(ValueError):
        msgs.stamp_from_ns(-1)


def test_imu_conventions():
    m = msgs.imu_from_accel([0.1, -0.2, 0.3], 5, "A1")
    assert m.orientation_covariance[0] == -1.0 and m.angular_velocity_covariance[0] == -1.0
    assert m.header.frame_id == "A1"
    assert np.allclose(msgs.accel_from_imu(m), [0.1, -0.2, 0.3])


def test_quaternion_rotates_like_the_matrix():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, _r = np.linalg.qr(rng.standard_normal((3, 3)))
        R = q * np.sign(np.linalg.det(q))
        t = msgs.transform_stamped("enu", "bridge", [1, 2, 3], R, 0).transform.rotation
        x, y, z, w = t.x, t.y, t.z, t.w
        Rq = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                       [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                       [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        assert np.allclose(Rq, R, atol=1e-12)


def test_polar_keeps_inf_and_rejects_nan():
    m = msgs.polar_cloud(np.array([0.0, 1.0]), np.array([60.0, np.inf]), np.array([np.inf, 70.0]), 0)
    p = msgs.polar_from_cloud(deserialize_message(serialize_message(m), type(m)))
    assert p["U_cr_3d"][1] == np.inf and p["U_cr_2d"][1] == 70.0
    with pytest.raises(ValueError, match="NaN"):
        msgs.polar_cloud(np.zeros(1), np.array([np.nan]), np.zeros(1), 0)


def test_diagnostic_values_are_strings_with_inf():
    s = msgs.diagnostic_status(FLUTTER_STATUS_NAME, msgs.WARN, "x", {"margin": float("inf"), "ok": True})
    assert msgs.diagnostic_values(s) == {"margin": "inf", "ok": "true"}


def test_local_table_reads_as_its_cloud_and_packs_to_the_same_bytes():
    """The composed mode's in-process hand-over (msgs.local_table): cloud_to_table gives the table of the
    PointCloud2 that table_to_cloud makes (bit for bit, read-only, a copy of the producer's array), and its
    PointCloud2 serialises to the very bytes of table_to_cloud's."""
    rng = np.random.default_rng(1)
    a = rng.standard_normal((3, 5, 6))
    fields = msgs.TABLES[FORCE_TOPIC].fields
    lt = msgs.local_table(a, fields, 1_500_000_001, "bridge")
    ref = msgs.table_to_cloud(a, fields, 1_500_000_001, "bridge")
    got = msgs.cloud_to_table(lt, fields, 5, "bridge")
    assert np.array_equal(got, msgs.cloud_to_table(ref, fields, 5, "bridge")) and not got.flags.writeable
    a[0, 0, 0] = 99.0  # the producer reuses its array: the handed-over table keeps the published values
    assert got[0, 0, 0] != 99.0
    assert msgs.ns_from_stamp(lt.header.stamp) == 1_500_000_001 and (lt.height, lt.width) == (3, 5)
    assert lt.to_cloud() == ref  # field by field (serialized bytes carry uninitialised CDR padding)


@pytest.mark.parametrize(("kw", "match"), [
    ({"width": 4}, "wrong array size"),
    ({"frame_id": "enu"}, "wrong frame"),
    ({"fields": ("a", "b", "c")}, "fields"),
])
def test_local_table_names_layout_problems_as_a_cloud(kw, match):
    lt = msgs.local_table(np.ones((2, 3, 3)), ("u", "v", "w"), 0, "bridge")
    args = {"fields": ("u", "v", "w"), "width": 3, "frame_id": "bridge"} | kw
    with pytest.raises(ValueError, match=match):
        msgs.cloud_to_table(lt, **args)


def test_local_table_refuses_what_table_to_cloud_refuses():
    a = np.zeros((2, 3, 3))
    a[1, 2, 1] = np.inf
    with pytest.raises(ValueError, match=r"\(1, 2, 'v'\)"):
        msgs.local_table(a, ("u", "v", "w"), 0, "bridge")
    with pytest.raises(ValueError, match="shape"):
        msgs.local_table(np.zeros((2, 3)), ("u", "v", "w"), 0, "bridge")
    with pytest.raises(ValueError, match="non-negative"):
        msgs.local_table(np.zeros((1, 3, 3)), ("u", "v", "w"), -1, "bridge")


def test_intra_publish_table_hands_over_arrays_and_packs_only_for_outside_subscribers():
    """nodes.intra.publish_table: in-process subscribers get a LocalTable in publish order; the middleware
    publisher gets table_to_cloud's PointCloud2 only while it has a subscriber outside the process."""
    from skewwind_ros.nodes import intra

    class Pub:  # a middleware publisher's stand-in
        def __init__(self):
            self.subs, self.sent = 0, []

        def get_subscription_count(self):
            return self.subs

        def publish(self, m):
            self.sent.append(m)

    reg, mw, got = intra.IntraProcess(), Pub(), []
    pub = reg.publisher(mw, FORCE_TOPIC)
    reg.subscription(None, FORCE_TOPIC, got.append)
    fields = msgs.TABLES[FORCE_TOPIC].fields
    a = np.arange(12.0).reshape(1, 2, 6)
    intra.publish_table(pub, FORCE_TOPIC, a, 7, "bridge")
    mw.subs = 1
    intra.publish_table(pub, FORCE_TOPIC, a + 1, 8, "bridge")
    assert reg.drain() == 2
    assert [isinstance(m, msgs.LocalTable) for m in got] == [True, True]
    assert [msgs.ns_from_stamp(m.header.stamp) for m in got] == [7, 8]
    assert np.array_equal(msgs.cloud_to_table(got[1], fields, 2, "bridge"), a + 1)
    assert len(mw.sent) == 1
    assert mw.sent[0] == msgs.table_to_cloud(a + 1, fields, 8, "bridge")  # field by field, not padding bytes
    plain = Pub()  # not composed: a plain publisher gets the PointCloud2
    intra.publish_table(plain, FORCE_TOPIC, a, 9, "bridge")
    assert plain.sent[0] == msgs.table_to_cloud(a, fields, 9, "bridge")
