"""Tolerant reader for MCAP bags (ours and other tools'): every intact message, and what was lost.

The reader walks each MCAP file record by record (it does not need the summary), using the ``mcap`` library's
record parsers. Chunks are decompressed and their CRC checked; a chunk that fails (bad CRC, undecodable
compression, malformed records) is skipped as a whole and reported, with the number of messages it held
per topic when the message indexes after it say so. A record whose length runs past the end of the file
(a file cut by ``kill -9`` or a full disk) ends the walk; garbage between records is skipped by searching
for the next plausible chunk. When the file's summary survived, its statistics give the exact expected
message count per channel, and the report states the exact loss per topic; otherwise the loss is stated as
what the damaged regions held (exact when their message indexes survived, "at least" when only a prefix of
a truncated chunk could be decompressed).

Input: a bag folder (``metadata.yaml`` + ``*.mcap``; files found in the folder but not listed are read too,
as after a crash during a split), or a single ``.mcap`` file.

Public names: :class:`BagReader`, :class:`RawMessage`, :class:`TopicInfo`, :class:`Loss`,
:class:`FileReport`, :class:`BagReport`, :func:`bag_files`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
import io
import json
import os
from pathlib import Path
import re
import struct
from typing import Any
import zlib

import lz4.frame
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, ChunkIndex, Footer, Header, MessageIndex, Metadata, Schema, Statistics
import zstandard

from skewwind_ros.bag import loss as _loss
from skewwind_ros.bag.flushlog import read_flush_log
from skewwind_ros.bag.loss import BagReport, FileFacts, FileReport, Loss
from skewwind_ros.bag.metadata import Declared, read_metadata_yaml
from skewwind_ros.bag.schemas import message_class
from skewwind_ros.bag.writer import WRITER_RECORD

__all__ = ["BagReader", "RawMessage", "TopicInfo", "bag_files"]

MAGIC = b"\x89MCAP0\r\n"
_U64 = struct.Struct("<Q")
_REC = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")
_OPNAMES = {int(v): k.lower() for k, v in Opcode.__members__.items()}
_KNOWN_OPS = set(_OPNAMES)


@dataclass
class RawMessage:
    """One message as stored: CDR bytes and times [ns]."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes
    sequence: int = 0


@dataclass
class TopicInfo:
    """A topic of the bag (merged over files)."""

    name: str
    type: str
    message_encoding: str
    schema_encoding: str
    definition: str
    qos_yaml: str
    type_hash: str
    count: int = 0


def _natural(p: Path) -> tuple:
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name))


def bag_files(path: str | os.PathLike[str]) -> tuple[list[Path], list[str], Declared | None]:
    """MCAP files of a bag folder or file: (existing files in order, listed-but-missing names, what
    metadata.yaml declares (None: a single file, or a folder without one))."""
    p = Path(path)
    if p.is_file():
        return [p], [], None
    if not p.is_dir():
        raise FileNotFoundError(f"no bag at {p} (neither a folder nor an .mcap file)")
    meta = read_metadata_yaml(p)
    listed = [x for x in (meta.relative_file_paths if meta else []) if x and Path(x).name == x]
    if meta is not None and len(listed) < len(meta.relative_file_paths):
        meta.problems.append(f"{meta.path}: relative_file_paths names files outside the bag folder "
                             f"{[x for x in meta.relative_file_paths if x not in listed]}; not read")
    files = [p / x for x in listed if (p / x).is_file()]
    missing = [x for x in listed if not (p / x).is_file()]
    for extra in sorted(p.glob("*.mcap"), key=_natural):
        if extra not in files:
            files.append(extra)
    if not files and not missing:
        raise FileNotFoundError(f"bag folder {p} holds no .mcap file")
    return files, missing, meta


def _decompress(comp: str, data: bytes, size: int) -> bytes:
    if comp == "":
        return bytes(data)
    if comp == "zstd":
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if comp == "lz4":
        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {comp!r}")


