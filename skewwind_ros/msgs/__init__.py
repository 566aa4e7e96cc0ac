"""numpy <-> ROS 2 message conversion for skewwind_ros, in one place (layouts: docs/topics.md).

The topic names, types and table layouts are the contract's (:mod:`skewwind_ros.contract`; ``TABLES`` and
``TableLayout`` are re-exported here); the QoS profiles are in :mod:`skewwind_ros.msgs.qos`.

Only standard message types are used (std_msgs, geometry_msgs, sensor_msgs, diagnostic_msgs, rosgraph_msgs),
so bags of these topics are readable by tools that do not have this package.

Batched tables
--------------
Arrays of samples x items x components travel as ``sensor_msgs/PointCloud2`` with

* ``height`` = number of time samples (rows, oldest first), ``width`` = number of items (elements, nodes or
  sensors, in the order of the static description), one ``FLOAT64`` field per component (named, e.g.
  ``u, v, w`` or ``fx .. mz``), little endian, dense (``point_step = 8 * n_fields``);
* ``header.stamp`` = the time of the FIRST row; rows are ``dt`` apart where ``dt`` is stated per topic;
* ``header.frame_id`` = the frame of the vectors.

:func:`table_to_cloud` / :func:`cloud_to_table` are the only places that know this layout. Stamps are built
from integer nanoseconds (:func:`stamp_from_ns`) so that lockstep runs are bit-identical.

Public names
------------
``TABLES`` (topic -> :class:`TableLayout`), ``table_to_cloud``, ``cloud_to_table``, ``stamp_from_ns``,
``ns_from_stamp``, ``vector3_stamped``, ``vector3_from_msg``, ``imu_from_accel``, ``accel_from_imu``,
``point_stamped``, ``point_from_msg``, ``diagnostic_status``, ``diagnostic_array``, ``diagnostic_values``,
``clock_msg``, ``json_string``, ``transform_stamped``, ``pose_array``, ``polar_cloud``, ``polar_from_cloud``;
``LocalTable`` and ``local_table`` (the composed mode's in-process hand-over of a table, no bytes).
"""

from __future__ import annotations

import array
from collections.abc import Mapping, Sequence
import json
import math
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    Point,
    PointStamped,
    Pose,
    PoseArray,
    Quaternion,
    TransformStamped,
    Vector3Stamped,
)
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, PointCloud2, PointField
from std_msgs.msg import Header, String

from skewwind_ros.contract import TABLES, TableLayout

__all__ = [
    "TABLES", "TableLayout", "table_to_cloud", "cloud_to_table", "stamp_from_ns", "ns_from_stamp",
    "vector3_stamped", "vector3_from_msg", "imu_from_accel", "accel_from_imu", "point_stamped",
    "point_from_msg", "diagnostic_status", "diagnostic_array", "diagnostic_values", "clock_msg",
    "json_string", "transform_stamped", "pose_array", "polar_cloud", "polar_from_cloud", "OK", "WARN",
    "ERROR", "STALE", "LocalTable", "local_table",
]

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE

_NS = 1_000_000_000


