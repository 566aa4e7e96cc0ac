"""Bag benchmarks: writing, reading, replay and recording throughput for the twin's real topics.

Measured in one run, each against a baseline on the same data:

1. write: :class:`~skewwind_ros.bag.writer.BagWriter` writing the twin's topic set (per-sample
   Vector3Stamped / Imu / PointStamped of the default bridge's 3 anemometers, 10 accelerometers, 3 GNSS,
   plus the batched PointCloud2 tables and /clock per 1 s block), messages built from arrays with
   ``skewwind_ros.msgs`` and serialized by rclpy, vs the ``rosbags`` rosbag2 MCAP writer writing the same CDR;
2. read: the tolerant :class:`~skewwind_ros.bag.reader.BagReader` vs ``rosbags`` AnyReader vs the plain
   ``mcap`` reader, all reading the same file completely;
3. replay: the ``replay`` node in ``fast`` mode publishing the per-sample topics to a ``recorder`` node
   (messages/s published, and whether the recorder received every one);
4. record at 50x and 100x real time: a publisher process emitting the twin's topics at 50 / 100 times their
   real-time rates (raw CDR, stamps patched per message) while the ``recorder`` node records; zero loss is
   checked per topic by counting distinct stamps against the publisher's count;
5. the lockstep twin (``bench twin``'s four node processes, linear, block 100, per-sample topics) without and
   with a ``recorder`` of every twin topic beside it, interleaved, median of ``--runs``: the real-time
   factors and their ratio, and each recorded run's loss against the steps the twin published
   (``--lockstep-only`` runs just this).

The machine is shared (2 cores, other engineers' jobs): absolute numbers are noisy, ratios less so.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time

from mcap.reader import make_reader
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from skewwind_ros import msgs
from skewwind_ros.bag.reader import BagReader
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.bench import twin as bt
from skewwind_ros.contract import (
    BATCH_TOPIC,
    CLOCK_TOPIC,
    FORCE_TOPIC,
    MOTION_TOPIC,
    NAMESPACE,
    NODES_TOPIC,
    SENSORS_TOPIC,
    WIND_TOPIC,
    sensor_topic,
)
from skewwind_ros.msgs import PointCloud2, qos
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.rosenv import process_domain_lease
from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict

N_ANEM, N_ACC, N_GNSS, N_ELEM, N_NODES, BLOCK, FS = 3, 10, 3, 200, 201, 20, 20.0
TABLES = {  # topic -> (rows, items, fields) of the default bridge, one message per block
    WIND_TOPIC: (BLOCK, N_ELEM, ("u", "v", "w", "U", "beta", "theta")),
    BATCH_TOPIC: (BLOCK, N_ANEM, ("ve", "vn", "vu")),
    FORCE_TOPIC: (BLOCK, N_ELEM, ("fx", "fy", "fz", "mx", "my", "mz")),
    MOTION_TOPIC: (BLOCK, N_ELEM, ("dx", "dy", "dz", "rx", "ry", "rz", "vx", "vy", "vz",
                                                   "wx", "wy", "wz")),
    NODES_TOPIC: (BLOCK, N_NODES, ("dx", "dy", "dz", "rx", "ry", "rz")),
    SENSORS_TOPIC: (BLOCK, N_ACC + N_GNSS, ("ax", "ay", "az", "dx", "dy", "dz")),
}


def _twin_messages(seconds: float, with_tables: bool, seed: int = 0):
    """(topic, type, message) per step of ``seconds`` of twin output (time-ordered), built by msgs."""
    rng = np.random.default_rng(seed)
    n_blocks = int(seconds * FS / BLOCK)
    out = []
    dt = int(1e9 / FS)
    for b in range(n_blocks):
        t_b = b * BLOCK * dt
        out.append((CLOCK_TOPIC, "rosgraph_msgs/msg/Clock", msgs.clock_msg(t_b + (BLOCK - 1) * dt), t_b))
        if with_tables:
            for topic, (r, n, f) in TABLES.items():
                out.append((topic, "sensor_msgs/msg/PointCloud2",
                            msgs.table_to_cloud(rng.normal(size=(r, n, len(f))), f, t_b, "bridge"), t_b))
        for k in range(BLOCK):
            t = t_b + k * dt
            for i in range(N_ANEM):
                out.append((sensor_topic("anemometer", f"W{i + 1}"), "geometry_msgs/msg/Vector3Stamped",
                            msgs.vector3_stamped(rng.normal(size=3), t, "enu"), t))
            for i in range(N_ACC):
                out.append((sensor_topic("accelerometer", f"A{i + 1}", predicted=True), "sensor_msgs/msg/Imu",
                            msgs.imu_from_accel(rng.normal(size=3), t, f"A{i + 1}"), t))
            for i in range(N_GNSS):
                out.append((sensor_topic("gnss", f"G{i + 1}", predicted=True),
                            "geometry_msgs/msg/PointStamped",
                            msgs.point_stamped(rng.normal(size=3), t, "bridge"), t))
    return out


def _fmt(n: int, sec: float, nbytes: int) -> str:
    return f"{n / sec:>10.0f} msg/s {nbytes / sec / 1e6:>8.1f} MB/s ({n} msgs, {sec:.3f} s)"


def _time_writes(tmp: Path, items: list, tables: bool) -> tuple[Path, int, float, float, float, float]:
    """Write ``items`` four ways; returns (our bag's path, CDR bytes, seconds for BagWriter with rclpy
    serialization, BagWriter with CDR only, the same with its chunk thread (the recorder's writer), the
    rosbags Writer with CDR only)."""
    # lazy: rosbags is a test-only dependency (requirements/test.txt), the comparison needs it
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore

    # ours: build-from-arrays already done; time serialize + write (the in-process twin's path)
    t0 = time.perf_counter()
    path = tmp / f"ours_{tables}"
    w = BagWriter(path, chunk_interval_s=None)
    for topic, typ, _m, _t in items[: 1 + 6 * tables + 16]:
        w.add_topic(topic, typ)
    nbytes = 0
    for topic, _typ, m, t in items:
        d = serialize_message(m)
        nbytes += len(d)
        w.write(topic, d, t)
    w.close()
    t_ours = time.perf_counter() - t0
    cdr = [(topic, typ, serialize_message(m), t) for topic, typ, m, t in items]

    def cdr_only(name: str, chunk_thread: bool) -> float:  # seconds for BagWriter given CDR bytes
        t0 = time.perf_counter()
        w = BagWriter(tmp / f"{name}_{tables}", chunk_interval_s=None, chunk_thread=chunk_thread)
        for topic, typ, _d, _t in cdr[: 1 + 6 * tables + 16]:
            w.add_topic(topic, typ)
        for topic, _typ, d, t in cdr:
            w.write(topic, d, t)
        w.close()
        return time.perf_counter() - t0

    t_raw = cdr_only("ours_raw", False)
    t_thread = cdr_only("ours_thread", True)
    store = get_typestore(Stores.ROS2_JAZZY)
    t0 = time.perf_counter()
    rp = tmp / f"rosbags_{tables}"
    rw = Writer(rp, version=9, storage_plugin=StoragePlugin.MCAP)
    rw.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)  # zstd chunks, as ours
    rw.open()
    conns = {}
    for topic, typ, _d, _t in cdr[: 1 + 6 * tables + 16]:
        conns[topic] = rw.add_connection(topic, typ, typestore=store)
    for topic, _typ, d, t in cdr:
        rw.write(conns[topic], t, d)
    rw.close()
    t_rb = time.perf_counter() - t0
    return path, nbytes, t_ours, t_raw, t_thread, t_rb


def _time_reads(path: Path, n: int) -> tuple[float, float, float]:
    """Read every message of the bag at ``path`` (``n`` of them) three ways; seconds for BagReader, the
    rosbags AnyReader and mcap's make_reader."""
    # lazy: rosbags is a test-only dependency (requirements/test.txt), the comparison needs it
    from rosbags.highlevel import AnyReader

    t0 = time.perf_counter()
    r = BagReader(path)
    k = sum(1 for _ in r.messages())
    t_r = time.perf_counter() - t0
    t0 = time.perf_counter()
    with AnyReader([path]) as ar:
        k2 = sum(1 for _ in ar.messages())
    t_ar = time.perf_counter() - t0
    t0 = time.perf_counter()
    k3 = 0
    for f in sorted(path.glob("*.mcap")):
        with open(f, "rb") as fh:
            k3 += sum(1 for _ in make_reader(fh).iter_messages())
    t_mc = time.perf_counter() - t0
    assert k == k2 == k3 == n, (k, k2, k3, n)
    return t_r, t_ar, t_mc


def bench_write_read(tmp: Path, seconds: float, seconds_tables: float) -> dict[str, float]:
    res = {}
    for label, tables in (("per-sample topics", False), ("all twin topics incl. tables", True)):
        secs = seconds_tables if tables else seconds
        items = _twin_messages(secs, tables)
        n = len(items)
        path, nbytes, t_ours, t_raw, t_thread, t_rb = _time_writes(tmp, items, tables)
        print(f"write [{label}], {secs:g} s of twin output:")
        print(f"  BagWriter, serialize (rclpy) + write : {_fmt(n, t_ours, nbytes)}")
        print(f"  BagWriter, write CDR only            : {_fmt(n, t_raw, nbytes)}")
        print(f"  BagWriter, CDR only, chunk thread    : {_fmt(n, t_thread, nbytes)}")
        print(f"  rosbags Writer, write CDR only       : {_fmt(n, t_rb, nbytes)}")
        print(f"  ratio CDR-only write BagWriter / rosbags: {t_rb / t_raw:.2f}x; chunk thread / one thread: "
              f"{t_raw / t_thread:.2f}x")
        res[f"write_{tables}"] = n / t_ours
        # read the same file three ways
        t_r, t_ar, t_mc = _time_reads(path, n)
        print(f"read [{label}] (same file, every message):")
        print(f"  BagReader (tolerant scan)            : {_fmt(n, t_r, nbytes)}")
        print(f"  rosbags AnyReader                    : {_fmt(n, t_ar, nbytes)}")
        print(f"  mcap make_reader                     : {_fmt(n, t_mc, nbytes)}")
        print(f"  ratio BagReader / rosbags: {t_ar / t_r:.2f}x faster")
        res[f"read_{tables}"] = n / t_r
    return res


_PUB = textwrap.dedent('''
    import struct, sys, time
    import rclpy
    from rclpy._rclpy_pybind11 import RCLError
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from skewwind_ros.bench.bag import _twin_messages
    from skewwind_ros.bag.schemas import message_class
    from skewwind_ros.contract import CLOCK_TOPIC
    from skewwind_ros.nodes.dds_profile import apply_loopback_profile
    speedup, wall = float(sys.argv[1]), float(sys.argv[2])
    apply_loopback_profile()  # as every node of the project: loopback, writers that wait (dds_profile.py)
    rclpy.init()
    node = Node("bench_twin_pub")
    q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
    items = _twin_messages(1.0, True)  # one real-time second: the templates
    pubs, tmpl = {}, []
    for topic, typ, m, t in items:
        if topic not in pubs:
            pubs[topic] = node.create_publisher(message_class(typ), topic, q)
        tmpl.append((pubs[topic], bytearray(serialize_message(m)), t, topic == CLOCK_TOPIC))
    t0 = time.time()
    while any(p.get_subscription_count() == 0 for p in pubs.values()):
        rclpy.spin_once(node, timeout_sec=0.01)
        if time.time() - t0 > 20: sys.exit(3)
    print("matched", flush=True)
    sent, refused, start, sec = 0, 0, time.perf_counter(), 0
    while time.perf_counter() - start < wall:
        base = sec * 1_000_000_000
        for pub, buf, t, clock in tmpl:
            due = start + (base + t) / 1e9 / speedup
            while time.perf_counter() < due:
                time.sleep(max(0.0, min(due - time.perf_counter(), 0.002)))
            ts = base + t + 1  # +1 ns: no stamp is 0 (the recorder counts distinct stamps per topic)
            struct.pack_into("<iI", buf, 4, ts // 1_000_000_000, ts % 1_000_000_000)  # header/clock stamp
            while True:  # a refused sample (writer history full for max_blocking_time) is sent again
                try:
                    pub.publish(bytes(buf))
                    break
                except RCLError:
                    refused += 1
            sent += 1
        sec += 1
    el = time.perf_counter() - start
    print(f"sent {sent} in {el:.2f} s ({sent / el:.0f} msg/s, {sec} s of sim time); refused {refused}",
          flush=True)
    # a reliable writer's unacknowledged samples die with it: leave only when the recorder has them all
    acked = all(p.wait_for_all_acked(Duration(seconds=60)) for p in pubs.values())
    print(f"acked {acked} after {time.perf_counter() - start - el:.2f} s", flush=True)
''')


def _env() -> dict[str, str]:
    # a domain no other run on this machine holds (leased for the rest of this process), loopback discovery
    env = process_domain_lease().env()
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _recorder(env, out: Path, regex: str, compression: str = "lz4", log=subprocess.PIPE,
              chunk_thread: bool = False) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "skewwind_ros.nodes.recorder", "--ros-args", "-p",
                             f"output:={out}", "-p", f"regex:={regex}", "-p", "discovery_period_s:=0.05",
                             "-p", f"compression:={compression}", "-p",
                             f"chunk_thread:={str(chunk_thread).lower()}"], env=env, stdout=log,
                            stderr=subprocess.STDOUT, text=True)


