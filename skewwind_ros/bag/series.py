"""Bag -> time series: the sensor topics of docs/topics.md as numpy arrays, and onto a uniform grid.

Measured topics ``/skewwind/{anemometer,accelerometer,gnss}/<id>`` and predicted topics
``/skewwind/predicted/{accelerometer,gnss}/<id>`` are decoded into per-sensor arrays stamped by their header
stamps: read in place from their CDR bytes (:func:`skewwind_ros.dashboard.cdr.stamped_rows`, the values
rclpy's deserialization gives, bit for bit), rclpy (or the recorded definitions) for a record it cannot
read in place. An Imu axis whose ``linear_acceleration_covariance`` diagonal entry is -1 ("not
measured", as :mod:`skewwind_ros.bag.import_field` writes for uniaxial sensors) becomes NaN.

Public names: :class:`Series`, :class:`BagSeries`, :func:`read_series`, :func:`to_grid`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
import json
import os
import re
from typing import Any

import numpy as np

from skewwind_ros.bag.loss import BagReport
from skewwind_ros.bag.reader import BagReader
from skewwind_ros.contract import DESCRIPTION_TOPIC, NAMESPACE, SENSOR_KINDS
from skewwind_ros.dashboard.cdr import stamped_rows

__all__ = ["Series", "BagSeries", "read_series", "to_grid"]

_TOPIC = re.compile("^" + re.escape(NAMESPACE) + r"(predicted/)?(" + "|".join(SENSOR_KINDS) + r")/([^/]+)$")


@dataclass
class Series:
    """One sensor's samples: stamps ``t_ns`` (n,) [ns], ``values`` (n, 3) [SI], ``frame`` id."""

    id: str
    kind: str
    topic: str
    t_ns: np.ndarray
    values: np.ndarray
    frame: str


@dataclass
class BagSeries:
    """Measured and predicted sensor series of a bag, by (kind, id)."""

    measured: dict[tuple[str, str], Series] = field(default_factory=dict)
    predicted: dict[tuple[str, str], Series] = field(default_factory=dict)
    description: dict[str, Any] | None = None
    provenance: dict[str, str] = field(default_factory=dict)
    report: BagReport | None = None

    def ids(self, kind: str, predicted: bool = False) -> list[str]:
        """Sensor ids of ``kind`` (measured, or predicted), sorted."""
        d = self.predicted if predicted else self.measured
        return sorted(i for k, i in d if k == kind)


#: the message type :func:`_extract` reads, per sensor kind (any other kind: ``PointStamped``)
_TYPES = {"accelerometer": "sensor_msgs/msg/Imu", "anemometer": "geometry_msgs/msg/Vector3Stamped"}


def _extract(kind: str, m: Any) -> tuple[int, tuple[float, float, float], str]:
    st = m.header.stamp
    t = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    if kind == "accelerometer":
        a, cov = m.linear_acceleration, m.linear_acceleration_covariance
        v = tuple(np.nan if cov[4 * k] == -1.0 else x for k, x in enumerate((a.x, a.y, a.z)))
    elif kind == "anemometer":
        v = (m.vector.x, m.vector.y, m.vector.z)
    else:
        v = (m.point.x, m.point.y, m.point.z)
    return t, v, m.header.frame_id


def read_series(path: str | os.PathLike[str],
                progress: Callable[[int, int], None] | None = None) -> BagSeries:
    """Read the sensor topics of a bag (tolerant reader: a damaged bag gives what survived)."""
    r = BagReader(path)
    out = BagSeries(report=r.report, provenance=dict(r.metadata.get("skewwind", {})))
    if DESCRIPTION_TOPIC in r.topics:
        for m in r.messages([DESCRIPTION_TOPIC]):
            try:
                out.description = json.loads(r.decode(m).data)
            except ValueError:
                pass
    topics = [(t, _TOPIC.match(t)) for t in r.topics]
    topics = [(t, mt) for t, mt in topics if mt]
    total = sum(r.topics[t].count for t, _ in topics)
    done = 0
    datas: dict[str, list[bytes]] = {t: [] for t, _ in topics}
    for raw in r.messages(datas):  # one pass over the bag, each topic's records in their order
        datas[raw.topic].append(raw.data)
    for topic, mt in topics:
        pred, kind, sid = bool(mt.group(1)), mt.group(2), mt.group(3)
        ts, vs, frame = _decode_topic(r, topic, kind, datas.pop(topic))
        done += len(ts)
        if progress is not None:
            progress(done, total)
        if not len(ts):
            continue
        order = np.argsort(ts, kind="stable")
        s = Series(sid, kind, topic, ts[order], vs[order], frame)
        (out.predicted if pred else out.measured)[(kind, sid)] = s
    return out


def _decode_topic(r: BagReader, topic: str, kind: str, datas: list[bytes]
                  ) -> tuple[np.ndarray, np.ndarray, str]:
    """Stamps (n,) [ns], values (n, 3) and the last message's frame id of the records ``datas`` of one
    sensor topic, in record order. The recorded types are read in place from their CDR bytes
    (:func:`stamped_rows`, no message object each: ~5-10x less CPU for the whole read); a message it cannot
    read, or a topic of another type, is deserialized (the same values, and the same error on bytes no
    reader can read)."""
    typ = r.topics[topic].type
    if typ == _TYPES.get(kind, "geometry_msgs/msg/PointStamped"):
        t_ns, vec, cov, frames, bad = stamped_rows(datas, typ)
        if kind == "accelerometer" and cov is not None:
            vec[cov == -1.0] = np.nan
    else:
        t_ns, vec = np.zeros(len(datas), np.int64), np.zeros((len(datas), 3))
        frames, bad = np.full(len(datas), None, dtype=object), np.arange(len(datas))
    if len(bad):
        dec = r.decoder(topic)
        for k in bad:
            t_ns[k], vec[k], frames[k] = _extract(kind, dec(datas[k]))
    return t_ns, vec, (frames[-1] if len(datas) else "")


def to_grid(s: Series, t0_ns: int, dt_ns: int, n: int, tol: float = 0.25) -> np.ndarray:
    """Place a series on the grid ``t0 + k dt`` (k < n): (n, 3), NaN where no sample is within ``tol*dt``.

    Raises ValueError when ``dt_ns`` is not positive.
    """
    if dt_ns <= 0:
        raise ValueError(f"grid step dt_ns must be positive, got {dt_ns}")
    out = np.full((n, 3), np.nan)
    k = np.rint((s.t_ns - t0_ns) / dt_ns).astype(np.int64)
    off = np.abs(s.t_ns - (t0_ns + k * dt_ns))
    ok = (k >= 0) & (k < n) & (off <= tol * dt_ns)
    out[k[ok]] = s.values[ok]
    return out