def stamp_from_ns(t_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (exact; no float rounding)."""
    t_ns = int(t_ns)
    if t_ns < 0:
        raise ValueError(f"stamp must be non-negative, got t_ns={t_ns}")
    return Time(sec=t_ns // _NS, nanosec=t_ns % _NS)


def ns_from_stamp(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _header(t_ns: int, frame_id: str) -> Header:
    return Header(stamp=stamp_from_ns(t_ns), frame_id=frame_id)


def _check_table(a: np.ndarray, fields) -> None:
    """ValueError unless ``a`` is (T, N, len(fields)) and finite (the one check of every published table)."""
    if a.ndim != 3 or a.shape[2] != len(fields):
        raise ValueError(f"table must have shape (T, N, {len(fields)}) for fields {list(fields)}, "
                         f"got {a.shape}")
    if not _all_finite(a):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"table has a non-finite value at (row, item, field)=({bad[0]}, {bad[1]}, "
                         f"{fields[bad[2]]!r}); refusing to publish NaN/inf")

def table_to_cloud(table: np.ndarray, fields: Sequence[str], t_ns: int, frame_id: str) -> PointCloud2:
    """Pack a (T, N, C) float64 table into a PointCloud2 (rows = samples, columns = items).

    Parameters
    ----------
    table : ndarray, shape (T, N, C)
        Samples x items x components, finite float values (NaN/inf rejected).
    fields : sequence of str, length C
        Component names.
    t_ns : int
        Stamp of the first row [ns].
    frame_id : str
        Frame of the vectors.
    """
    a = np.ascontiguousarray(table, dtype="<f8")
    _check_table(a, fields)
    m = PointCloud2()
    m.header = _header(t_ns, frame_id)
    m.height, m.width = int(a.shape[0]), int(a.shape[1])
    m.fields = _point_fields(fields)
    m.is_bigendian = False
    m.point_step = 8 * len(fields)
    m.row_step = m.point_step * m.width
    m.is_dense = True
    _set_data(m, a)
    return m


#: the PointField descriptions of each field tuple, built once (a PointField costs ~4 us to build, more
#: than packing a one-row table): every message gets its own list of the shared, never modified, fields
_POINT_FIELDS: dict[tuple[str, ...], tuple[PointField, ...]] = {}


def _point_fields(fields: Sequence[str]) -> list[PointField]:
    key = tuple(str(n) for n in fields)
    pf = _POINT_FIELDS.get(key)
    if pf is None:
        pf = _POINT_FIELDS[key] = tuple(PointField(name=n, offset=8 * k, datatype=PointField.FLOAT64, count=1)
                                        for k, n in enumerate(key))
    return list(pf)


def _all_finite(a: np.ndarray) -> bool:
    """Every value of ``a`` finite: its smallest and largest values are (NaN and inf are among them), by two
    reductions without a temporary array or an error-state context; True for an empty ``a``."""
    return not a.size or (math.isfinite(a.min()) and math.isfinite(a.max()))


def _set_data(m: PointCloud2, a: np.ndarray) -> None:
    """``m.data`` = the bytes of the C-contiguous array ``a``, copied once (``a.tobytes()`` through the
    generated setter copies them twice); with ROS_PYTHON_CHECK_FIELDS=1 the checking setter is used."""
    buf = array.array("B")
    buf.frombytes(memoryview(a).cast("B"))
    if getattr(m, "_check_fields", True):
        m.data = buf
    else:
        m._data = buf


def cloud_to_table(msg: PointCloud2 | LocalTable, fields: Sequence[str] | None = None,
                   width: int | None = None, frame_id: str | None = None) -> np.ndarray:
    """Unpack a PointCloud2 written by :func:`table_to_cloud` into a (T, N, C) float64 array.

    Raises ValueError naming the problem when the layout differs from what is expected (field names, item
    count ``width``, ``frame_id``), when the byte count is inconsistent, or when a value is NaN/inf.
    The array is a read-only view of the message's bytes (copy it to modify it). A :class:`LocalTable` (the
    composed mode's in-process hand-over) gives its read-only table after the same layout checks.
    """
    if isinstance(msg, LocalTable):
        return _local_to_table(msg, fields, width, frame_id)
    names = tuple(f.name for f in msg.fields)
    if fields is not None and names != tuple(fields):
        raise ValueError(f"fields {list(names)} differ from the expected {list(fields)}")
    if any(f.datatype != PointField.FLOAT64 or f.offset != 8 * k for k, f in enumerate(msg.fields)):
        raise ValueError("every field must be FLOAT64 at offset 8*k (dense float64 layout)")
    if width is not None and msg.width != width:
        raise ValueError(f"wrong array size: width {msg.width} items, expected {width}")
    if frame_id is not None and msg.header.frame_id != frame_id:
        raise ValueError(f"wrong frame {msg.header.frame_id!r}, expected {frame_id!r}")
    c = len(names)
    if msg.point_step != 8 * c or len(msg.data) != msg.height * msg.width * 8 * c or msg.is_bigendian:
        raise ValueError(f"inconsistent cloud: {len(msg.data)} bytes for {msg.height}x{msg.width}x{c} "
                         "float64")
    a = np.frombuffer(msg.data, dtype="<f8").reshape(msg.height, msg.width, c)
    if not _all_finite(a):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise ValueError(f"non-finite value at (row, item, field)=({bad[0]}, {bad[1]}, {names[bad[2]]!r})")
    a.flags.writeable = False  # a view of the message: several in-process subscribers may share it
    return a


def vector3_stamped(v: Sequence[float], t_ns: int, frame_id: str) -> Vector3Stamped:
    """geometry_msgs/Vector3Stamped from a 3-vector."""
    m = Vector3Stamped()
    m.header = _header(t_ns, frame_id)
    m.vector.x, m.vector.y, m.vector.z = (float(v[0]), float(v[1]), float(v[2]))
    return m


def vector3_from_msg(msg: Vector3Stamped) -> np.ndarray:
    """(3,) float64 from a Vector3Stamped (NaN passes through: callers check)."""
    return np.array([msg.vector.x, msg.vector.y, msg.vector.z])


def imu_from_accel(a: Sequence[float], t_ns: int, frame_id: str) -> Imu:
    """sensor_msgs/Imu carrying only a dynamic linear acceleration [m/s^2] (gravity removed).

    Orientation and angular velocity are not provided: ``orientation_covariance[0] = -1`` and
    ``angular_velocity_covariance[0] = -1`` (REP-145 convention for "not available").
    """
    m = Imu()
    m.header = _header(t_ns, frame_id)
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
        float(a[0]), float(a[1]), float(a[2]))
    m.orientation_covariance[0] = -1.0
    m.angular_velocity_covariance[0] = -1.0
    return m


def accel_from_imu(msg: Imu) -> np.ndarray:
    """(3,) linear acceleration [m/s^2] of an Imu message."""
    a = msg.linear_acceleration
    return np.array([a.x, a.y, a.z])


def point_stamped(p: Sequence[float], t_ns: int, frame_id: str) -> PointStamped:
    """geometry_msgs/PointStamped (a displacement [m] in ``frame_id``)."""
    m = PointStamped()
    m.header = _header(t_ns, frame_id)
    m.point.x, m.point.y, m.point.z = (float(p[0]), float(p[1]), float(p[2]))
    return m


def point_from_msg(msg: PointStamped) -> np.ndarray:
    """(3,) float64 of a PointStamped."""
    return np.array([msg.point.x, msg.point.y, msg.point.z])


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf" if v < 0 else "nan")
    return str(v)


def diagnostic_status(name: str, level: int, message: str, values: Mapping[str, Any] | None = None,
                      hardware_id: str = "") -> DiagnosticStatus:
    """diagnostic_msgs/DiagnosticStatus; values become KeyValue strings (floats with repr precision)."""
    lv = level if isinstance(level, bytes) else bytes([int(level)])
    s = DiagnosticStatus(level=lv, name=name, message=message, hardware_id=hardware_id)
    s.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in (values or {}).items()]
    return s


def diagnostic_array(statuses: Sequence[DiagnosticStatus], t_ns: int) -> DiagnosticArray:
    """diagnostic_msgs/DiagnosticArray stamped at ``t_ns``."""
    return DiagnosticArray(header=_header(t_ns, ""), status=list(statuses))


def diagnostic_values(status: DiagnosticStatus) -> dict[str, str]:
    """KeyValue list of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}


