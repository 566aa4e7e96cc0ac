"""The loss account: every source a bag offers (metadata.yaml, summaries, sequence numbers, the flush log)
gives the true loss whenever one of them knows it; otherwise "unknown, at most the last N s"."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from bag_fixtures import TOPICS, make_messages  # noqa: E402

from skewwind_ros.bag.reader import BagReader  # noqa: E402
from skewwind_ros.bag.repair import repair_bag  # noqa: E402


def _chunks(f):
    """[(chunk start, end of its message indexes, {topic: messages})] from the intact file's summary."""
    from mcap.reader import make_reader

    with open(f, "rb") as fh:
        s = make_reader(fh).get_summary()
    topic = {cid: c.topic for cid, c in s.channels.items()}
    out = []
    for ci in s.chunk_indexes:
        counts, offs = {}, sorted(ci.message_index_offsets.items(), key=lambda kv: kv[1])
        end = offs[0][1] + ci.message_index_length
        for k, (cid, off) in enumerate(offs):
            nxt = offs[k + 1][1] if k + 1 < len(offs) else end
            counts[topic[cid]] = (nxt - off - 15) // 16
        out.append((ci.chunk_start_offset, end, counts))
    return out


def _by_topic(written):
    out = {}
    for t, _d, _ts in written:
        out[t] = out.get(t, 0) + 1
    return out


def _sub(a, b):
    return {t: a.get(t, 0) - b.get(t, 0) for t in a if a.get(t, 0) - b.get(t, 0) > 0}


def test_cut_between_chunks_loss_is_exact_from_metadata_yaml(small_bag, tmp_path):
    """A file cut exactly at a chunk boundary holds no damaged record; metadata.yaml declares the rest."""
    path, written = small_bag
    f = path / "small_0.mcap"
    chunks = _chunks(f)
    cut = chunks[len(chunks) // 2][1]  # right after a chunk's message indexes
    kept = {}
    for _s, e, c in chunks:
        if e <= cut:
            for t, k in c.items():
                kept[t] = kept.get(t, 0) + k
    bad = tmp_path / "cut"
    shutil.copytree(path, bad)
    (bad / "small_0.mcap").write_bytes(f.read_bytes()[:cut])
    r = BagReader(bad)
    assert r.report.recovered == sum(kept.values())
    truth = _sub(_by_topic(written), kept)
    assert r.report.lost_by_topic == truth and r.report.lost_known == len(written) - sum(kept.values())
    assert not r.report.intact
    assert r.report.loss.exact and "metadata.yaml" in r.report.loss.exact_from
    assert f"lost: {r.report.lost_known} messages (exact" in r.report.text()
    # repair keeps the account: the repaired bag still says what the recording lost
    repair_bag(bad)
    r2 = BagReader(bad)
    assert r2.report.files_complete and r2.report.loss.exact and r2.report.lost_by_topic == truth


def test_sequence_numbers_count_a_lost_middle_chunk_exactly(small_bag, tmp_path):
    """No summary, no metadata.yaml, a middle chunk destroyed with its indexes: the per-channel sequence
    numbers still count it, per topic; the tail after the cut stays unknown (bounded: the chunk interval)."""
    path, written = small_bag
    f = path / "small_0.mcap"
    chunks = _chunks(f)
    s2, e2, lost_mid = chunks[2]
    cut = chunks[-3][1]
    data = bytearray(f.read_bytes()[:cut])
    data[s2: e2] = b"\xff" * (e2 - s2)  # chunk and its message indexes: unreadable bytes
    bad = tmp_path / "mid"
    shutil.copytree(path, bad)
    (bad / "metadata.yaml").unlink()
    (bad / "small_0.mcap").write_bytes(bytes(data))
    r = BagReader(bad)
    assert r.report.lost_by_topic == {t: k for t, k in lost_mid.items() if k}
    loss = r.report.loss
    assert loss.by_topic == {t: k for t, k in lost_mid.items() if k}  # exactly the middle chunk, per topic
    assert not loss.exact and loss.tail_bound_s == pytest.approx(1.0)  # the writer's chunk interval
    assert "unknown, at most the last 1.00 s" in loss.text()
    assert any("no metadata.yaml" in p for p in loss.problems)


@pytest.mark.parametrize("text, what", [
    ("rosbag2_bagfile_information: [unclosed", "not valid YAML"),
    ("just a string\n", "no 'rosbag2_bagfile_information'"),
    ("a: &x [1, 2]\nb: *x\n", "alias"),
    ("[" * 100_000, "nesting"),  # a recursion bomb (on main: RecursionError out of the reader)
    (None, "message_count"),  # counts of the wrong type (filled in below)
    ("rosbag2_bagfile_information:\n  message_count: -5\n  relative_file_paths: [small_0.mcap]\n",
     "'message_count' must be an integer >= 0, got -5"),
])
def test_malformed_metadata_is_reported_never_ignored(small_bag, tmp_path, text, what):
    path, written = small_bag
    bad = tmp_path / "meta"
    shutil.copytree(path, bad)
    if text is None:
        import yaml

        doc = yaml.safe_load((bad / "metadata.yaml").read_text())
        doc["rosbag2_bagfile_information"]["topics_with_message_count"][0]["message_count"] = "many"
        text = yaml.safe_dump(doc)
    (bad / "metadata.yaml").write_text(text)
    r = BagReader(bad)  # never a crash
    assert r.report.recovered == len(written)  # the messages are all there
    assert not r.report.intact
    probs = r.report.loss.problems
    assert probs and all(str(bad / "metadata.yaml") in p for p in probs) and any(what in p for p in probs)
    assert "PROBLEM" in r.report.text()
    assert r.report.loss.exact and r.report.lost_known == 0  # the summaries still know the truth
    # the same report from the command line, no traceback
    res = subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "repair", str(bad), "-o",
                          str(tmp_path / "fixed")], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and what in res.stdout and "Traceback" not in res.stderr


