"""rosbag2-compatible MCAP bag writer (profile ``ros2``, ``ros2msg`` schemas, ``cdr`` messages).

A *bag* is a folder, as rosbag2 makes it::

    <bag>/metadata.yaml          rosbag2 metadata (version 9), written at close and at every split
    <bag>/<bag>_0.mcap, _1 ...   MCAP files, split by size and/or duration

Each MCAP file is self-contained: header (profile ``ros2``), the schemas (full ``.msg`` text with dependent
types, :mod:`skewwind_ros.bag.schemas`) and channels (``cdr``; metadata ``offered_qos_profiles`` as the YAML
text rosbag2 writes and ``topic_type_hash``) written *outside* chunks so that no chunk's loss hides a channel;
a ``skewwind`` metadata record with the provenance (package version, configuration hash, seed, bridge id);
then zstd/lz4 compressed chunks, each followed by its message indexes; at close the summary (schemas,
channels, statistics, chunk and metadata indexes, summary offsets), a ``rosbag2`` metadata record with the
serialized metadata, and the footer.

Crash safety: a chunk is closed (compressed, written, flushed to the OS, optionally fsync'ed) when it reaches
``chunk_size`` bytes or has been open ``chunk_interval_s`` seconds (wall clock), whichever comes first. After
a ``kill -9`` everything up to the last complete chunk is on disk and :mod:`skewwind_ros.bag.repair`
recovers it. What was lost is accounted by :mod:`skewwind_ros.bag.loss` from what the bag declares: every
file's ``skewwind_writer`` metadata record states that message sequence numbers count per channel from 1
(so a gap in a topic's sequence is an exact count of its lost messages) and the chunk interval; with
``flush_log_s`` the writer also keeps the flush log (:mod:`skewwind_ros.bag.flushlog`: handed vs flushed
counts per topic over time), which bounds the unflushed tail after a ``kill -9``.

Records are built with the ``mcap`` library's record classes (``mcap.records``); message records are packed
directly into the chunk buffer (the same bytes ``mcap.records.Message.write`` makes) because that is the hot
path.

Public names: :class:`BagWriter`, :data:`WRITER_RECORD` (one file's records:
:mod:`skewwind_ros.bag.mcap_file`; metadata helpers, QoS text and provenance:
:mod:`skewwind_ros.bag.metadata`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import os
from pathlib import Path
import threading
import time
from typing import Any

from mcap.records import Channel, Schema

from skewwind_ros import __version__
from skewwind_ros.bag import schemas
from skewwind_ros.bag.chunk_thread import ChunkThread
from skewwind_ros.bag.flushlog import FLUSH_LOG, FlushLogWriter
from skewwind_ros.bag.mcap_file import FileStats, McapFile
from skewwind_ros.bag.metadata import (
    DEFAULT_QOS,
    METADATA_VERSION,
    dump_yaml,
    qos_to_dict,
    qos_yaml,
    write_metadata_yaml,
)

__all__ = ["BagWriter", "WRITER_RECORD"]

#: name of the MCAP metadata record that states how this writer numbers and flushes (read by bag/loss.py)
WRITER_RECORD = "skewwind_writer"
_COMPRESSIONS = ("zstd", "lz4", "none")


@dataclass
class _Topic:
    id: int
    name: str
    type: str
    qos: list[dict[str, Any]]
    count: int = 0
    file_count: int = 0


class BagWriter:
    """Write a rosbag2 MCAP bag folder.

    Parameters
    ----------
    path : str or Path
        Bag folder to create. It must not exist or be empty (unless ``overwrite``).
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int
        Close a chunk when its uncompressed size reaches this many bytes.
    chunk_interval_s : float or None
        Close a chunk that has been open this long (wall clock) [s]; bounds what a crash can lose.
    split_size : int, optional
        Start a new MCAP file when the current one reaches this many bytes.
    split_duration_s : float, optional
        Start a new MCAP file when its messages span this much log time [s].
    metadata : mapping of str to str, optional
        Provenance (see :func:`provenance`), written to every file's ``skewwind`` metadata record and to
        ``custom_data`` of metadata.yaml.
    fsync : bool
        fsync after every chunk (slower, survives power loss, not only process death).
    overwrite : bool
        Allow a non-empty existing folder (its ``*.mcap`` and metadata.yaml are removed).
    message_indexes : bool
        Write a message index after every chunk. Optional in MCAP and the plain ``mcap`` reader does
        without, but the ``rosbags`` reader finds no message without them: keep them on for bags others
        read.
    zstd_level : int
        zstd compression level (1..22).
    flush_log_s : float, optional
        Keep ``<bag>/flush_log.jsonl`` (:mod:`skewwind_ros.bag.flushlog`) with a counts line after every
        chunk and, while messages arrive, at least every ``flush_log_s`` [s] of the caller's
        :meth:`flush_if_due` ticks (the recorder node: its tick period). None: no flush log.
    chunk_thread : bool
        Compress and write closed chunks on a thread of their own (:mod:`skewwind_ros.bag.chunk_thread`;
        the recorder node does), at most ``max_pending_chunks`` queued: :meth:`write` blocks while they
        wait (back-pressure). A chunk counts as flushed (:attr:`flushed_messages`, the flush log) once it
        is with the OS, as without the thread; :meth:`flush` and :meth:`close` wait for the queue. With
        ``split_size`` every closed chunk is waited for (the split needs the file's size).
    max_pending_chunks : int
        See ``chunk_thread``.

    Examples
    --------
    >>> from geometry_msgs.msg import Vector3Stamped
    >>> from skewwind_ros.bag.metadata import provenance
    >>> from skewwind_ros.contract import sensor_topic
    >>> msg = Vector3Stamped()
    >>> msg.vector.x = 5.0                                     # [m/s]
    >>> with BagWriter("run1", metadata=provenance(seed=1)) as w:
    ...     _ = w.add_topic(sensor_topic("anemometer", "a1"), "geometry_msgs/msg/Vector3Stamped")
    ...     w.write(sensor_topic("anemometer", "a1"), msg, 1_000_000_000)
    >>> sorted(os.listdir("run1"))
    ['metadata.yaml', 'run1_0.mcap']
    """

    def __init__(self, path: str | os.PathLike[str], *, compression: str = "zstd",
                 chunk_size: int = 1 << 20, chunk_interval_s: float | None = 1.0,
                 split_size: int | None = None, split_duration_s: float | None = None,
                 metadata: Mapping[str, str] | None = None, fsync: bool = False,
                 overwrite: bool = False, message_indexes: bool = True, zstd_level: int = 3,
                 flush_log_s: float | None = None, chunk_thread: bool = False,
                 max_pending_chunks: int = 2) -> None:
        if compression not in _COMPRESSIONS:
            raise ValueError(f"compression must be one of {_COMPRESSIONS}, got {compression!r}")
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be positive, got {chunk_size}")
        if chunk_interval_s is not None and chunk_interval_s <= 0:
            raise ValueError(f"chunk_interval_s must be positive or None, got {chunk_interval_s}")
        if split_size is not None and split_size <= 0:
            raise ValueError(f"split_size must be positive, got {split_size}")
        if split_duration_s is not None and split_duration_s <= 0:
            raise ValueError(f"split_duration_s must be positive, got {split_duration_s}")
        self.path = Path(path)
        if self.path.exists():
            if not self.path.is_dir():
                raise FileExistsError(f"bag path {self.path} exists and is not a folder")
            existing = sorted(self.path.iterdir())
            if existing and not overwrite:
                raise FileExistsError(f"bag folder {self.path} is not empty ({existing[0].name} ...); "
                                      "choose another path or pass overwrite")
            for p in existing:
                if p.suffix == ".mcap" or p.name in ("metadata.yaml", FLUSH_LOG):
                    p.unlink()
        self.path.mkdir(parents=True, exist_ok=True)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.chunk_interval_s = chunk_interval_s
        self.split_size = split_size
        self.split_duration_ns = None if split_duration_s is None else int(split_duration_s * 1e9)
        self.metadata = {str(k): str(v) for k, v in (metadata or {}).items()}
        self.fsync = fsync
        self.message_indexes = bool(message_indexes)
        if not 1 <= int(zstd_level) <= 22:
            raise ValueError(f"zstd_level must be in 1..22, got {zstd_level}")
        self.zstd_level = int(zstd_level)
        self._library = f"skewwind_ros {__version__} (mcap-python records)"
        self._topics: dict[str, _Topic] = {}
        self._by_id: list[_Topic] = []
        self._schemas: dict[str, Schema] = {}
        self._files_done: list[FileStats] = []
        self._file: McapFile | None = None
        self._closed = False
        self._handed_log_ns = 0
        if flush_log_s is not None and flush_log_s <= 0:
            raise ValueError(f"flush_log_s must be positive or None, got {flush_log_s}")
        self._log = (None if flush_log_s is None else
                     FlushLogWriter(self.path / FLUSH_LOG, flush_log_s, chunk_interval_s, fsync))
        self._lock = threading.Lock()  # the file statistics and the flush log, shared with the chunk thread
        self._thread: ChunkThread | None = None
        self._open_file()
        if chunk_thread:
            self._thread = ChunkThread(f"bag-chunks {self.path.name}", max_pending_chunks)

    # -- topics ---------------------------------------------------------------------------------------
    def add_topic(self, topic: str, type_name: str, qos: Sequence[Any] | None = None,
                  definition: str | None = None) -> int:
        """Register a topic; returns its channel id (same in every split file). Idempotent for the same type.

        Parameters
        ----------
        topic : str
            Topic name (absolute).
        type_name : str
            ``pkg/msg/Type``.
        qos : sequence of rclpy QoSProfile or rosbag2 QoS dicts, optional
            Offered QoS of the topic's publishers (default: one :data:`DEFAULT_QOS`).
        definition : str, optional
            ``ros2msg`` definition text; default from the installed interface files.
        """
        if not topic.startswith("/"):
            raise ValueError(f"topic name must be absolute, got {topic!r}")
        full = schemas.normalize_type(type_name)
        old = self._topics.get(topic)
        if old is not None:
            if old.type != full:
                raise ValueError(f"topic {topic!r} already registered with type {old.type}, not {full}")
            return old.id
        self._sync()  # schema and channel records go straight into the file: after every queued chunk
        if full not in self._schemas:
            text = definition if definition is not None else schemas.message_definition(full)
            self._schemas[full] = Schema(id=len(self._schemas) + 1, name=full, encoding="ros2msg",
                                         data=text.encode())
            self._file.add_schema(self._schemas[full])
        qd = [qos_to_dict(q) for q in qos] if qos else [dict(DEFAULT_QOS)]
        t = _Topic(id=len(self._topics) + 1, name=topic, type=full, qos=qd)
        self._topics[topic] = t
        self._by_id.append(t)
        self._file.add_channel(self._channel(t))
        if self._log is not None:
            self._log.topic(t.id, topic)
        return t.id

    def _channel(self, t: _Topic) -> Channel:
        meta = {"offered_qos_profiles": qos_yaml(t.qos)}
        h = schemas.type_hash(t.type)
        if h:
            meta["topic_type_hash"] = h
        return Channel(id=t.id, schema_id=self._schemas[t.type].id, topic=t.name, message_encoding="cdr",
                       metadata=meta)

    @property
    def topics(self) -> dict[str, str]:
        """topic -> type of the registered topics."""
        return {k: v.type for k, v in self._topics.items()}

    # -- writing --------------------------------------------------------------------------------------
    def write(self, topic: str | int, data: Any, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Write one message.

        Parameters
        ----------
        topic : str or int
            Topic name or the channel id :meth:`add_topic` returned.
        data : bytes or rclpy message
            CDR bytes, or a message (serialized with ``rclpy.serialization.serialize_message``).
        log_time_ns : int
            Receive/record time [ns] (MCAP log time, rosbag2's timestamp).
        publish_time_ns : int, optional
            Publish time [ns] (default: ``log_time_ns``).
        """
        t = self._topic(topic)
        if not isinstance(data, (bytes, bytearray, memoryview)):
            # lazy: rclpy only for message objects; CDR bytes are written without ROS
            from rclpy.serialization import serialize_message

            data = serialize_message(data)
        lt = int(log_time_ns)
        if lt < 0:
            raise ValueError(f"log_time_ns must be non-negative, got {lt} on {t.name}")
        f = self._file
        if (self.split_duration_ns is not None and f.first_time is not None
                and lt - f.first_time >= self.split_duration_ns):
            self._split()
            f = self._file
        pt = lt if publish_time_ns is None else int(publish_time_ns)
        t.count += 1  # the sequence number: per channel, from 1 (the skewwind_writer record says so)
        f.add_message(t.id, t.count & 0xFFFFFFFF, lt, pt, data)
        if lt > self._handed_log_ns:
            self._handed_log_ns = lt
        if len(f.buf) >= self.chunk_size or (
                self.chunk_interval_s is not None
                and time.monotonic() - f.c_opened >= self.chunk_interval_s):
            self._close_chunk()

    def write_many(self, topic: str | int, datas: Sequence[bytes], log_times_ns: Sequence[int]) -> None:
        """Write a batch of CDR messages on one topic (``len(datas) == len(log_times_ns)``)."""
        if len(datas) != len(log_times_ns):
            raise ValueError(f"write_many: {len(datas)} messages but {len(log_times_ns)} times")
        for d, t in zip(datas, log_times_ns):
            self.write(topic, d, t)

    def _topic(self, topic: str | int) -> _Topic:
        if self._closed:
            raise RuntimeError(f"bag {self.path} is closed")
        if isinstance(topic, int):
            if 1 <= topic <= len(self._by_id):
                return self._by_id[topic - 1]
            raise KeyError(f"no channel id {topic} in bag {self.path}")
        try:
            return self._topics[topic]
        except KeyError:
            raise KeyError(f"topic {topic!r} was not added to bag {self.path} (add_topic first)") from None

    def _finalize(self) -> bool:
        """Write the pending chunk (if any; queued with the chunk thread); a flush-log line once it is
        written. True if there was one."""
        f = self._file
        pending = f.take_chunk()
        if pending is None:
            return False

        def job() -> None:
            f.write_chunk(pending, self._lock)
            if self._log is not None:
                self._log_counts("flush")

        if self._thread is None:
            job()
        else:
            self._thread.submit(job)
        return True

    def _sync(self) -> None:
        """Wait for the chunk thread's queue (before anything else touches the file)."""
        if self._thread is not None:
            self._thread.sync()

    def _log_counts(self, event: str) -> None:
        with self._lock:  # the chunk thread's flush lines and the caller's beat lines
            flushed: dict[int, int] = {}
            files = [*self._files_done, *([] if self._closed else [self._file.stats])]
            for st in files:
                for cid, n in st.counts.items():
                    flushed[cid] = flushed.get(cid, 0) + n
            ends = [st.end for st in files if st.count]
            self._log.counts(event, {t.id: t.count for t in self._by_id}, flushed, self._handed_log_ns,
                             max(ends, default=0))

    def _close_chunk(self) -> None:
        self._finalize()
        if self.split_size is not None:
            self._sync()  # the file's size counts the chunk's compressed bytes
            if self._file.size >= self.split_size:
                self._split()

    def flush(self) -> None:
        """Close the pending chunk (if any) and flush it to the OS (waits for the chunk thread)."""
        self._finalize()
        self._sync()

    def flush_if_due(self) -> bool:
        """Close the pending chunk if it has been open ``chunk_interval_s``; True if one was written (or
        queued with the chunk thread).

        Also the flush log's tick (when kept): a ``beat`` line when messages were handed since its last line
        and ``flush_log_s`` has passed."""
        f = self._file
        due = self.chunk_interval_s is not None and time.monotonic() - f.c_opened >= self.chunk_interval_s
        wrote = False
        if f.c_n and due:
            self._close_chunk()
            wrote = True
        log = self._log
        if log is not None and log.tick() and log.changed(self.message_count):
            self._log_counts("beat")
        return wrote

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write an MCAP metadata record ``name`` into the current file (e.g. an importer's report)."""
        self._sync()
        self._file.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    # -- files ----------------------------------------------------------------------------------------
    def _open_file(self) -> None:
        i = len(self._files_done)
        f = McapFile(self.path / f"{self.path.name}_{i}.mcap", self.compression, self.fsync, self._library,
                      self.message_indexes, self.zstd_level)
        f.add_metadata("skewwind", self.metadata)
        f.add_metadata(WRITER_RECORD, {"sequence": "per_channel_from_1",
                                       "chunk_interval_s": str(self.chunk_interval_s or ""),
                                       "flush_log": FLUSH_LOG if self._log is not None else ""})
        for s in self._schemas.values():
            f.add_schema(s)
        for t in self._topics.values():
            f.add_channel(self._channel(t))
        f.f.flush()
        self._file = f

    def _split(self) -> None:
        self._finalize()
        self._sync()
        stats = self._file.stats
        self._file.close(self._metadata_text(self._files_done + [stats]))
        self._files_done.append(stats)
        self._write_metadata_yaml(self._files_done)
        self._open_file()

    def _metadata_dict(self, files: list[FileStats]) -> dict[str, Any]:
        counts: dict[int, int] = {}
        for f in files:
            for cid, n in f.counts.items():
                counts[cid] = counts.get(cid, 0) + n
        nonempty = [f for f in files if f.count]
        start = min((f.start for f in nonempty), default=0)
        end = max((f.end for f in nonempty), default=0)
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": end - start},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": sum(f.count for f in files),
            "topics_with_message_count": [
                {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                    "offered_qos_profiles": t.qos,
                                    "type_description_hash": schemas.type_hash(t.type)},
                 "message_count": counts.get(t.id, 0)}
                for t in self._topics.values()],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [f.path.name for f in files],
            "files": [{"path": f.path.name, "starting_time": {"nanoseconds_since_epoch": f.start},
                       "duration": {"nanoseconds": f.end - f.start}, "message_count": f.count}
                      for f in files],
            "custom_data": dict(self.metadata) or None,
            "ros_distro": "kilted",
        }

    def _metadata_text(self, files: list[FileStats]) -> str:
        return dump_yaml(self._metadata_dict(files))

    def _write_metadata_yaml(self, files: list[FileStats]) -> None:
        write_metadata_yaml(self.path, self._metadata_dict(files))

    def close(self) -> Path:
        """Finish the current file (summary, footer) and write metadata.yaml; returns the bag folder."""
        if self._closed:
            return self.path
        self._finalize()
        if self._thread is not None:
            self._thread.close()  # every queued chunk written (a failed one raises here)
            self._thread = None
        stats = self._file.stats
        self._file.close(self._metadata_text(self._files_done + [stats]))
        self._files_done.append(stats)
        self._write_metadata_yaml(self._files_done)
        self._closed = True
        if self._log is not None:
            self._log_counts("close")
            self._log.close()
        return self.path

    @property
    def message_count(self) -> int:
        """Messages written so far (all files)."""
        return sum(t.count for t in self._topics.values())

    @property
    def flushed_messages(self) -> int:
        """Messages in chunks already written to the OS (what a crash cannot lose)."""
        with self._lock:
                return sum(f.count for f in self._files_done) + (0 if self._closed else self._file.flushed)

    @property
    def files(self) -> list[Path]:
        """MCAP files of the bag so far."""
        return [f.path for f in self._files_done] + ([] if self._closed else [self._file.path])

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