def clock_msg(t_ns: int) -> Clock:
    """rosgraph_msgs/Clock at ``t_ns``."""
    return Clock(clock=stamp_from_ns(t_ns))


def json_string(obj: Any) -> String:
    """std_msgs/String holding compact JSON (non-finite floats rejected)."""
    return String(data=json.dumps(obj, separators=(",", ":"), allow_nan=False))


def _quat_from_matrix(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) unit quaternion of a proper rotation matrix (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        return (float((R[2, 1] - R[1, 2]) / s), float((R[0, 2] - R[2, 0]) / s),
                float((R[1, 0] - R[0, 1]) / s), 0.25 * s)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    q[3] = (R[k, j] - R[j, k]) / s
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def transform_stamped(parent: str, child: str, translation: Sequence[float], R: np.ndarray,
                      t_ns: int) -> TransformStamped:
    """geometry_msgs/TransformStamped: pose of ``child`` in ``parent`` (R maps child vectors to parent)."""
    m = TransformStamped()
    m.header = _header(t_ns, parent)
    m.child_frame_id = child
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = map(float, translation)
    qx, qy, qz, qw = _quat_from_matrix(R)
    m.transform.rotation.x, m.transform.rotation.y, m.transform.rotation.z, m.transform.rotation.w = (
        qx, qy, qz, qw)
    return m


def pose_array(positions: np.ndarray, rotations: np.ndarray | None, t_ns: int, frame_id: str) -> PoseArray:
    """geometry_msgs/PoseArray of N frames: positions (N, 3) [m], rotations (N, 3, 3) child->frame_id."""
    positions = np.asarray(positions, dtype=float)
    m = PoseArray(header=_header(t_ns, frame_id))
    poses = []
    for k in range(positions.shape[0]):  # static description, once per (re)configuration
        q = (0.0, 0.0, 0.0, 1.0) if rotations is None else _quat_from_matrix(rotations[k])
        poses.append(Pose(position=Point(x=float(positions[k, 0]), y=float(positions[k, 1]),
                                         z=float(positions[k, 2])),
                          orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])))
    m.poses = poses
    return m


_POLAR_FIELDS = ("beta_G", "U_cr_3d", "U_cr_2d")


def polar_cloud(beta_G: np.ndarray, U_cr_3d: np.ndarray, U_cr_2d: np.ndarray, t_ns: int) -> PointCloud2:
    """The U_cr polar as a PointCloud2 (one point per direction; ``+inf`` = no flutter below U_max).

    Unlike :func:`table_to_cloud`, +inf is allowed here (it is a meaningful value); NaN is rejected.
    """
    a = np.stack([np.asarray(beta_G, float), np.asarray(U_cr_3d, float), np.asarray(U_cr_2d, float)], -1)
    if np.isnan(a).any():
        raise ValueError("U_cr polar contains NaN; use +inf for 'no flutter below U_max'")
    m = table_to_cloud(np.nan_to_num(a, posinf=0.0)[None], _POLAR_FIELDS, t_ns, "bridge")
    m.data = np.ascontiguousarray(a[None], dtype="<f8").tobytes()
    m.is_dense = True
    return m


