"""Direct reads of the three per-sample stream types from their CDR bytes (no message objects).

The zenoh bridge receives messages serialized (rclpy ``raw=True``); for its summaries it needs only the stamp
and one 3-vector of each ``geometry_msgs/Vector3Stamped``, ``geometry_msgs/PointStamped`` and
``sensor_msgs/Imu`` (``linear_acceleration``). Building the full Python message costs ~10x more than reading
those numbers in place. Layout (OMG CDR / XCDR1 as written by ROS 2 rmw, little endian; alignment is
relative to the byte after the 4-byte encapsulation header)::

    [00 01 00 00] header.stamp.sec:int32 header.stamp.nanosec:uint32 frame_id:(uint32 n, n bytes incl. NUL)
    <pad to 8>  Vector3Stamped.vector / PointStamped.point: 3 float64
                Imu: orientation 4 f64, orientation_covariance 9 f64, angular_velocity 3 f64,
                     angular_velocity_covariance 9 f64, linear_acceleration 3 f64, ...

Anything else (big-endian encapsulation, truncated bytes, implausible string length) raises ValueError;
the caller then falls back to ``rclpy.serialization.deserialize_message`` or rejects the input.

Batches: :func:`stamped_rows` reads many records of one type at once (the modal tracker's ingestion and
:func:`skewwind_ros.bag.series.read_series`); :func:`stamped_records` writes many from one serialized
template (``skewwind import``), byte for byte what rclpy serializes (its padding bytes zero).
"""

from __future__ import annotations

from collections.abc import Sequence
import struct

import numpy as np

_HEAD = struct.Struct("<iII")
_VEC = struct.Struct("<ddd")
#: byte offset of linear_acceleration after the aligned start of Imu's first float64 field
_IMU_ACCEL = 8 * (4 + 9 + 3 + 9)
#: offset [bytes] of the 3-vector after the aligned body start, per ROS type
VECTOR_OFFSET = {
    "geometry_msgs/msg/Vector3Stamped": 0,
    "geometry_msgs/msg/PointStamped": 0,
    "sensor_msgs/msg/Imu": _IMU_ACCEL,
}
_MAX_FRAME_ID = 256


def stamped_vector(data: bytes, type_name: str) -> tuple[float, float, float, float]:
    """(t [s], x, y, z) of a serialized Vector3Stamped / PointStamped / Imu (linear acceleration).

    Raises
    ------
    ValueError
        Unsupported type or encapsulation, or bytes inconsistent with the layout.
    """
    off = VECTOR_OFFSET.get(type_name)
    if off is None:
        raise ValueError(f"no direct CDR reader for {type_name!r}")
    if len(data) < 16 or data[0] != 0 or data[1] != 1:
        raise ValueError("not little-endian CDR (encapsulation 00 01) or too short")
    sec, nsec, n = _HEAD.unpack_from(data, 4)
    if n < 1 or n > _MAX_FRAME_ID:
        raise ValueError(f"implausible frame_id length {n}")
    if data[4 + 12 + n - 1] != 0 if len(data) >= 16 + n else True:
        raise ValueError("frame_id is not NUL-terminated (bytes inconsistent with the layout)")
    if nsec >= 1_000_000_000:
        raise ValueError(f"stamp nanosec {nsec} >= 1e9")
    body = 12 + n
    body = (body + 7) & ~7
    pos = 4 + body + off
    if len(data) < pos + 24:
        raise ValueError(f"{type_name} CDR of {len(data)} bytes is truncated")
    x, y, z = _VEC.unpack_from(data, pos)
    return sec + nsec * 1e-9, x, y, z


#: bytes from the vector's start to the end of the message, per type (Imu: linear_acceleration and its
#: covariance, the message's last fields)
_TAIL = {"geometry_msgs/msg/Vector3Stamped": 24, "geometry_msgs/msg/PointStamped": 24,
         "sensor_msgs/msg/Imu": _IMU_ACCEL + 8 * (3 + 9)}