def _flushed(log: Path) -> int:
    """The recorder's newest ``[recorder] flushed N`` (messages on disk), 0 before the first."""
    found = re.findall(r"\[recorder\] flushed (\d+)", log.read_text(errors="replace"))
    return int(found[-1]) if found else 0


def _wait_recorder_quiet(log: Path, quiet_s: float = 2.0, bound_s: float = 120.0) -> None:
    """Wait until the recorder's flushed count has not grown for ``quiet_s`` (it flushes every chunk and at
    least every second while messages arrive), at most ``bound_s``: the twin's writers must stay alive until
    the recorder has taken their samples (a reliable writer's unacknowledged samples die with it)."""
    t_end, last, since = time.monotonic() + bound_s, -1, time.monotonic()
    while time.monotonic() < t_end:
        n = _flushed(log)
        if n != last:
            last, since = n, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.1)


def _stop(p: subprocess.Popen) -> str:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        return p.communicate(timeout=60)[0]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def bench_record_synthetic(tmp: Path, wall_s: float, speed: float) -> dict[str, float]:
    """A publisher process emitting the twin's topics at ``speed`` times their real-time rates into the
    recorder; loss per topic counted against the publisher's own count (distinct stamps)."""
    env = _env()
    script = tmp / "bench_pub.py"
    script.write_text(_PUB)
    out = tmp / f"rec{speed:g}x"
    rec = _recorder(env, out, f"^{NAMESPACE}|^{CLOCK_TOPIC}$")
    try:
        time.sleep(1.0)
        pub = subprocess.run([sys.executable, str(script), str(speed), str(wall_s)], env=env,
                             capture_output=True, text=True, timeout=wall_s + 120)
        line = [ln for ln in pub.stdout.splitlines() if ln.startswith("sent")]
        if not line:
            raise RuntimeError(f"publisher failed: {pub.stdout}{pub.stderr}")
        sent = int(line[0].split()[1])
        sim_s = int(re.search(r"(\d+) s of sim", line[0]).group(1))
        refused = int(re.search(r"refused (\d+)", line[0]).group(1))
    finally:
        _stop(rec)
    r = BagReader(out)
    got = r.report.recovered
    distinct: dict[str, set] = {}
    for m in r.messages():
        distinct.setdefault(m.topic, set()).add(bytes(m.data[4:12]))  # header (or clock) stamp
    stamps_ok = all(len(v) == r.topics[t].count for t, v in distinct.items())
    per_topic_expected = {}
    for topic, _typ, _m, _t in _twin_messages(1.0, True):
        per_topic_expected[topic] = per_topic_expected.get(topic, 0) + sim_s
    lost = {t: per_topic_expected[t] - len(distinct.get(t, ())) for t in per_topic_expected}
    lost = {t: v for t, v in lost.items() if v}
    size = sum(f.stat().st_size for f in out.glob("*.mcap"))
    el = float(re.search(r"in ([\d.]+) s", line[0]).group(1))
    print(f"record, publisher asked for {speed:g}x real time: {sim_s} s of twin output in {el:.1f} s wall "
          f"({sim_s / el:.0f}x reached); publisher sent {sent} messages ({sent / el:.0f} msg/s, "
          f"{size / el / 1e6:.1f} MB/s written, {refused} publishes refused and resent); recorder got {got}")
    print(f"  lost per topic: {lost or 'none (zero loss)'}; no duplicate stamps: {stamps_ok}; loss account: "
          f"{r.report.loss.text()}")
    return {"sent": sent, "got": got, "msgs_per_s": sent / el, "lost": sum(lost.values()),
            "refused": refused, "rtf": sim_s / el}