@pytest.mark.parametrize("chunk_thread", [False, True])
def test_kill_leaves_known_and_bounded_unknown_loss(tmp_path, chunk_thread):
    """The state a kill -9 leaves (the folder as it is on disk while the writer runs): the flush log
    knows what was handed but not flushed (exact per topic); messages after its last line are unknown,
    at most its measured cadence. Checked against the truth: what was written."""
    from rclpy.serialization import serialize_message

    from skewwind_ros.bag.writer import BagWriter

    out = tmp_path / "live"
    msgs_ = [(t, serialize_message(m), ts) for t, m, ts in make_messages(200)]
    w = BagWriter(out, chunk_size=1 << 30, chunk_interval_s=3600.0, flush_log_s=1e-6,
                  chunk_thread=chunk_thread)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, d, ts in msgs_[:300]:
        w.write(t, d, ts)
    w.flush()  # 300 on disk
    for t, d, ts in msgs_[300:500]:
        w.write(t, d, ts)
    assert w.flush_if_due() is False  # no chunk due; a beat line: 200 handed, not flushed
    for t, d, ts in msgs_[500:520]:
        w.write(t, d, ts)  # after the last line: nobody can know these
    dead = tmp_path / "dead"
    shutil.copytree(out, dead)  # what kill -9 now would leave on disk
    w.close()
    r = BagReader(dead)
    loss = r.report.loss
    assert r.report.recovered == 300
    assert loss.by_topic == _sub(_by_topic(msgs_[:500]), _by_topic(msgs_[:300]))  # exactly the handed 200
    assert loss.lost == 200 and not loss.exact
    assert loss.tail_bound_s is not None and loss.tail_bound_s < 1.0
    assert "unknown, at most the last" in loss.text() and "flush log" in loss.text()
    res = repair_bag(dead)
    assert res.messages == 300 and "lost: 200 known" in res.text()
    rep = json.loads(json.dumps(BagReader(dead).report.to_dict()))
    assert rep["loss"]["lost"] == 200 and not rep["intact"]
    # the cleanly closed original: exact, nothing lost, from every source at once
    r = BagReader(out)
    assert r.report.intact and r.report.loss.exact and len(r.report.loss.exact_from) == 3