def stamped_rows(datas: Sequence[bytes], type_name: str
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray, np.ndarray]:
    """Stamps, 3-vectors and frame ids of many serialized messages of one type at once (no message objects).

    Parameters
    ----------
    datas : sequence of bytes
        CDR of each message (a bag's records, rclpy ``raw=True``), in arrival order.
    type_name : str
        One of :data:`VECTOR_OFFSET` (``Vector3Stamped``, ``PointStamped``, ``Imu``).

    Returns
    -------
    t_ns : (m,) int64
        Header stamps [ns].
    vec : (m, 3) float
        The vector (``Imu``: ``linear_acceleration`` [m/s^2]).
    cov : (m, 3) float or None
        ``Imu``: the diagonal of ``linear_acceleration_covariance`` (< 0: the axis is not measured); None
        for the other types.
    frame : (m,) object
        ``header.frame_id`` of each message.
    bad : (k,) int
        Indices of messages this reader cannot read in place (another encapsulation, an inconsistent
        length or frame id, a frame id that is not NUL-free UTF-8, a nanosecond field >= 1e9): their rows
        are zeros and their frame ``None``; the caller deserializes them (and meets the error there).

    Messages of one length are read in one :func:`numpy.frombuffer` (a topic's frame id, hence its length,
    is normally constant); the values are the bytes rclpy's deserialization reads, bit for bit.
    """
    off = VECTOR_OFFSET.get(type_name)
    if off is None:
        raise ValueError(f"no direct CDR reader for {type_name!r}")
    tail = _TAIL[type_name]
    m = len(datas)
    t_ns = np.zeros(m, np.int64)
    vec = np.zeros((m, 3))
    cov = np.zeros((m, 3)) if type_name == "sensor_msgs/msg/Imu" else None
    frame = np.full(m, None, dtype=object)
    lens = np.fromiter(map(len, datas), np.int64, m)
    bad: list[np.ndarray] = []
    for L in np.unique(lens):
        idx = np.flatnonzero(lens == L)
        body = int(L) - 4 - tail  # aligned start of the first float64 field, after the 4-byte header
        if body < 16 or body % 8:
            bad.append(idx)
            continue
        A = np.frombuffer(b"".join([datas[k] for k in idx]), np.uint8).reshape(len(idx), int(L))
        n = A[:, 12:16].copy().view("<u4")[:, 0].astype(np.int64)
        nsec = A[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64)
        ok = (A[:, 0] == 0) & (A[:, 1] == 1) & (n >= 1) & (((12 + n + 7) & ~7) == body) \
            & (nsec < 1_000_000_000)
        ok[ok] = A[np.flatnonzero(ok), 15 + n[ok]] == 0  # the frame id's NUL
        # frame ids: each distinct (length, bytes up to the body) once; not NUL-free UTF-8 -> not read here
        keys = np.ascontiguousarray(A[:, 12:4 + body]).view(np.dtype((np.void, body - 8)))[:, 0]
        uniq, inv = np.unique(keys[ok], return_inverse=True)
        names = []
        for u in uniq:
            raw = bytes(u)[4:4 + int.from_bytes(bytes(u)[:4], "little") - 1]
            try:
                names.append(None if b"\0" in raw else raw.decode("utf-8"))
            except UnicodeDecodeError:
                names.append(None)
        sel = np.flatnonzero(ok)
        fr = np.array(names, dtype=object)[inv.ravel()] if len(sel) else np.zeros(0, object)
        unread = np.equal(fr, None)
        ok[sel[unread]] = False
        fr = fr[~unread]
        bad.append(idx[~ok])
        g, A = idx[ok], A[ok]
        if not len(g):
            continue
        frame[g] = fr
        t_ns[g] = A[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64) * 1_000_000_000 + nsec[ok]
        p = 4 + body + off
        vec[g] = A[:, p:p + 24].copy().view("<f8")
        if cov is not None:
            cov[g] = A[:, p + 24:p + 96].copy().view("<f8")[:, [0, 4, 8]]
    return t_ns, vec, cov, frame, np.concatenate(bad) if bad else np.zeros(0, int)


def stamped_records(template: bytes, type_name: str, t_ns: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Many serialized messages at once from one serialized ``template``: its bytes with each row's stamp and
    3-vector written in place (the inverse of :func:`stamped_rows`; the writer's side of a recording).

    Parameters
    ----------
    template : bytes
        A message of ``type_name`` serialized by rclpy, with the frame id and every other field the records
        keep (an Imu's covariances); its stamp and vector are replaced.
    type_name : str
        One of :data:`VECTOR_OFFSET`.
    t_ns : (n,) int
        Header stamps [ns], in [0, 2**31 s) (the int32 seconds of ``builtin_interfaces/Time``).
    vec : (n, 3) float
        The vectors (``Imu``: ``linear_acceleration``).

    Returns
    -------
    (n, len(template)) uint8
        Row ``k`` is, byte for byte, what rclpy serializes for the template with stamp ``t_ns[k]`` and
        vector ``vec[k]``.

    Raises
    ------
    ValueError
        A template this module cannot read in place, or a stamp outside the range.
    """
    _t, _v, _c, _f, bad = stamped_rows([template], type_name)
    if len(bad):
        raise ValueError(f"template is not a {type_name} this reader can read in place")
    t = np.asarray(t_ns, np.int64)
    if t.size and (t.min() < 0 or t.max() >= 2**31 * 1_000_000_000):
        raise ValueError("stamps must be in [0, 2**31 s)")
    body = (12 + int.from_bytes(template[12:16], "little") + 7) & ~7
    tmpl = np.frombuffer(template, np.uint8).copy()
    tmpl[16 + int.from_bytes(template[12:16], "little"):4 + body] = 0  # CDR padding: zeros (rclpy may leave
    out = np.tile(tmpl, (len(t), 1))                                  # whatever its buffer held there)
    out[:, 4:8] = (t // 1_000_000_000).astype("<i4").view(np.uint8).reshape(-1, 4)
    out[:, 8:12] = (t % 1_000_000_000).astype("<u4").view(np.uint8).reshape(-1, 4)
    p = 4 + body + VECTOR_OFFSET[type_name]
    out[:, p:p + 24] = np.ascontiguousarray(vec, "<f8").view(np.uint8).reshape(-1, 24)
    return out