#: the twin's lockstep tables (every step, in blocks; the girder-nodes table is off in ``bench twin``)
_LOCKSTEP_TABLES = (WIND_TOPIC, BATCH_TOPIC, FORCE_TOPIC, MOTION_TOPIC, SENSORS_TOPIC)
#: the per-sample sensor topics (one sample per message)
_PER_SAMPLE = re.compile(f"^{NAMESPACE}(anemometer/(?!batch$)|predicted/(accelerometer|gnss)/)")


def _lockstep_once(tmp: Path, env: dict, cfg_path: Path, sim_s: float, block: int, decimation: int,
                   record: bool, k: int, compression: str = "zstd", chunk_thread: bool = False) -> dict:
    """One lockstep run of the twin's four node processes (``bench twin``'s pipeline, per-sample topics at
    every ``decimation``-th sample), with or without a ``recorder`` of every twin topic beside it.

    The run starts only once the recorder subscribes to every topic the twin publishes (the bench node's
    lockstep readiness waits for it), so nothing is published before the recorder can take it. Returns the
    real-time factor and, with the recorder, the per-topic loss against what the twin published: every
    table topic's rows add up to the run's steps, every per-sample topic has ``steps / decimation``
    distinct stamps."""
    n_total = int(round(sim_s * FS))
    spec = bt._pipeline_spec(cfg_path, "lockstep", sim_s, "linear", block, True, tmp, False, False)
    for nd in spec["nodes"]:
        if nd["name"] in ("anemometer", "structure"):
            nd["args"] += ["-p", f"per_sample_decimation:={decimation}"]
    out = tmp / f"lockstep_rec_{k}"
    rec_log = tmp / f"recorder_{k}.log"
    rec = None
    if record:
        with open(rec_log, "w") as fh:
            rec = _recorder(env, out, f"^{NAMESPACE}|^{CLOCK_TOPIC}$", compression=compression, log=fh,
                            chunk_thread=chunk_thread)
    sup = Supervisor(config_from_dict(spec, bt.ROOT), env=env, echo=None)
    arrivals: list[tuple[float, int]] = []
    n_topics = len(_LOCKSTEP_TABLES) + N_ANEM + N_ACC + N_GNSS
    try:
        with bt.bench_node(env) as (node, ex):
            sub = node.create_subscription(PointCloud2, SENSORS_TOPIC,
                                           lambda m: arrivals.append((time.time(), m.height)), qos.LOCKSTEP)

            def recorder_has_everything() -> bool:
                if sub.get_publisher_count() < 1:
                    return False
                if rec is None:
                    return True
                mine = [t for t, _ in node.get_topic_names_and_types() if t.startswith(NAMESPACE)
                        and node.count_publishers(t) > 0]
                subscribed = [t for t in mine if any(i.node_name.startswith("recorder")
                                                      for i in node.get_subscriptions_info_by_topic(t))]
                return len(subscribed) == len(mine) >= n_topics

            Readiness(node, recorder_has_everything)
            sup.start()
            try:
                deadline = time.monotonic() + 600.0
                while time.monotonic() < deadline and sum(a[1] for a in arrivals) < n_total:
                    ex.spin_once(timeout_sec=0.01)
                    sup.poll()
                if rec is not None:  # the twin is done; its writers stay until the recorder has it all
                    _wait_recorder_quiet(rec_log)
            finally:
                sup.stop()
    finally:
        if rec is not None:
            _stop(rec)
    rows = sum(a[1] for a in arrivals)
    if rows < n_total or len(arrivals) < 2:
        raise RuntimeError(f"lockstep: only {rows}/{n_total} steps arrived")
    res = {"rtf": (rows - arrivals[0][1]) / FS / (arrivals[-1][0] - arrivals[0][0])}
    if rec is not None:
        res.update(_recorded_loss(out, n_total, block, decimation))
    return res


