"""One MCAP file of a bag, written record by record (the layout of :mod:`skewwind_ros.bag.writer`).

:class:`McapFile` writes the header, schemas, channels and metadata records outside chunks, packs messages
into the pending chunk (the hot path: the same bytes ``mcap.records.Message.write`` makes, without a
record object per message), compresses and writes a chunk with its message indexes on
:meth:`McapFile.finalize_chunk`, and the summary (schemas, channels, statistics, chunk and metadata indexes,
summary offsets) and footer on :meth:`McapFile.close`. :class:`~skewwind_ros.bag.writer.BagWriter` (a bag
folder of such files) and :mod:`skewwind_ros.bag.repair` (rewriting a damaged file) use it.

Public names: :class:`McapFile`, :class:`FileStats`, :class:`PendingChunk`, :data:`MAGIC`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
import contextlib
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
import os
from pathlib import Path
import struct
import time
from typing import Any
import zlib

import lz4.frame
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
import numpy as np
import zstandard

__all__ = ["McapFile", "FileStats", "PendingChunk", "MAGIC"]

MAGIC = b"\x89MCAP0\r\n"
_MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel id, sequence, log time, publish time
_NO_TIME = (1 << 64) - 1


@dataclass
class PendingChunk:
    """A chunk taken from :class:`McapFile` to be written: its message records, their index (channel ->
    flat [log time, offset, ...]), log-time range [ns] and message count."""

    buf: bytearray
    idx: dict[int, list[int]]
    c_start: int
    c_end: int
    c_n: int


@dataclass
class FileStats:
    """Messages of one file: count, log-time range [ns], per-channel counts (of written chunks)."""

    path: Path
    start: int = 0
    end: int = 0
    count: int = 0
    counts: dict[int, int] = field(default_factory=dict)


class McapFile:
    """One MCAP file of a bag (see module docstring for the layout)."""

    def __init__(self, path: Path, compression: str, fsync: bool, library: str,
                 message_indexes: bool = True, zstd_level: int = 3) -> None:
        self.path = path
        self.f = open(path, "xb")  # noqa: SIM115 - closed in close()
        self.compression = compression
        self.fsync = fsync
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.stats = FileStats(path)
        self.chunk_count = 0
        self.flushed = 0
        self.first_time: int | None = None
        self._reset_chunk()
        self.f.write(MAGIC)
        self._write_record(Header(profile="ros2", library=library))
        self._zstd = zstandard.ZstdCompressor(level=zstd_level) if compression == "zstd" else None
        self.message_indexes = message_indexes

    # -- low level ------------------------------------------------------------------------------------
    def _write_record(self, rec: Any) -> int:
        b = RecordBuilder()
        rec.write(b)
        data = b.end()
        off = self.f.tell()
        self.f.write(data)
        return off

    def _reset_chunk(self) -> None:
        self.buf = bytearray()
        self.idx: dict[int, list[int]] = {}  # channel -> flat [log_time, offset, log_time, offset, ...]
        self.c_start = _NO_TIME
        self.c_end = -1
        self.c_n = 0
        self.c_opened = time.monotonic()

    @property
    def size(self) -> int:
        """Bytes written so far plus the uncompressed pending chunk."""
        return self.f.tell() + len(self.buf)

    # -- records --------------------------------------------------------------------------------------
    def add_schema(self, schema: Schema) -> None:
        self.schemas[schema.id] = schema
        self._write_record(schema)

    def add_channel(self, channel: Channel) -> None:
        self.channels[channel.id] = channel
        self._write_record(channel)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        rec = Metadata(name=name, metadata=dict(data))
        b = RecordBuilder()
        rec.write(b)
        blob = b.end()
        off = self.f.tell()
        self.f.write(blob)
        self.metadata_indexes.append(MetadataIndex(offset=off, length=len(blob), name=name))

    def add_message(self, cid: int, seq: int, log_time: int, pub_time: int, data: bytes) -> None:
        """Append a message record to the pending chunk (the hot path: no per-message statistics)."""
        buf = self.buf
        off = len(buf)
        buf += _MSG_HEADER.pack(5, 22 + len(data), cid, seq, log_time, pub_time)  # 5 = Opcode.MESSAGE
        buf += data
        lst = self.idx.get(cid)
        if lst is None:
            lst = self.idx[cid] = []
        lst.append(log_time)
        lst.append(off)
        if log_time < self.c_start:
            self.c_start = log_time
        if log_time > self.c_end:
            self.c_end = log_time
        self.c_n += 1
        if self.first_time is None:
            self.first_time = log_time

    def finalize_chunk(self) -> bool:
        """Compress and write the pending chunk and its message indexes; flush. False if it was empty."""
        pending = self.take_chunk()
        if pending is None:
            return False
        self.write_chunk(pending)
        return True

    def take_chunk(self) -> PendingChunk | None:
        """Detach the pending chunk (None if it is empty) and start a new one; :meth:`write_chunk` writes it
        (on another thread if the caller wants: the two touch disjoint state)."""
        if self.c_n == 0:
            self.c_opened = time.monotonic()
            return None
        p = PendingChunk(self.buf, self.idx, self.c_start, self.c_end, self.c_n)
        self._reset_chunk()
        return p

    def write_chunk(self, p: PendingChunk, lock: AbstractContextManager[Any] | None = None) -> None:
        """Compress and write a chunk taken by :meth:`take_chunk`, its message indexes, and flush (fsync with
        ``fsync``); chunks must be written in the order they were taken. ``lock`` is held while the file's
        statistics change (a reader on another thread takes it too)."""
        raw = p.buf
        if self.compression == "zstd":
            comp, name = self._zstd.compress(raw), "zstd"
        elif self.compression == "lz4":
            comp, name = lz4.frame.compress(raw), "lz4"
        else:
            comp, name = bytes(raw), ""
        chunk = Chunk(message_start_time=p.c_start, message_end_time=p.c_end,
                      uncompressed_size=len(raw), uncompressed_crc=zlib.crc32(raw), compression=name,
                      data=comp)
        start = self._write_record(chunk)
        length = self.f.tell() - start
        pos = self.f.tell()
        offsets = {}
        parts = []
        per_channel = []
        for cid, flat in p.idx.items():
            k = len(flat) // 2
            per_channel.append((cid, k))
            if not self.message_indexes:
                continue
            # MessageIndex record (opcode 0x07): channel id, byte length of the (log time, offset) pairs,
            # the pairs; the same bytes mcap.records.MessageIndex.write makes, packed by numpy
            body = struct.pack("<HI", cid, 16 * k) + np.asarray(flat, dtype="<u8").tobytes()
            rec = struct.pack("<BQ", Opcode.MESSAGE_INDEX, len(body)) + body
            offsets[cid] = pos
            pos += len(rec)
            parts.append(rec)
        blob = b"".join(parts)
        self.f.write(blob)
        self.f.flush()
        if self.fsync:
            os.fsync(self.f.fileno())
        # the statistics count the chunk only once it is with the OS (what a crash of the process keeps)
        with lock if lock is not None else contextlib.nullcontext():
            st = self.stats
            for cid, k in per_channel:
                st.counts[cid] = st.counts.get(cid, 0) + k
            if st.count == 0:
                st.start, st.end = p.c_start, p.c_end
            else:
                st.start, st.end = min(st.start, p.c_start), max(st.end, p.c_end)
            st.count += p.c_n
            self.chunk_indexes.append(ChunkIndex(
                message_start_time=p.c_start, message_end_time=p.c_end, chunk_start_offset=start,
                chunk_length=length, message_index_offsets=offsets, message_index_length=len(blob),
                compression=name, compressed_size=len(comp), uncompressed_size=len(raw)))
            self.chunk_count += 1
            self.flushed += p.c_n

    def close(self, rosbag2_metadata: str) -> None:
        self.finalize_chunk()
        self.add_metadata("rosbag2", {"serialized_metadata": rosbag2_metadata})
        self._write_record(DataEnd(data_section_crc=0))
        summary_start = self.f.tell()
        b = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: int, records: Iterable[Any]) -> None:
            s = b.count
            for r in records:
                r.write(b)
            if b.count > s:
                offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + s,
                                             group_length=b.count - s))

        st = self.stats
        group(Opcode.SCHEMA, self.schemas.values())
        group(Opcode.CHANNEL, self.channels.values())
        group(Opcode.STATISTICS, [Statistics(
            message_count=st.count, schema_count=len(self.schemas), channel_count=len(self.channels),
            attachment_count=0, metadata_count=len(self.metadata_indexes), chunk_count=self.chunk_count,
            message_start_time=st.start, message_end_time=st.end,
            channel_message_counts=dict(st.counts))])
        group(Opcode.CHUNK_INDEX, self.chunk_indexes)
        group(Opcode.METADATA_INDEX, self.metadata_indexes)
        offset_start = summary_start + b.count
        for o in offsets:
            o.write(b)
        summary = b.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), crc)
        self.f.write(summary)
        self._write_record(Footer(summary_start=summary_start, summary_offset_start=offset_start,
                                  summary_crc=crc))
        self.f.write(MAGIC)
        self.f.flush()
        if self.fsync:
            os.fsync(self.f.fileno())
        self.f.close()