def _partial_decompress(comp: str, data: bytes) -> bytes:
    """Whatever prefix of a truncated compressed chunk can be decoded."""
    try:
        if comp == "":
            return bytes(data)
        if comp == "zstd":
            return zstandard.ZstdDecompressor().decompressobj().decompress(data)
        if comp == "lz4":
            return lz4.frame.LZ4FrameDecompressor().decompress(data)
    except Exception:  # noqa: BLE001 - best effort: a prefix or nothing
        return b""
    return b""


class _FileScan:
    """Walk one MCAP file; fills messages, channels, schemas and a FileReport."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.data = path.read_bytes()
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.messages: list[tuple[int, int, int, int, bytes]] = []  # log, pub, channel, seq, data
        self.metadata: dict[str, dict[str, str]] = {}
        self.statistics: Statistics | None = None
        self.chunk_indexes: list[ChunkIndex] = []
        self.report = FileReport(file=str(path), size=len(self.data))
        self._pending_loss: Loss | None = None  # a lost chunk whose message indexes may follow
        self._unknown_channel: dict[int, int] = {}
        self._scan()

    # ----------------------------------------------------------------------------------------------
    def _loss(self, **kw: Any) -> Loss:
        loss = Loss(file=self.path.name, **kw)
        self.report.losses.append(loss)
        return loss

    def _topic_of(self, cid: int) -> str:
        ch = self.channels.get(cid)
        return ch.topic if ch is not None else f"<unknown channel {cid}>"

    def _chunk_records(self, raw: bytes) -> list[tuple[int, int, int, int, bytes]]:
        """Parse the records of a decompressed chunk; raises ValueError on malformed content."""
        out = []
        pos, n = 0, len(raw)
        while pos < n:
            if n - pos < 9:
                raise ValueError(f"{n - pos} trailing bytes in chunk")
            op, ln = _REC.unpack_from(raw, pos)
            body = pos + 9
            if body + ln > n:
                raise ValueError(f"record of {ln} bytes runs past the chunk end")
            if op == Opcode.MESSAGE:
                cid, seq, lt, pt = _MSG.unpack_from(raw, body)
                out.append((lt, pt, cid, seq, raw[body + 22: body + ln]))
            elif op == Opcode.SCHEMA:
                s = Schema.read(ReadDataStream(io.BytesIO(raw[body: body + ln])))
                self.schemas[s.id] = s
            elif op == Opcode.CHANNEL:
                c = Channel.read(ReadDataStream(io.BytesIO(raw[body: body + ln])))
                self.channels[c.id] = c
            pos = body + ln
        return out

    def _chunk_header(self, body: bytes) -> tuple[int, int, int, int, str, int, int]:
        """(start, end, uncompressed size, crc, compression, compressed size, data offset) of a chunk body."""
        start, end, usize = struct.unpack_from("<QQQ", body, 0)
        (crc,) = struct.unpack_from("<I", body, 24)
        (clen,) = struct.unpack_from("<I", body, 28)
        comp = bytes(body[32: 32 + clen]).decode()
        (dsize,) = _U64.unpack_from(body, 32 + clen)
        return start, end, usize, crc, comp, dsize, 40 + clen

    def _plausible_chunk(self, pos: int) -> bool:
        d, n = self.data, len(self.data)
        if pos + 9 + 40 > n or d[pos] != Opcode.CHUNK:
            return False
        (ln,) = _U64.unpack_from(d, pos + 1)
        if pos + 9 + ln > n or ln < 40:
            return False
        try:
            start, end, usize, _, comp, dsize, off = self._chunk_header(d[pos + 9: pos + 9 + min(ln, 64)])
        except (struct.error, UnicodeDecodeError):
            return False
        return comp in ("", "zstd", "lz4") and start <= end and off + dsize == ln and usize < (1 << 34)

    def _resync(self, pos: int) -> int:
        """Offset of the next plausible chunk record after ``pos`` (or the file end)."""
        d = self.data
        p = pos + 1
        while True:
            p = d.find(b"\x06", p)
            if p < 0:
                return len(d)
            if self._plausible_chunk(p):
                return p
            p += 1

    def _handle_chunk(self, pos: int, body: bytes) -> None:
        try:
            start, end, usize, crc, comp, dsize, off = self._chunk_header(body)
        except (struct.error, UnicodeDecodeError) as exc:
            self._pending_loss = self._loss(kind="corrupt_chunk", offset=pos, length=9 + len(body),
                                            detail=f"unreadable chunk header ({exc})")
            self.report.chunks_lost += 1
            return
        try:
            raw = _decompress(comp, body[off: off + dsize], usize)
            if len(raw) != usize:
                raise ValueError(f"decompressed {len(raw)} bytes, header says {usize}")
            if crc and zlib.crc32(raw) != crc:
                raise ValueError("uncompressed CRC mismatch")
            msgs = self._chunk_records(raw)
        except Exception as exc:  # noqa: BLE001 - any decoding failure loses this chunk only
            self._pending_loss = self._loss(kind="corrupt_chunk", offset=pos, length=9 + len(body),
                                            detail=f"{comp or 'uncompressed'} chunk: {exc}",
                                            start_ns=start, end_ns=end)
            self.report.chunks_lost += 1
            return
        self.messages.extend(msgs)
        self.report.chunks_ok += 1
        self.report.compression[comp or "none"] = self.report.compression.get(comp or "none", 0) + 1

    def _truncated(self, pos: int, op: int, ln: int) -> None:
        name = _OPNAMES.get(op, f"opcode 0x{op:02x}")
        n = len(self.data)
        if op == Opcode.CHUNK and n - pos - 9 >= 40:
            body = self.data[pos + 9:]
            try:
                start, end, usize, crc, comp, dsize, off = self._chunk_header(body)
            except (struct.error, UnicodeDecodeError):
                start = end = None
                comp, off = "", None
            got = 0
            topics: dict[str, int] = {}
            if off is not None:
                part = _partial_decompress(comp, body[off:])
                p = 0
                while p + 9 <= len(part):
                    o, L = _REC.unpack_from(part, p)
                    if p + 9 + L > len(part):
                        break
                    if o == Opcode.MESSAGE and L >= 22:
                        (cid,) = struct.unpack_from("<H", part, p + 9)
                        got += 1
                        t = self._topic_of(cid)
                        topics[t] = topics.get(t, 0) + 1
                    p += 9 + L
            self._loss(kind="truncated_chunk", offset=pos, length=n - pos,
                       detail=f"file ends {pos + 9 + ln - n} bytes before the end of this chunk "
                              f"({n - pos} of {9 + ln} bytes present)",
                       at_least=got, topics=topics, start_ns=start, end_ns=end)
            self.report.chunks_lost += 1
        else:
            self._loss(kind=f"truncated_{name}", offset=pos, length=n - pos,
                       detail=f"file ends inside a {name} record ({n - pos} of {9 + ln} bytes present)",
                       messages=1 if op == Opcode.MESSAGE else 0)

    def _scan(self) -> None:
        d, n = self.data, len(self.data)
        rep = self.report
        if d[:8] != MAGIC:
            self._loss(kind="bad_magic", offset=0, length=min(8, n), detail="no MCAP magic at file start",
                       messages=0)
            pos = self._resync(0)
        else:
            pos = 8
        in_summary = False
        while pos < n:
            if n - pos < 9:
                if d[pos:] == MAGIC[: n - pos] and rep.footer_ok:
                    break
                self._loss(kind="truncated_tail", offset=pos, length=n - pos,
                           detail=f"{n - pos} bytes too short for a record", messages=0)
                break
            op, ln = _REC.unpack_from(d, pos)
            if op not in _KNOWN_OPS:
                if rep.footer_ok and d[pos: pos + 8] == MAGIC:
                    break
                nxt = self._resync(pos)
                self._loss(kind="corrupt_bytes", offset=pos, length=nxt - pos,
                           detail=f"unknown opcode 0x{op:02x}; skipped to the next plausible chunk")
                pos = nxt
                continue
            if pos + 9 + ln > n:
                nxt = self._resync(pos)
                if nxt >= n:  # nothing readable follows: the file was cut here
                    self._truncated(pos, op, ln)
                    break
                self._loss(kind="corrupt_bytes", offset=pos, length=nxt - pos,
                           detail=f"{_OPNAMES[op]} record length {ln} runs past the file end; skipped "
                                  "to the next plausible chunk")
                pos = nxt
                continue
            body = d[pos + 9: pos + 9 + ln]
            try:
                self._record(pos, op, body, in_summary)
            except Exception as exc:  # noqa: BLE001 - a malformed non-chunk record
                self._loss(kind=f"corrupt_{_OPNAMES[op]}", offset=pos, length=9 + ln, detail=str(exc),
                           messages=1 if op == Opcode.MESSAGE else None)
            if op == Opcode.DATA_END:
                in_summary = True
            if op == Opcode.FOOTER:
                rep.footer_ok = True
            pos += 9 + ln
        rep.messages = len(self.messages)
        if self.statistics is not None:
            rep.summary_ok = True
            rep.expected = int(self.statistics.message_count)

    def _record(self, pos: int, op: int, body: bytes, in_summary: bool) -> None:
        stream = ReadDataStream(io.BytesIO(body))
        if op == Opcode.HEADER:
            h = Header.read(stream)
            self.report.header_ok = True
            self.report.profile, self.report.library = h.profile, h.library
        elif op == Opcode.SCHEMA:
            s = Schema.read(stream)
            self.schemas[s.id] = s
        elif op == Opcode.CHANNEL:
            c = Channel.read(stream)
            self.channels[c.id] = c
        elif op == Opcode.CHUNK:
            self._pending_loss = None
            self._handle_chunk(pos, body)  # sets _pending_loss when the chunk is lost
            return
        elif op == Opcode.MESSAGE_INDEX:
            if self._pending_loss is not None:
                mi = MessageIndex.read(stream)
                loss = self._pending_loss
                t = self._topic_of(mi.channel_id)
                loss.topics[t] = loss.topics.get(t, 0) + len(mi.records)
                loss.messages = (loss.messages or 0) + len(mi.records)
            return
        elif op == Opcode.MESSAGE:
            cid, seq, lt, pt = _MSG.unpack_from(body, 0)
            self.messages.append((lt, pt, cid, seq, bytes(body[22:])))
        elif op == Opcode.STATISTICS:
            self.statistics = Statistics.read(stream)
        elif op == Opcode.CHUNK_INDEX and in_summary:
            self.chunk_indexes.append(ChunkIndex.read(stream))
        elif op == Opcode.METADATA:
            m = Metadata.read(stream)
            self.metadata[m.name] = dict(m.metadata)
        elif op == Opcode.FOOTER:
            Footer.read(stream)
        self._pending_loss = None


def _chunk_index_counts(indexes: Iterable[ChunkIndex]) -> dict[int, int]:
    """Messages per channel that the summary's chunk indexes declare (from their message-index lengths:
    each message index record is 15 bytes plus 16 per message)."""
    out: dict[int, int] = {}
    for ci in indexes:
        offs = sorted(ci.message_index_offsets.items(), key=lambda kv: kv[1])
        if not offs:
            continue
        end = offs[0][1] + ci.message_index_length
        for k, (cid, off) in enumerate(offs):
            nxt = offs[k + 1][1] if k + 1 < len(offs) else end
            out[cid] = out.get(cid, 0) + max(0, (nxt - off - 15) // 16)
    return out


def _file_facts(scan: _FileScan, recovered: dict[str, int]) -> FileFacts:
    """One file's part of the loss account: expected per topic from its summary (statistics, else chunk
    indexes), or from nothing lost when the file is complete; else what its damaged regions held."""
    rep = scan.report
    facts = FileFacts(name=scan.path.name, recovered=recovered)
    counts = None
    if scan.statistics is not None and scan.statistics.channel_message_counts:
        counts, facts.expected_from = scan.statistics.channel_message_counts, "summary statistics"
    elif scan.chunk_indexes and rep.footer_ok:
        counts, facts.expected_from = _chunk_index_counts(scan.chunk_indexes), "summary chunk indexes"
    if counts is not None:
        facts.expected = {}
        for cid, n in counts.items():
            t = scan._topic_of(cid)
            facts.expected[t] = facts.expected.get(t, 0) + n
    elif rep.complete:
        facts.expected, facts.expected_from = dict(recovered), "complete file"
    for loss in rep.losses:
        if loss.messages is None and not loss.at_least:
            facts.unknown_regions += 1
        for t, k in loss.topics.items():
            facts.regions[t] = facts.regions.get(t, 0) + k
    return facts


class BagReader:
    """Read a bag folder or MCAP file completely, tolerating damage.

    Parameters
    ----------
    path : str or Path
        Bag folder or ``.mcap`` file.

    Attributes
    ----------
    topics : dict of str to TopicInfo
        Topics with their type, definition, QoS text and recovered message count.
    report : BagReport
        What was recovered and what was lost.
    metadata : dict of str to dict
        MCAP metadata records by name (``skewwind`` provenance, ``rosbag2`` ...), merged over files.
    declared : Declared or None
        What metadata.yaml declares (and its problems), None for a single file or a folder without one.
    scans : list
        With ``keep_scans``: the per-file scans (for :mod:`skewwind_ros.bag.repair`).
    """

    def __init__(self, path: str | os.PathLike[str], keep_scans: bool = False) -> None:
        self.path = Path(path)
        files, missing, self.declared = bag_files(self.path)
        self.report = BagReport(path=str(self.path), missing_files=missing)
        self.topics: dict[str, TopicInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.scans: list[_FileScan] = []
        self._msgs: list[tuple[int, int, str, int, bytes]] = []
        self._facts: list[FileFacts] = []
        self._seqs: dict[str, list[int]] = {}
        for f in files:
            scan = _FileScan(f)
            self._add_file(scan)
            if keep_scans:
                self.scans.append(scan)
        self._msgs.sort(key=lambda m: m[0])
        self._finish_report()

    def _add_file(self, scan: _FileScan) -> None:
        rep = scan.report
        self.report.files.append(rep)
        for name, md in scan.metadata.items():
            self.metadata.setdefault(name, {}).update(md)
        topic_of: dict[int, str] = {}
        for cid, ch in scan.channels.items():
            sch = scan.schemas.get(ch.schema_id)
            if ch.topic not in self.topics:
                self.topics[ch.topic] = TopicInfo(
                    name=ch.topic, type=sch.name if sch is not None else "",
                    message_encoding=ch.message_encoding,
                    schema_encoding=sch.encoding if sch is not None else "",
                    definition=sch.data.decode(errors="replace") if sch is not None else "",
                    qos_yaml=ch.metadata.get("offered_qos_profiles", ""),
                    type_hash=ch.metadata.get("topic_type_hash", ""))
            topic_of[cid] = ch.topic
        per_channel_seq = scan.metadata.get(WRITER_RECORD, {}).get("sequence") == "per_channel_from_1"
        unknown: dict[int, int] = {}
        recovered: dict[str, int] = {}
        for lt, pt, cid, seq, data in scan.messages:
            t = topic_of.get(cid)
            if t is None:
                unknown[cid] = unknown.get(cid, 0) + 1
                continue
            self._msgs.append((lt, pt, t, seq, data))
            recovered[t] = recovered.get(t, 0) + 1
            if per_channel_seq:
                self._seqs.setdefault(t, []).append(seq)
        for t, k in recovered.items():
            self.topics[t].count += k
        for cid, k in unknown.items():
            scan._loss(kind="unknown_channel", offset=0, length=0,
                       detail=f"channel id {cid} has no channel record in this file", messages=k,
                       topics={f"<unknown channel {cid}>": k})
        rep.messages -= sum(unknown.values())
        self._facts.append(_file_facts(scan, recovered))

    def _finish_report(self) -> None:
        r = self.report
        r.recovered = len(self._msgs)
        r.recovered_by_topic = {t: i.count for t, i in self.topics.items()}
        for f in r.files:
            for loss in f.losses:
                r.at_least_lost += loss.at_least
        declared = self.declared
        repair = None
        if declared is not None and _loss.REPAIR_KEY in declared.custom_data:
            try:
                repair = json.loads(declared.custom_data[_loss.REPAIR_KEY])
            except ValueError as exc:
                declared.problems.append(f"{declared.path}: custom_data.{_loss.REPAIR_KEY} is not JSON "
                                         f"({exc})")
        if self.path.is_dir() and declared is None:
            problems = [f"{self.path}: no metadata.yaml (rosbag2 tools cannot open the folder; "
                        "'skewwind repair' writes one)"]
        else:
            problems = []
        interval = self.metadata.get(WRITER_RECORD, {}).get("chunk_interval_s", "")
        r.loss = _loss.account(
            self._facts, r.missing_files, r.recovered_by_topic, declared=declared,
            flush=read_flush_log(self.path) if self.path.is_dir() else None,
            sequences=_loss.sequence_gaps(self._seqs), chunk_interval_s=float(interval) if interval else None,
            repair=repair if isinstance(repair, dict) else None)
        r.loss.problems[:0] = problems
        r.lost_known, r.lost_by_topic = r.loss.lost, dict(r.loss.by_topic)
        r.lost_unknown_regions = r.loss.unknown_regions

    # ----------------------------------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        """Recovered messages."""
        return len(self._msgs)

    @property
    def start_ns(self) -> int:
        """Log time of the first recovered message [ns] (0 if none)."""
        return self._msgs[0][0] if self._msgs else 0

    @property
    def end_ns(self) -> int:
        """Log time of the last recovered message [ns] (0 if none)."""
        return self._msgs[-1][0] if self._msgs else 0

    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[RawMessage]:
        """Recovered messages in log-time order, optionally filtered by topic and [start_ns, end_ns]."""
        want = None if topics is None else set(topics)
        for lt, pt, t, seq, data in self._msgs:
            if start_ns is not None and lt < start_ns:
                continue
            if end_ns is not None and lt > end_ns:
                break
            if want is not None and t not in want:
                continue
            yield RawMessage(topic=t, type=self.topics[t].type, log_time=lt, publish_time=pt, data=data,
                             sequence=seq)

    def decode(self, msg: RawMessage) -> Any:
        """Deserialize a message with rclpy (installed type) or mcap_ros2's dynamic decoder (schema text)."""
        return self.decoder(msg.topic)(msg.data)

    def decoder(self, topic: str) -> Any:
        """A function CDR bytes -> message object for ``topic``."""
        cache = self.__dict__.setdefault("_decoders", {})
        if topic in cache:
            return cache[topic]
        info = self.topics[topic]
        try:
            # lazy: rclpy is optional for reading: without it the recorded definitions decode (below)
            from rclpy.serialization import deserialize_message

            cls = message_class(info.type)

            def fn(data: bytes, _c: Any = cls) -> Any:
                return deserialize_message(data, _c)
        except ImportError:
            from mcap_ros2._dynamic import generate_dynamic  # lazy: only the fallback without rclpy

            fn = generate_dynamic(info.type, info.definition)[info.type]
        cache[topic] = fn
        return fn