def _recorded_loss(out: Path, n_total: int, block: int, decimation: int) -> dict:
    """What the recorder's bag ``out`` holds against what the twin published in ``n_total`` steps: the lost
    rows/stamps per topic, the recording's own pace (``rtf_bag``) and the bag's own loss account."""
    res: dict = {}
    r = BagReader(out)
    stamps: dict[str, set] = {}
    rows_of: dict[str, int] = {}
    first_sensors, last_data = None, 0  # receive (log) times in the bag [ns]
    for m in r.messages():
        if m.topic == SENSORS_TOPIC:
            first_sensors = m.log_time if first_sensors is None else min(first_sensors, m.log_time)
        if m.topic in _LOCKSTEP_TABLES or _PER_SAMPLE.match(m.topic):
            last_data = max(last_data, m.log_time)
        if m.topic in _LOCKSTEP_TABLES:  # rows of a block (the motion table: the block's last step only)
            rows_of[m.topic] = rows_of.get(m.topic, 0) + deserialize_message(m.data, PointCloud2).height
        elif _PER_SAMPLE.match(m.topic):
            stamps.setdefault(m.topic, set()).add(bytes(m.data[4:12]))  # header stamp
    n_per = -(-n_total // decimation)  # steps k with k % decimation == 0
    want = {t: n_total for t in _LOCKSTEP_TABLES}
    want[MOTION_TOPIC] = n_total // block
    got = dict(rows_of)
    for t in stamps:
        want[t], got[t] = n_per, len(stamps[t])
    lost = {t: want[t] - got.get(t, 0) for t in want if want[t] != got.get(t, 0)}
    # the recording's own pace: from its first prediction table to the last twin sample it took, as the
    # lockstep's factor counts from the first prediction table (both exclude that first block)
    if first_sensors is not None and last_data > first_sensors:
        res["rtf_bag"] = (n_total - block) / FS / ((last_data - first_sensors) * 1e-9)
    res.update({"lost": lost, "per_sample_topics": len(stamps), "samples": sum(want.values()),
                "messages": r.report.recovered, "loss_text": r.report.loss.text(), "intact": r.report.intact})
    return res


def bench_lockstep_record(tmp: Path, sim_s: float, runs: int, block: int = 100, decimation: int = 5,
                          compression: str = "zstd", chunk_thread: bool = False) -> dict[str, float]:
    """The twin's lockstep (four node processes, ``bench twin``'s linear pipeline with per-sample topics)
    without and with a ``recorder`` of every twin topic beside it, interleaved ``runs`` times; medians of
    the real-time factors, their ratio, and the loss of every recorded run."""

    env = _env()
    env["OPENBLAS_NUM_THREADS"] = "1"
    cfg = bt._cfg_file(tmp, spinup_s=0.0, duration_s=sim_s)
    bare, rec, losses = [], [], []
    for k in range(runs):
        bare.append(_lockstep_once(tmp, env, cfg, sim_s, block, decimation, False, k)["rtf"])
        r = _lockstep_once(tmp, env, cfg, sim_s, block, decimation, True, k, compression, chunk_thread)
        rec.append(min(r["rtf"], r.get("rtf_bag", 0.0)))  # the twin's pace or the recording's, the slower
        losses.append(r)
        print(f"  run {k + 1}: lockstep alone {bare[-1]:.0f}x; with recorder: lockstep {r['rtf']:.0f}x, "
              f"recording {r.get('rtf_bag', 0.0):.0f}x; recorded "
              f"{r['messages']} messages; against the twin's {r['samples']} samples on "
              f"{len(_LOCKSTEP_TABLES)} tables + {r['per_sample_topics']} per-sample topics lost "
              f"{sum(r['lost'].values())} {r['lost'] or ''}; bag: {r['loss_text']}", flush=True)
    mb, mr = float(np.median(bare)), float(np.median(rec))
    lost = sum(sum(r["lost"].values()) for r in losses)
    print(f"lockstep linear, block {block}, per-sample topics every {decimation} sample(s), {sim_s:g} s "
          f"simulated, recorder compression {compression}, chunk thread {'on' if chunk_thread else 'off'}"
          f", median of {runs}: alone {mb:.0f}x, with recorder {mr:.0f}x real time (ratio "
          f"{mr / mb:.2f}); lost {lost} of {sum(r['samples'] for r in losses)} samples; every bag intact: "
          f"{all(r['intact'] for r in losses)}")
    return {"rtf_bare": mb, "rtf_rec": mr, "lost": lost, "intact": all(r["intact"] for r in losses)}


def bench_replay_fast(tmp: Path, seconds: float) -> dict[str, float]:
    src = tmp / "replay_src"
    items = _twin_messages(seconds, False)
    with BagWriter(src, chunk_interval_s=None) as w:
        for topic, typ, m, t in items:
            w.add_topic(topic, typ)
            w.write(topic, serialize_message(m), t)
    env = _env()
    out = tmp / "replay_rec"
    rec = _recorder(env, out, f"^{NAMESPACE}")
    try:
        time.sleep(1.0)
        res = subprocess.run([sys.executable, "-m", "skewwind_ros.nodes.replay", "--ros-args", "-p",
                              f"bag:={src}", "-p", "mode:=fast", "-p", "wait_for_subscribers_s:=20.0",
                              "-p", "publish_clock:=false"], env=env, capture_output=True, text=True,
                             timeout=300)
        time.sleep(1.0)
    finally:
        _stop(rec)
    m = re.search(r"published (\d+) messages in ([\d.]+) s \((\d+) msg/s\)", res.stdout)
    if not m:
        raise RuntimeError(f"replay failed: {res.stdout}{res.stderr}")
    n, el, rate = int(m.group(1)), float(m.group(2)), int(m.group(3))
    got = BagReader(out).report.recovered
    n_src = sum(1 for t, *_ in items if t != CLOCK_TOPIC)
    print(f"replay fast ({seconds:g} s of per-sample twin topics, {n} messages): {rate} msg/s published "
          f"({el:.2f} s); recorder received {got} of {n_src}"
          + (" (zero loss)" if got == n_src else f" (LOST {n_src - got})"))
    return {"replay_msgs_per_s": rate, "replay_got": got, "replay_sent": n_src}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench bag", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    ap.add_argument("--skip-ros", action="store_true", help="only the in-process write/read benchmarks")
    ap.add_argument("--lockstep-only", action="store_true",
                    help="only the lockstep twin without / with a recorder (the issue-16 row)")
    ap.add_argument("--lockstep-s", type=float, default=600.0, help="simulated seconds per lockstep run")
    ap.add_argument("--runs", type=int, default=3, help="lockstep runs (without and with the recorder)")
    ap.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                    help="the lockstep recorder's chunk compression (default zstd, the recorder's default)")
    ap.add_argument("--chunk-thread", choices=("on", "off"), default="off",
                    help="the lockstep recorder's chunk_thread (default off, the recorder's default)")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="skewwind_bench_bag_"))
    try:
        seconds = 60.0 if args.quick else 600.0
        print(f"machine: {os.cpu_count()} cores, shared, load {os.getloadavg()[0]:.1f}; "
              f"{time.strftime('%Y-%m-%d %H:%M:%S')}")
        if not args.lockstep_only:
            r = bench_write_read(tmp, seconds, 10.0 if args.quick else 60.0)
            ok = r["write_False"] >= 20_000
            print(f"target: in-process writing >= 20,000 msg/s: {r['write_False']:.0f} msg/s -> "
                  f"{'met' if ok else 'NOT met'}")
        if not args.skip_ros and not args.lockstep_only:
            rp = bench_replay_fast(tmp, 60.0 if args.quick else 300.0)
            print(f"target: replay >= 10,000 msg/s: {rp['replay_msgs_per_s']:.0f} -> "
                  f"{'met' if rp['replay_msgs_per_s'] >= 10_000 else 'NOT met'}")
            for speed in (50.0, 100.0):
                rr = bench_record_synthetic(tmp, 5.0 if args.quick else 20.0, speed)
                met = rr["lost"] == 0 and rr["got"] == rr["sent"]
                print(f"target: recorder takes everything a publisher sends at {speed:g}x with zero loss: "
                      f"{'met' if met else 'NOT met'} (the publisher reached {rr['rtf']:.0f}x)")
        if not args.skip_ros or args.lockstep_only:
            rl = bench_lockstep_record(tmp, 120.0 if args.quick else args.lockstep_s, args.runs,
                                       compression=args.compression, chunk_thread=args.chunk_thread == "on")
            met = rl["lost"] == 0 and rl["intact"] and rl["rtf_rec"] >= 100.0
            print(f"target: the lockstep twin with a recorder beside it >= 100x real time, 0 lost: "
                  f"{'met' if met else 'NOT met'} ({rl['rtf_rec']:.0f}x, {rl['lost']} lost)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