def polar_from_cloud(msg: PointCloud2) -> dict[str, np.ndarray]:
    """Inverse of :func:`polar_cloud`: dict of (D,) arrays."""
    names = tuple(f.name for f in msg.fields)
    if names != _POLAR_FIELDS:
        raise ValueError(f"polar fields {list(names)} differ from {list(_POLAR_FIELDS)}")
    a = np.frombuffer(msg.data, dtype="<f8").reshape(-1, 3)
    return {n: a[:, k].copy() for k, n in enumerate(_POLAR_FIELDS)}


# ------------------------------------------------------------------------------ in-process hand-over
class _Stamp:
    """The ``sec``/``nanosec`` of a stamp (what :func:`ns_from_stamp` reads), without a message object."""

    __slots__ = ("sec", "nanosec")

    def __init__(self, t_ns: int):
        self.sec, self.nanosec = divmod(t_ns, _NS)


_F8 = np.dtype("<f8")


class _LocalHeader:
    __slots__ = ("stamp", "frame_id")

    def __init__(self, t_ns: int, frame_id: str):
        self.stamp, self.frame_id = _Stamp(t_ns), frame_id


class LocalTable:
    """A batched table handed between the stages of one process (the composed mode,
    :mod:`skewwind_ros.nodes.intra`): what a :func:`table_to_cloud` PointCloud2 carries (``header.stamp``,
    ``header.frame_id``, ``height``, ``width``, the field names) with the values as a read-only (T, N, C)
    float64 array instead of bytes. Built by :func:`local_table`, read by :func:`cloud_to_table`;
    :meth:`to_cloud` packs it into the PointCloud2 that :func:`table_to_cloud` gives for the same table
    (byte for byte).
    """

    __slots__ = ("table", "fields", "header", "height", "width", "_t_ns", "passed")

    def __init__(self, table: np.ndarray, fields: tuple[str, ...], t_ns: int, frame_id: str,
                 passed: tuple | None = None):
        self.table, self.fields, self._t_ns = table, fields, t_ns
        self.header = _LocalHeader(t_ns, frame_id)
        self.height, self.width = table.shape[0], table.shape[1]
        #: what the producer's plausibility gate verified on every row (e.g. ``twin.gates.loads_key``), so
        #: a consumer in the same process with the same limits need not gate again; None: nothing
        self.passed = passed

    def to_cloud(self) -> PointCloud2:
        """The PointCloud2 of this table (:func:`table_to_cloud`)."""
        return table_to_cloud(self.table, self.fields, self._t_ns, self.header.frame_id)


def local_table(table: np.ndarray, fields: Sequence[str], t_ns: int, frame_id: str, *, owned: bool = False,
                passed: tuple | None = None) -> LocalTable:
    """A :class:`LocalTable` of a (T, N, C) table: the checks of :func:`table_to_cloud` (shape, finite
    values: the same ValueError), the values copied once (the producer may reuse its array) into a read-only
    float64 array; ``t_ns`` [ns] the stamp of the first row. ``owned``: the producer hands its (fresh)
    array over and never writes to it again: no copy when it is C-contiguous float64 (it is made read-only).
    ``passed``: :attr:`LocalTable.passed`."""
    fields = tuple(fields)
    if owned and isinstance(table, np.ndarray) and table.dtype == _F8 and table.flags.c_contiguous:
        a = table
    else:
        a = np.array(table, dtype="<f8", order="C")  # a copy
    _check_table(a, fields)
    t_ns = int(t_ns)
    if t_ns < 0:
        raise ValueError(f"stamp must be non-negative, got t_ns={t_ns}")
    a.flags.writeable = False  # one object may serve several in-process subscribers
    return LocalTable(a, fields, t_ns, frame_id, passed)


def _local_to_table(msg: LocalTable, fields: Sequence[str] | None, width: int | None,
                    frame_id: str | None) -> np.ndarray:
    """:func:`cloud_to_table` of a :class:`LocalTable`: the same layout checks and errors (its values were
    checked finite when it was built)."""
    if fields is not None and msg.fields != tuple(fields):
        raise ValueError(f"fields {list(msg.fields)} differ from the expected {list(fields)}")
    if width is not None and msg.width != width:
        raise ValueError(f"wrong array size: width {msg.width} items, expected {width}")
    if frame_id is not None and msg.header.frame_id != frame_id:
        raise ValueError(f"wrong frame {msg.header.frame_id!r}, expected {frame_id!r}")
    return msg.table