def test_foreign_bag_without_sources_says_unknown(tmp_path):
    """A bag of another writer cut between chunks, without metadata.yaml: nothing bounds the loss."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    path = tmp_path / "other"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as wr:
        c = wr.add_connection("/x", "std_msgs/msg/String", typestore=store)
        for k in range(50):
            wr.write(c, k, store.serialize_cdr(T["std_msgs/msg/String"](f"m{k}"), "std_msgs/msg/String"))
    f = next(path.glob("*.mcap"))
    f.write_bytes(f.read_bytes()[: _chunks(f)[-1][1]])  # cut after the last chunk: no summary, no footer
    (path / "metadata.yaml").unlink()
    r = BagReader(path)
    assert r.report.recovered == 50
    assert "no source bounds" in r.report.text()
    assert not r.report.loss.exact and r.report.loss.tail_bound_s is None
    assert "no source bounds" in r.report.loss.text()


def test_contradicting_sources_are_named(small_bag, tmp_path):
    """A metadata.yaml that declares fewer messages than the bag holds is stale: named, not trusted."""
    import yaml

    path, written = small_bag
    bad = tmp_path / "stale"
    shutil.copytree(path, bad)
    doc = yaml.safe_load((bad / "metadata.yaml").read_text())
    info = doc["rosbag2_bagfile_information"]
    info["topics_with_message_count"][1]["message_count"] -= 7
    info["message_count"] -= 7
    info["files"][0]["message_count"] -= 7
    (bad / "metadata.yaml").write_text(yaml.safe_dump(doc))
    r = BagReader(bad)
    assert not r.report.intact and "stale" in r.report.text()
    assert any("stale" in p for p in r.report.loss.problems)
    assert r.report.recovered == len(written) and r.report.lost_known == 0


@pytest.mark.parametrize("chunk_thread", [False, True])
def test_kill_after_a_split_uses_every_source(tmp_path, chunk_thread):
    """Killed while writing the second file of a split bag: metadata.yaml (written at the split) lists only
    the first file, the second has no summary; the flush log knows the unflushed messages of both."""
    from rclpy.serialization import serialize_message

    from skewwind_ros.bag.writer import BagWriter

    out = tmp_path / "split"
    msgs_ = [(t, serialize_message(m), ts) for t, m, ts in make_messages(300)]
    w = BagWriter(out, chunk_size=8_000, chunk_interval_s=3600.0, split_size=30_000, flush_log_s=1e-6,
                  chunk_thread=chunk_thread)
    for topic, typ in TOPICS.items():
        w.add_topic(topic, typ)
    for t, d, ts in msgs_[:700]:
        w.write(t, d, ts)
    w.flush_if_due()
    assert len(w.files) >= 2 and (out / "metadata.yaml").exists()
    handed, flushed = w.message_count, w.flushed_messages
    assert handed > flushed  # a pending chunk in memory
    dead = tmp_path / "dead"
    shutil.copytree(out, dead)
    w.close()
    r = BagReader(dead)
    loss = r.report.loss
    assert r.report.recovered == flushed
    assert loss.by_topic == _sub(_by_topic(msgs_[:700]), {t: r.topics[t].count for t in r.topics})
    assert loss.lost == handed - flushed and not loss.exact
    assert loss.problems == []  # a metadata.yaml that lists fewer files is not stale, only partial
    assert "unknown, at most the last" in loss.text()


def test_flush_log_torn_or_damaged_lines(tmp_path):
    """A torn last line (the recorder died writing it) is ignored; a garbled one is named; the last readable
    counts line is what counts."""
    from skewwind_ros.bag.flushlog import FLUSH_LOG, read_flush_log

    lines = ['{"event":"open","wall_ns":1,"beat_s":0.25,"chunk_interval_s":1.0}',
             '{"event":"topic","id":1,"name":"/a"}',
             '{"event":"flush","wall_ns":2,"handed":{"1":10},"flushed":{"1":10},"handed_log_ns":0,'
             '"flushed_log_ns":0,"tick_gap_max_s":0.3}',
             '{"event":"beat","wall_ns":3,"handed":{"1":25},"flushed":{"1":10},"handed_log_ns":0,'
             '"flushed_log_ns":0,"tick_gap_max_s":0.4}',
             '{"event":"beat","wall_ns":4,"hand']
    (tmp_path / FLUSH_LOG).write_text("\n".join(lines))
    log = read_flush_log(tmp_path)
    assert log.handed == {"/a": 25} and log.flushed == {"/a": 10} and not log.closed and not log.problems
    assert log.tail_bound_s == pytest.approx(0.25 + 0.4)
    (tmp_path / FLUSH_LOG).write_text("\n".join(lines[:3] + ["#garbage", lines[3][:40]]) + "\n")
    log = read_flush_log(tmp_path)
    assert log.handed == {"/a": 10} and len(log.problems) == 2 and "line 5" in log.problems[0]
