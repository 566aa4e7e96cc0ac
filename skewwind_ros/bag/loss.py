"""What a bag lost: one account from every source the bag offers, and the reports that carry it.

A bag can say how many messages it should hold in several places, each covering a different part:

==========================  ==================================================================  ========
source                      what it tells                                                       covers
==========================  ==================================================================  ========
MCAP summary statistics     exact messages per channel of a file (and the chunk indexes,        one file
                            when the statistics are missing)
message indexes             exact messages per channel of a damaged chunk they follow           a chunk
truncated chunk prefix      at least the messages decodable from a cut chunk                    a chunk
``metadata.yaml``           exact messages per topic of the files it lists                      listed
sequence numbers            ours count per channel from 1: a gap is an exact count              head,
                                                                                                middle
flush log                   messages handed to the writer by its last line (exact when closed)  the bag
repair record              the account made when ``skewwind repair`` rewrote the bag            the bag
==========================  ==================================================================  ========

:func:`account` merges them: per topic the known loss is the largest lower bound any source gives (every
source's count is at most the truth), and the loss is **exact** when a source that covers the whole bag
knows it (every file's summary, a ``metadata.yaml`` listing every file, a closed flush log, an exact repair
record) and no other source contradicts it. Otherwise the rest is *unknown*; after a ``kill -9`` it can only
be the unflushed tail, which the flush log bounds to the last ``N`` s before the recorder stopped (its
measured cadence), or else the writer's declared chunk interval. Contradictions and malformed sources are
named in ``problems``, never silently ignored.

:class:`BagReport` (what the reader and ``repair`` found, with the :class:`LossReport`) is the one report
that the replay node, ``skewwind replay``, ``skewwind repair`` and ``skewwind validate`` print.

Public names: :class:`Loss`, :class:`FileReport`, :class:`FileFacts`, :class:`LossReport`,
:class:`BagReport`, :func:`account`, :func:`sequence_gaps`, :data:`REPAIR_KEY`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from skewwind_ros.bag.flushlog import FlushLog
from skewwind_ros.bag.metadata import Declared

__all__ = ["Loss", "FileReport", "FileFacts", "LossReport", "BagReport", "account", "sequence_gaps",
           "REPAIR_KEY"]

#: ``custom_data`` key of metadata.yaml under which ``skewwind repair`` keeps its loss account (JSON)
REPAIR_KEY = "skewwind_repair"


@dataclass
class Loss:
    """A damaged region of one file and what it held.

    ``messages`` is the number of messages in the region when known exactly, else None; ``at_least`` is a
    lower bound (messages decoded from a truncated chunk's decompressible prefix, not replayed); ``topics``
    maps topic -> messages lost there when known.
    """

    file: str
    kind: str
    offset: int
    length: int
    detail: str
    messages: int | None = None
    at_least: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None


@dataclass
class FileReport:
    """What one MCAP file gave."""

    file: str
    size: int
    header_ok: bool = False
    footer_ok: bool = False
    summary_ok: bool = False
    chunks_ok: int = 0
    chunks_lost: int = 0
    messages: int = 0
    expected: int | None = None
    losses: list[Loss] = field(default_factory=list)
    library: str = ""
    profile: str = ""
    #: chunk compression -> number of intact chunks (``none`` for uncompressed chunks)
    compression: dict[str, int] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        """Header, footer and no damaged region."""
        return self.header_ok and self.footer_ok and not self.losses


@dataclass
class FileFacts:
    """One file's part of the account: recovered and (when a summary tells) expected messages per topic."""

    name: str
    recovered: dict[str, int]
    expected: dict[str, int] | None = None
    expected_from: str = ""
    regions: dict[str, int] = field(default_factory=dict)
    unknown_regions: int = 0


@dataclass
class LossReport:
    """The merged loss account of a bag (see module docstring).

    ``lost`` / ``by_topic``: messages known lost [messages] (the truth when ``exact``, else a lower bound);
    ``tail_bound_s``: when not exact, the unknown rest is at most the last ``tail_bound_s`` seconds of the
    recording (None: no source bounds it); ``unknown_regions``: damaged regions no source could count;
    ``exact_from``: the sources that know the whole truth; ``sources``: one line per finding;
    ``problems``: malformed sources and contradictions.
    """

    lost: int = 0
    by_topic: dict[str, int] = field(default_factory=dict)
    exact: bool = True
    exact_from: list[str] = field(default_factory=list)
    tail_bound_s: float | None = None
    tail_from: str = ""
    unknown_regions: int = 0
    sources: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def text(self) -> str:
        """One line: what was lost, and how sure that is."""
        topics = f" {dict(sorted(self.by_topic.items()))}" if self.by_topic else ""
        if self.exact:
            how = f"exact, from {', '.join(self.exact_from)}" if self.exact_from else "exact"
            return f"lost: {self.lost} messages ({how}){topics}"
        line = f"lost: {self.lost} known{topics}, plus unknown"
        if self.tail_bound_s is not None:
            line += f", at most the last {self.tail_bound_s:.2f} s ({self.tail_from})"
        else:
            line += " (no source bounds the messages after the last recovered one)"
        if self.unknown_regions:
            line += f"; {self.unknown_regions} damaged region(s) of unknown content"
        return line

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["text"] = self.text()
        return d


@dataclass
class BagReport:
    """Per-file reports, the totals and the loss account (``loss``) of a bag."""

    path: str
    files: list[FileReport] = field(default_factory=list)
    missing_files: list[str] = field(default_factory=list)
    recovered: int = 0
    recovered_by_topic: dict[str, int] = field(default_factory=dict)
    lost_known: int = 0
    lost_by_topic: dict[str, int] = field(default_factory=dict)
    lost_unknown_regions: int = 0
    at_least_lost: int = 0
    loss: LossReport = field(default_factory=LossReport)

    @property
    def files_complete(self) -> bool:
        """Every file complete (header, all chunks, summary, footer) and none missing."""
        return not self.missing_files and all(f.complete for f in self.files)

    @property
    def intact(self) -> bool:
        """Complete files, nothing lost (exactly), and no malformed or contradicting source."""
        return self.files_complete and self.loss.exact and self.loss.lost == 0 and not self.loss.problems

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["intact"] = self.intact
        d["files_complete"] = self.files_complete
        d["loss"] = self.loss.to_dict()
        return d

    def text(self) -> str:
        """Human-readable summary of what was read and what was lost."""
        lines = [f"bag {self.path}: {self.recovered} messages recovered in {len(self.files)} file(s)"
                 + (" (intact)" if self.intact else "")]
        for f in self.files:
            exp = f", expected {f.expected}" if f.expected is not None else ""
            lines.append(f"  {Path(f.file).name}: {'ok' if f.complete else 'DAMAGED'}, {f.messages} messages"
                         f"{exp}, chunks ok {f.chunks_ok}, lost {f.chunks_lost}, summary "
                         f"{'yes' if f.summary_ok else 'no'}")
            for loss in f.losses:
                n = (f"{loss.messages} messages" if loss.messages is not None
                     else (f"at least {loss.at_least} messages" if loss.at_least else "unknown messages"))
                t = ""
                if loss.start_ns is not None:
                    t = f", log time {loss.start_ns / 1e9:.3f}..{(loss.end_ns or loss.start_ns) / 1e9:.3f} s"
                lines.append(f"    LOST {loss.kind} at byte {loss.offset} (+{loss.length}): {n}{t}; "
                             f"{loss.detail}" + (f" {loss.topics}" if loss.topics else ""))
        for m in self.missing_files:
            lines.append(f"  MISSING file listed in metadata.yaml: {m}")
        if self.at_least_lost:
            lines.append(f"  incomplete chunk(s) held at least {self.at_least_lost} more messages")
        lines += [f"  PROBLEM {p}" for p in self.loss.problems]
        lines += [f"  source {s}" for s in self.loss.sources]
        lines.append(f"  {self.loss.text()}")
        return "\n".join(lines)


def sequence_gaps(seqs: Mapping[str, Iterable[int]]) -> dict[str, int]:
    """Messages missing per topic from sequence numbers that count from 1 per channel: ``max - distinct``
    (the head and every gap; what came after the last one is not seen)."""
    out = {}
    for t, s in seqs.items():
        u = np.unique(np.fromiter(s, dtype=np.int64))
        u = u[u > 0]
        if len(u) and int(u[-1]) > len(u):
            out[t] = int(u[-1]) - len(u)
    return out


class _Merge:
    """Per-topic lower bounds and the sources that claim the whole truth."""

    def __init__(self, rep: LossReport) -> None:
        self.rep = rep
        self.known: dict[str, int] = {}
        self.exact: dict[str, dict[str, int]] = {}

    def bound(self, source: str, per_topic: Mapping[str, int], exact: bool = False) -> None:
        d = {t: int(k) for t, k in per_topic.items() if k > 0}
        for t, k in d.items():
            self.known[t] = max(self.known.get(t, 0), k)
        if d:
            self.rep.sources.append(f"{source}: {sum(d.values())} lost {dict(sorted(d.items()))}")
        if exact:
            self.exact[source] = d


def _files(m: _Merge, files: list[FileFacts], missing: list[str]) -> None:
    """File-level losses; exact when every file's expected content is known (and no file is missing)."""
    total: dict[str, int] = {}
    all_known = bool(files) and not missing
    for f in files:
        if f.expected is not None:
            d = {t: e - f.recovered.get(t, 0) for t, e in f.expected.items()}
        else:
            d, all_known = dict(f.regions), False
        m.rep.unknown_regions += f.unknown_regions
        for t, k in d.items():
            if k > 0:
                total[t] = total.get(t, 0) + k
    m.bound("files (MCAP summaries, message indexes, chunk prefixes)", total, exact=all_known)


def _metadata(m: _Merge, d: Declared, files: list[FileFacts], recovered: Mapping[str, int]) -> None:
    """metadata.yaml counts: exact when it lists every file present, else a bound for the files it lists."""
    m.rep.problems += d.problems
    if not d.counts_ok:
        return
    listed = set(d.relative_file_paths) | set(d.files)
    present = {f.name for f in files}
    if present and present <= listed:
        diff = {t: n - recovered.get(t, 0) for t, n in d.by_topic.items()}
        extra = sorted(t for t in recovered if t not in d.by_topic and recovered[t] > 0)
        stale = {t: -k for t, k in diff.items() if k < 0}
        if stale or extra:
            m.rep.problems.append(f"{d.path}: declares fewer messages than the bag holds (more recovered on "
                                  f"{stale or extra}): a stale metadata.yaml, not used as a count")
            return
        m.bound("metadata.yaml", diff, exact=True)
        return
    got: dict[str, int] = {}
    for f in files:
        if f.name in listed:
            for t, k in f.recovered.items():
                got[t] = got.get(t, 0) + k
    m.bound("metadata.yaml (files it lists)", {t: n - got.get(t, 0) for t, n in d.by_topic.items()})


def _flush_log(m: _Merge, log: FlushLog, recovered: Mapping[str, int]) -> None:
    m.rep.problems += log.problems
    diff = {t: n - recovered.get(t, 0) for t, n in log.handed.items()}
    if log.closed and any(k < 0 for k in diff.values()):
        m.rep.problems.append(f"{log.path}: its close line counts fewer messages than the bag holds")
        return
    m.bound("flush log (closed)" if log.closed else "flush log (handed to the writer, not in the bag)", diff,
            exact=log.closed)


def account(files: list[FileFacts], missing: list[str], recovered: Mapping[str, int], *,
            declared: Declared | None = None, flush: FlushLog | None = None,
            sequences: Mapping[str, int] | None = None, chunk_interval_s: float | None = None,
            repair: Mapping[str, Any] | None = None) -> LossReport:
    """Merge every source into one :class:`LossReport` (see module docstring).

    Parameters
    ----------
    files : list of FileFacts
        Per MCAP file: recovered and expected counts per topic, damaged regions.
    missing : list of str
        Files listed in metadata.yaml but absent.
    recovered : mapping of str to int
        Messages recovered per topic (whole bag).
    declared : Declared, optional
        metadata.yaml as read and checked (:func:`~skewwind_ros.bag.metadata.read_metadata_yaml`).
    flush : FlushLog, optional
        The recorder's flush log.
    sequences : mapping of str to int, optional
        Per topic, messages missing from the per-channel sequence numbers (:func:`sequence_gaps`).
    chunk_interval_s : float, optional
        The writer's declared chunk interval [s] (bounds the unflushed tail when no flush log does).
    repair : mapping, optional
        The loss account ``skewwind repair`` recorded (metadata.yaml ``custom_data[REPAIR_KEY]``).
    """
    rep = LossReport()
    m = _Merge(rep)
    _files(m, files, missing)
    if repair is not None:
        # the bag was rewritten: its files and metadata.yaml now describe what was kept, not what was
        # recorded; the repair's own account (and the flush log) speak for the recording
        m.exact.clear()
        m.bound("repair record", repair.get("by_topic", {}), exact=bool(repair.get("exact")))
    elif declared is not None:
        _metadata(m, declared, files, recovered)
    if sequences:
        m.bound("sequence numbers", sequences)
    if flush is not None:
        _flush_log(m, flush, recovered)
    for src, d in list(m.exact.items()):
        low = {t: k for t, k in m.known.items() if k > d.get(t, 0)}
        if low:
            rep.problems.append(f"{src} claims the whole count, but other sources know more lost on {low}")
            del m.exact[src]
    rep.by_topic = dict(sorted(m.known.items()))
    rep.lost = sum(rep.by_topic.values())
    rep.exact_from = [("every file's MCAP summary" if s.startswith("files") else s) for s in m.exact]
    rep.exact = bool(rep.exact_from)
    if not rep.exact:
        _tail(rep, flush, repair, chunk_interval_s)
    return rep


def _tail(rep: LossReport, flush: FlushLog | None, repair: Mapping[str, Any] | None,
          chunk_interval_s: float | None) -> None:
    """The bound on the unknown rest: the flush log's measured cadence, a repair record's, or the writer's
    chunk interval."""
    if flush is not None and flush.tail_bound_s is not None:
        rep.tail_bound_s = flush.tail_bound_s
        rep.tail_from = "after the flush log's last line; its measured cadence"
    elif repair is not None and repair.get("tail_bound_s") is not None:
        rep.tail_bound_s = float(repair["tail_bound_s"])
        rep.tail_from = f"as the repair found: {repair.get('tail_from', '')}".rstrip(": ")
    elif chunk_interval_s:
        rep.tail_bound_s = float(chunk_interval_s)
        rep.tail_from = "the writer's chunk interval; no flush log measured the recorder"
