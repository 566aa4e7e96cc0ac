"""What a bag holds, as ``ros2 bag info`` shows it (rosbag2 Kilted's layout), plus rates, offered QoS,
provenance and the loss account.

:func:`bag_info` reads any MCAP bag with the tolerant :class:`~skewwind_ros.bag.reader.BagReader` (so a
damaged bag is described with what it lost) and :meth:`BagInfo.text` prints it. The layout is rosbag2's
(``format_bag_metadata``): ``Files``, ``Bag size``, ``Storage id``, ``ROS Distro``, ``Duration``, ``Start``,
``End``, ``Messages``, ``Topic information`` with one ``Topic: <name> | Type: <type> | Count: <n> |
Serialization Format: <fmt>`` line per topic, values from column 20; then what rosbag2 does not print:
``Compression`` (chunk compressions), the per-topic ``Rate`` (log-time rate [Hz]: (count - 1) / (last -
first)), with ``verbose`` the offered QoS of every topic's publishers, ``Provenance`` (the twin's metadata:
the ``skewwind`` record / ``custom_data``) and ``Loss`` (the account of :mod:`skewwind_ros.bag.loss`, with
every damaged region when the bag is not intact). Times as rosbag2 prints them: local time, and seconds
since the epoch in parentheses, to the nanosecond.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import datetime as _dt
import os
from pathlib import Path
from typing import Any

from skewwind_ros.bag.loss import BagReport
from skewwind_ros.bag.reader import BagReader
from skewwind_ros.configkit import ConfigError, parse_yaml

__all__ = ["BagInfo", "TopicSummary", "bag_info", "format_size"]

#: rosbag2's value column (the longest label, "Topic information: ", plus nothing)
_COL = 19


@dataclass
class TopicSummary:
    """One topic: type, recovered count, serialization format, log-time rate [Hz] (None below 2 messages)
    and the offered QoS profiles (dicts, as recorded)."""

    name: str
    type: str
    count: int
    serialization_format: str
    rate_hz: float | None
    qos: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class BagInfo:
    """A bag's summary (see the module docstring); ``start_ns``/``end_ns`` are log times [ns]."""

    path: str
    files: list[str]
    size_bytes: int
    storage_id: str
    ros_distro: str
    start_ns: int
    end_ns: int
    messages: int
    compression: dict[str, int]
    topics: list[TopicSummary]
    provenance: dict[str, str]
    report: BagReport

    @property
    def duration_s(self) -> float:
        """Log-time span [s] of the recovered messages."""
        return (self.end_ns - self.start_ns) / 1e9

    def text(self, verbose: bool = False) -> str:
        """rosbag2's ``ros2 bag info`` layout, then rates, QoS (``verbose``), provenance and loss."""
        rows: list[tuple[str, list[str]]] = [
            ("Files:", self.files or [""]),
            ("Bag size:", [format_size(self.size_bytes)]),
            ("Storage id:", [self.storage_id]),
            ("ROS Distro:", [self.ros_distro or "unknown"]),
            ("Duration:", [f"{_secs(self.end_ns - self.start_ns)}s"]),
            ("Start:", [_time(self.start_ns)]),
            ("End:", [_time(self.end_ns)]),
            ("Messages:", [str(self.messages)]),
            ("Compression:", [", ".join(f"{c} ({n} chunks)" for c, n in sorted(self.compression.items()))
                              or "none (no chunk)"]),
            ("Topic information:", self._topic_lines(verbose) or [""]),
            ("Provenance:", [f"{k}: {_short(v)}" for k, v in sorted(self.provenance.items())] or ["-"]),
            ("Loss:", self._loss_lines()),
        ]
        out = [""]
        for label, values in rows:
            out.append(f"{label:<{_COL}}{values[0]}")
            out += [" " * _COL + v for v in values[1:]]
        return "\n".join(out)

    def _topic_lines(self, verbose: bool) -> list[str]:
        lines = []
        for t in self.topics:
            rate = f"{t.rate_hz:.4g} Hz" if t.rate_hz is not None else "-"
            lines.append(f"Topic: {t.name} | Type: {t.type} | Count: {t.count} | Serialization Format: "
                         f"{t.serialization_format} | Rate: {rate}")
            if verbose:
                for q in t.qos or [{}]:
                    lines.append("    offered QoS: " + (", ".join(
                        f"{k} {q[k]}" for k in ("reliability", "durability", "history", "depth") if k in q)
                        or "unknown"))
        return lines

    def _loss_lines(self) -> list[str]:
        r = self.report
        if r.intact:
            return [r.loss.text()]
        return [ln.strip() for ln in r.text().splitlines()[1:]]


