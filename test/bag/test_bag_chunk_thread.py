"""The bag writer's chunk thread: the same bag as the writer on one thread, back-pressure, failures raised on
the caller's thread, and nothing queued lost when the caller dies without closing."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading

import pytest

pytest.importorskip("rclpy")

from bag_fixtures import TOPICS, make_messages  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from skewwind_ros.bag.chunk_thread import ChunkThread  # noqa: E402
from skewwind_ros.bag.mcap_file import McapFile  # noqa: E402
from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.bag.writer import BagWriter  # noqa: E402

META = {"seed": "7", "bridge_id": "test"}


def _write(path, msgs_, **kw) -> BagWriter:
    w = BagWriter(path, metadata=META, chunk_interval_s=None, **kw)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, d, ts in msgs_:
        w.write(t, d, ts)
    return w


@pytest.mark.parametrize(("compression", "split"), [("zstd", None), ("lz4", None), ("none", None),
                                                    ("zstd", 40_000)])
def test_chunk_thread_writes_the_same_bytes(tmp_path, compression, split):
    """Independent truth: the writer without the thread (itself read back by rosbags and mcap in
    test_bag_writer.py). Chunks close by size only, so both bags have the same chunks, byte for byte."""
    msgs_ = [(t, serialize_message(m), ts) for t, m, ts in make_messages(400)]
    kw = {"compression": compression, "chunk_size": 6_000, "split_size": split, "flush_log_s": 0.25}
    a, b = tmp_path / "a" / "bag", tmp_path / "b" / "bag"  # the same name: file names are in the files
    _write(a, msgs_, **kw).close()
    _write(b, msgs_, chunk_thread=True, max_pending_chunks=1, **kw).close()
    names = sorted(p.name for p in a.glob("*.mcap"))
    assert names == sorted(p.name for p in b.glob("*.mcap")) and (len(names) > 1) == (split is not None)
    for name in [*names, "metadata.yaml"]:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    r = BagReader(b)
    assert r.report.intact and r.report.loss.exact and r.report.recovered == len(msgs_)
    assert len(r.report.loss.exact_from) == 3  # metadata.yaml, the summaries and the closed flush log agree


def test_flushed_counts_only_chunks_with_the_os(tmp_path, monkeypatch):
    """While a chunk is being written on the thread, it is handed, not flushed: the count the recorder
    prints and the flush log say only what a crash would keep."""
    gate, entered = threading.Event(), threading.Event()
    real = McapFile.write_chunk

    def slow(self, p, lock=None):
        entered.set()
        gate.wait(60)
        real(self, p, lock)

    monkeypatch.setattr(McapFile, "write_chunk", slow)
    msgs_ = [(t, serialize_message(m), ts) for t, m, ts in make_messages(100)]
    w = BagWriter(tmp_path / "b", chunk_size=1 << 30, chunk_interval_s=None, chunk_thread=True,
                  flush_log_s=1e-6)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, d, ts in msgs_:
        w.write(t, d, ts)
    w._close_chunk()  # the chunk goes to the thread, which is held in write_chunk
    assert entered.wait(60)
    assert w.flushed_messages == 0 and w.message_count == len(msgs_)
    gate.set()
    w.flush()  # waits for the thread
    assert w.flushed_messages == len(msgs_)
    w.close()
    assert BagReader(tmp_path / "b").report.intact


def test_submit_blocks_while_the_queue_is_full():
    """Back-pressure: with max_pending jobs waiting behind a running one, submit waits."""
    gate = threading.Event()
    ct = ChunkThread("test", max_pending=2)
    ran: list[int] = []
    ct.submit(lambda: (gate.wait(60), ran.append(0)))
    ct.submit(lambda: ran.append(1))
    ct.submit(lambda: ran.append(2))  # the queue now holds 2 (the first may or may not have started)
    done = threading.Event()
    t = threading.Thread(target=lambda: (ct.submit(lambda: ran.append(3)), ct.submit(lambda: ran.append(4)),
                                         done.set()))
    t.start()
    assert not done.wait(0.5)  # blocked: at most 2 wait, the first is held
    gate.set()
    t.join(60)
    ct.close()
    assert done.is_set() and ran == [0, 1, 2, 3, 4]


def test_a_failed_chunk_write_is_raised_and_nothing_after_it_written(tmp_path, monkeypatch):
    calls = []

    def fail(self, p, lock=None):
        calls.append(p.c_n)
        raise OSError(28, "No space left on device")

    msgs_ = [(t, serialize_message(m), ts) for t, m, ts in make_messages(100)]
    w = BagWriter(tmp_path / "b", chunk_size=1 << 30, chunk_interval_s=None, chunk_thread=True)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, d, ts in msgs_[:50]:
        w.write(t, d, ts)
    monkeypatch.setattr(McapFile, "write_chunk", fail)
    with pytest.raises(OSError, match="No space left"):
        w.flush()  # raised here, on the caller's thread
    for t, d, ts in msgs_[50:]:
        w.write(t, d, ts)
    w._close_chunk()  # queued, never run: the thread stopped at the failure
    w._sync()
    assert calls == [50]
    assert w.flushed_messages == 0
    w.close()  # ends the thread


_DIES = textwrap.dedent("""
    import sys
    from rclpy.serialization import serialize_message
    sys.path.insert(0, sys.argv[2])
    from bag_fixtures import TOPICS, make_messages
    from skewwind_ros.bag.writer import BagWriter
    w = BagWriter(sys.argv[1], chunk_size=4_000, chunk_interval_s=None, chunk_thread=True,
                  max_pending_chunks=8)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, m, ts in make_messages(200):
        w.write(t, serialize_message(m), ts)
    print(w.message_count, w.message_count - w._file.c_n, flush=True)  # all, those of closed chunks
    raise RuntimeError("the caller dies without closing the writer")
""")


def test_caller_dies_without_close_queued_chunks_still_written(tmp_path):
    """An unhandled exception on the main thread: the process still ends (the thread does not hold it) and
    every chunk that was queued is on disk (only the open chunk is lost, as without the thread)."""
    from pathlib import Path

    script = tmp_path / "dies.py"
    script.write_text(_DIES)
    out = tmp_path / "b"
    res = subprocess.run([sys.executable, str(script), str(out), str(Path(__file__).parent)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "the caller dies" in res.stderr, res.stderr[-2000:]
    total, closed = map(int, res.stdout.split()[-2:])
    r = BagReader(out)
    assert 0 < closed < total and r.report.recovered == closed and not r.report.intact