def _secs(ns: int) -> str:
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def _time(ns: int) -> str:
    t = _dt.datetime.fromtimestamp(ns // 1_000_000_000).astimezone()
    return f"{t.strftime('%b %e %Y %H:%M:%S')}.{ns % 1_000_000_000:09d} ({_secs(ns)})"


def _short(v: str, n: int = 100) -> str:
    v = " ".join(str(v).split())
    return v if len(v) <= n else v[: n - 3] + "..."


def format_size(n: int) -> str:
    """rosbag2's size text: B, KiB, MiB, GiB, TiB, one decimal above bytes."""
    size, units, i = float(n), ("B", "KiB", "MiB", "GiB", "TiB"), 0
    while size >= 1024 and i < 4:
        size /= 1024
        i += 1
    return f"{size:.0f} {units[0]}" if i == 0 else f"{size:.1f} {units[i]}"


def _qos(text: str) -> list[dict[str, Any]]:
    try:
        q = parse_yaml(text, "offered_qos_profiles") if text else []
    except ConfigError:
        return []
    return [p for p in q if isinstance(p, dict)] if isinstance(q, list) else []


def bag_info(path: str | os.PathLike[str]) -> BagInfo:
    """Summary of the bag folder or ``.mcap`` file at ``path``.

    Raises
    ------
    FileNotFoundError
        no such bag.
    ValueError
        nothing of it is a readable MCAP bag (no topic, no message: e.g. not an MCAP file), naming the
        first problem found.
    """
    r = BagReader(path)
    rep = r.report
    if not r.topics and rep.recovered == 0:
        problems = [f"{lo.kind}: {lo.detail}" for f in rep.files for lo in f.losses] + rep.loss.problems
        raise ValueError(f"{path}: not a readable MCAP bag ({problems[0] if problems else 'no MCAP file'})")
    first: dict[str, int] = {}
    last: dict[str, int] = {}
    for m in r.messages():
        first.setdefault(m.topic, m.log_time)
        last[m.topic] = m.log_time
    topics = []
    for name, t in r.topics.items():
        n = t.count
        span = last.get(name, 0) - first.get(name, 0)
        topics.append(TopicSummary(name, t.type, n, t.message_encoding,
                                   (n - 1) / (span / 1e9) if n >= 2 and span > 0 else None, _qos(t.qos_yaml)))
    info = r.declared.info if r.declared is not None else {}
    comp: dict[str, int] = {}
    for f in rep.files:
        for c, k in f.compression.items():
            comp[c] = comp.get(c, 0) + k
    prov = dict(r.metadata.get("skewwind", {}))
    custom = info.get("custom_data") if isinstance(info.get("custom_data"), dict) else {}
    prov.update({str(k): str(v) for k, v in custom.items()})
    return BagInfo(path=str(path), files=[Path(f.file).name for f in rep.files],
                   size_bytes=sum(f.size for f in rep.files), storage_id=str(info.get("storage_identifier")
                                                                            or "mcap"),
                   ros_distro=str(info.get("ros_distro") or ""), start_ns=r.start_ns, end_ns=r.end_ns,
                   messages=rep.recovered, compression=comp, topics=topics, provenance=prov, report=rep)
