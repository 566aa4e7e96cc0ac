"""Modal tracker benchmark: the default window and hop on the default bridge's channels, as a replay feeds it
(target: keeps up with >= 50x real time).

The default bridge (config/bridges/bjornafjorden_curved_5km.yaml) has 10 triaxial accelerometers (30
channels) at the twin's 20 Hz, a first period of about 100 s: the tracker's rule gives 30 min windows every
5 min (:meth:`~skewwind_ros.identification.tracker.TrackerConfig.window_rule`). The record here is 30
channels of 8 modes in the bridge's band (0.01 .. 0.5 Hz; modal white-noise forcing, 5 % sensor noise), of
one window plus ``--hops`` hops; the band and decimation are the node's defaults there (half the first
model frequency .. 1.2 x the 100th: 0.0051 .. 1.07 Hz, decimation 7 to 2.86 Hz); pushed in pieces of 5 s of
stream (what the node hands over every 0.1 s
of wall time at 50x). Timed: every push and every window's analysis (decimation, SSI-cov with the 5-segment
uncertainty, pairing, tracking), i.e. the node's whole work but the message deserialisation. Reported: the
stream time over the wall time (the real-time factor the tracker sustains) and the median time per window.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from skewwind_ros import msgs
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.bench.identification import modal_record
from skewwind_ros.contract import SENSORS_TOPIC, TABLES, sensor_topic
from skewwind_ros.dashboard.cdr import VECTOR_OFFSET
from skewwind_ros.identification.tracker import ModalTracker, TrackerConfig
from skewwind_ros.msgs import Imu, PointCloud2, qos
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.modal_tracker import ModalTrackerNode
from skewwind_ros.nodes.rosenv import apply_ros_environment, process_domain_lease
from skewwind_ros.nodes.runtime import spin
from skewwind_ros.twin import build_layout, load_twin_config

F_HZ = np.array([0.011, 0.02, 0.035, 0.06, 0.1, 0.16, 0.25, 0.4])


def record(n_ch: int, seconds: float, fs: float, seed: int = 0) -> np.ndarray:
    """(n, n_ch) accelerations of the modes :data:`F_HZ` (zeta 1 %) + 5 % sensor noise."""
    return modal_record(F_HZ, 0.01, n_ch, seconds, fs, seed)


# ------------------------------------------------------------------------------- the node under a replay
T0_S = 1_700_000_000  # the bag's first stamp [s] (2023: never ahead of any clock)


def imu_bytes(t_ns: np.ndarray, acc: np.ndarray, frame_id: str) -> list[bytes]:
    """Serialized ``sensor_msgs/Imu`` (little-endian CDR) of samples ``acc`` (n, 3) [m/s^2] stamped ``t_ns``:
    one message serialized by rclpy, its stamp and acceleration patched per sample (numpy)."""
    tmpl = np.frombuffer(serialize_message(msgs.imu_from_accel([0.0, 0.0, 0.0], 0, frame_id)), np.uint8)
    A = np.tile(tmpl, (len(t_ns), 1))
    A[:, 4:8] = (t_ns // 1_000_000_000).astype("<i4").view(np.uint8).reshape(-1, 4)
    A[:, 8:12] = (t_ns % 1_000_000_000).astype("<u4").view(np.uint8).reshape(-1, 4)
    p = 4 + ((12 + len(frame_id) + 1 + 7) & ~7) + VECTOR_OFFSET["sensor_msgs/msg/Imu"]
    A[:, p:p + 24] = np.ascontiguousarray(acc, "<f8").view(np.uint8).reshape(-1, 24)
    return [r.tobytes() for r in A]


def write_bags(folder: Path, layout, y: np.ndarray, fs: float) -> tuple[Path, Path]:
    """Two bags of the same stream ``y`` ((n, 3 per accelerometer), Gs = sensor axes here): ``imu``, one Imu
    topic per accelerometer, as ``skewwind import`` writes them (reliable); ``table``, the structure node's
    predicted sensor table, one message per step (as in live mode; lockstep blocks carry 20 steps)."""
    acc = [k for k, s in enumerate(layout.sensors) if s.kind == "accelerometer"]
    t_ns = T0_S * 1_000_000_000 + np.rint(np.arange(len(y)) * 1e9 / fs).astype(np.int64)
    with BagWriter(folder / "imu", compression="lz4", chunk_interval_s=None, chunk_size=4 << 20) as w:
        for j, k in enumerate(acc):
            s = layout.sensors[k].id
            topic = sensor_topic("accelerometer", s)
            w.add_topic(topic, "sensor_msgs/msg/Imu", qos=[qos.RELIABLE])
            w.write_many(topic, imu_bytes(t_ns, y[:, 3 * j:3 * j + 3], s), t_ns)
    tab = np.zeros((len(y), len(layout.sensors), 6))
    tab[:, acc, :3] = y.reshape(len(y), len(acc), 3)
    with BagWriter(folder / "table", compression="lz4", chunk_interval_s=None, chunk_size=4 << 20) as w:
        w.add_topic(SENSORS_TOPIC, "sensor_msgs/msg/PointCloud2", qos=[qos.RELIABLE])
        f = TABLES[SENSORS_TOPIC].fields
        w.write_many(SENSORS_TOPIC, [serialize_message(msgs.table_to_cloud(tab[k:k + 1], f, int(t), "bridge"))
                                     for k, t in enumerate(t_ns)], t_ns)
    return folder / "imu", folder / "table"


class _Sink:
    """The cheapest subscriber of a bag's topics: serialized messages appended to a list by the executor (no
    Python code per message); the baseline. ``per_message``: accelerometer samples a message carries."""

    def __init__(self, msg_type, topics: list[str], per_message: int):
        self.node = Node("bench_tracker_sink")
        self.per = per_message
        self.got: list[list] = [[] for _ in topics]
        self.subs = [self.node.create_subscription(msg_type, t, g.append, qos.LOCKSTEP, raw=True)
                     for t, g in zip(topics, self.got)]

    def samples(self) -> int:
        return self.per * sum(map(len, self.got))

    def done(self) -> bool:
        return True


class _NodeUnderTest:
    """The modal_tracker node in this process (lockstep QoS: reliable, keep-all), the default twin config."""

    def __init__(self, source: str):
        over = [Parameter("mode", Parameter.Type.STRING, "lockstep"),
                Parameter("input", Parameter.Type.STRING, source),
                Parameter("niceness", Parameter.Type.INTEGER, 0)]
        self.node = ModalTrackerNode(None, parameter_overrides=over)

    def samples(self) -> int:
        return self.node.samples_in()

    def done(self) -> bool:  # every closed window analysed and published (but those waiting for wind)
        tr = self.node.tracker
        return self.node.windows_published + self.node.windows_skipped == \
            tr.windows_closed - tr.empty_windows - tr.windows_waiting


def _replay(bag: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "replay", str(bag), "--mode",
                             "fast", "--wait-subscribers", "120"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def measure(sub, bag: Path, n_msgs: int, span_s: float, timeout_s: float = 900.0) -> dict[str, float]:
    """Replay ``bag`` (fast mode: as fast as the reliable, keep-all subscriber takes it) into ``sub``: the
    stream time over the wall time from the first message in to the last one in (and, for the node, its
    last window published)."""
    mark: dict[str, float] = {}
    deadline = time.monotonic() + timeout_s

    last = [0.0]

    def until() -> bool:  # called after every executor event: looks at the counts every 2 ms only
        now = time.perf_counter()
        if now - last[0] < 0.002:
            return False
        last[0] = now
        n = sub.samples()
        if n and "first" not in mark:
            mark["first"] = now
        if n >= n_msgs and "in" not in mark:
            mark["in"] = now
        if "in" in mark and sub.done():
            mark["done"] = now
            return True
        return time.monotonic() > deadline

    rp = _replay(bag)
    try:
        spin([sub.node], None, until=until, timeout_sec=0.01)
        out = rp.communicate(timeout=120)[0]
    finally:
        if rp.poll() is None:
            rp.kill()
            rp.wait()
        getattr(sub.node, "close", lambda: None)()
        sub.node.destroy_node()
    if "done" not in mark:
        raise RuntimeError(f"{sub.samples()} of {n_msgs} messages arrived:\n{out[-2000:]}")
    end = mark["done"]
    r = {"rtf": span_s / (end - mark["first"]), "wall_s": end - mark["first"],
         "ingest_s": mark["in"] - mark["first"], "samples": sub.samples()}
    print(f"  [{type(sub).__name__} {bag.name}: {r['samples']} samples, {r['wall_s']:.2f} s, "
          f"{r['rtf']:.0f}x]", flush=True)
    return r


def node_benchmark(runs: int, imu_s: float, table_s: float) -> int:
    """The modal_tracker node (default window, hop and band on the default bridge's accelerometers) under a
    fast replay of the per-sensor Imu topics (``imu_s`` of stream) and of the batched predicted sensor table
    (``table_s``), each against the bare replay into the cheapest subscriber, ``runs`` times (interleaved)."""
    cfg = load_twin_config()
    layout = build_layout(cfg)
    sensors = [s.id for s in layout.sensors if s.kind == "accelerometer"]
    fs = 1.0 / cfg.dt
    y = record(3 * len(sensors), max(imu_s, table_s), fs, seed=1)
    y *= 0.05 / y.std()  # 0.05 m/s^2 RMS: a storm's response, within the node's plausibility gate
    n_imu, n_tab = int(imu_s * fs), int(table_s * fs)
    apply_ros_environment(process_domain_lease().env())
    apply_loopback_profile()
    rclpy.init()
    res: dict[str, list[dict[str, float]]] = {"imu bare": [], "imu node": [], "table bare": [],
                                              "table node": []}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / "a").mkdir()
            (Path(tmp) / "b").mkdir()
            bag_imu, _ = write_bags(Path(tmp) / "a", layout, y[:n_imu], fs)
            _, bag_tab = write_bags(Path(tmp) / "b", layout, y[:n_tab], fs)
            topics = [sensor_topic("accelerometer", s) for s in sensors]
            for _ in range(runs):
                span = (n_imu - 1) / fs
                res["imu bare"].append(measure(_Sink(Imu, topics, 1), bag_imu, n_imu * len(sensors), span))
                nut = _NodeUnderTest("measured")
                res["imu node"].append(measure(nut, bag_imu, n_imu * len(sensors), span))
                span = (n_tab - 1) / fs
                res["table bare"].append(measure(_Sink(PointCloud2, [SENSORS_TOPIC], len(sensors)), bag_tab,
                                                 n_tab * len(sensors), span))
                nut = _NodeUnderTest("predicted")
                q, win, hop = nut.node.tracker.q, nut.node.tcfg.window_s, nut.node.tcfg.hop_s
                r = measure(nut, bag_tab, n_tab * len(sensors), span)
                r["windows"] = nut.node.windows_published
                r["skipped"] = nut.node.windows_skipped
                res["table node"].append(r)
    finally:
        rclpy.shutdown()
    med = {k: float(np.median([r["rtf"] for r in v])) for k, v in res.items()}
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(f"modal_tracker node (windows {win:g} s every {hop:g} s, decimation {q}, {len(sensors)} "
          f"accelerometers at {fs:g} Hz) under `skewwind replay --mode fast` (reliable keep-all: the replay "
          f"goes as fast as the slowest subscriber takes it); real-time factor = stream time / wall time "
          f"from the first message to the last one in (node: and its last window published), median of "
          f"{runs}:")
    for k, what in (("imu bare", f"Imu topics ({n_imu * len(sensors)} messages, {imu_s:g} s): bare replay "
                     "into a serialized-message sink"),
                    ("imu node", "Imu topics: modal_tracker input measured"),
                    ("table bare", f"predicted sensor table ({n_tab} messages, {table_s:g} s): bare replay "
                     "into a serialized-message sink"),
                    ("table node", "predicted sensor table: modal_tracker input predicted (ingestion + every "
                     "window's OMA)")):
        runs_txt = ", ".join(f"{r['rtf']:.0f}" for r in res[k])
        extra = (f"; {res[k][0]['windows']} windows analysed, {res[k][0]['skipped']} skipped"
                 if "windows" in res[k][0] else "")
        print(f"  {what}: {med[k]:.0f}x real time (runs {runs_txt}){extra}; every sample in")
    imu = "met" if med["imu node"] >= 50 else ("not met: the bare replay is slower" if med["imu bare"] < 50
                                               else "NOT met")
    print(f"  node / bare replay: Imu {med['imu node'] / med['imu bare']:.2f}, table "
          f"{med['table node'] / med['table bare']:.2f}; target >= 50x: Imu {imu}, table "
          f"{'met' if med['table node'] >= 50 else 'NOT met'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench tracker", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two hops only")
    ap.add_argument("--hops", type=int, default=6, help="hops after the first window")
    ap.add_argument("--channels", type=int, default=30)
    ap.add_argument("--fs", type=float, default=20.0, help="sample rate [Hz]")
    ap.add_argument("--node-runs", type=int, default=3, help="replays per subscriber in the node benchmark")
    ap.add_argument("--node-stream-s", type=float, default=0.0,
                    help="stream of the node benchmark's table replay [s] (default: window + 2 hops + 20 s)")
    ap.add_argument("--node-imu-s", type=float, default=300.0,
                    help="stream of the node benchmark's Imu replay [s] (10 messages per step)")
    ap.add_argument("--no-node", action="store_true", help="only the tracker (no ROS)")
    args = ap.parse_args(argv)
    try:  # one BLAS thread, as every node process has (nodes/runtime.py): threads only contend on 2 cores
        # lazy: optional dependency (ImportError below)
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    hops = 2 if args.quick else args.hops
    window, hop = TrackerConfig.window_rule(100.0)
    cfg = TrackerConfig(window_s=window, hop_s=hop, f_min_hz=0.00515, f_max_hz=1.069)  # the node's defaults
    T = window + hops * hop + 5.0
    fs = args.fs
    y = record(args.channels, T, fs)
    t = np.arange(len(y)) / fs
    tr = ModalTracker([f"A{k // 3}/{'xyz'[k % 3]}" for k in range(args.channels)], fs, cfg)
    piece = int(5 * fs)
    per_window = []
    wall = time.perf_counter()
    for k in range(0, len(t), piece):
        for w in tr.push(t[k:k + piece], y[k:k + piece]):
            t0 = time.perf_counter()
            r = tr.analyse(w)
            per_window.append((time.perf_counter() - t0, len(r.modes)))
    wall = time.perf_counter() - wall
    # after the first window a replay must keep up with one hop of stream per window
    rt = T / wall
    med = float(np.median([p[0] for p in per_window])) if per_window else float("nan")
    print(f"tracker {args.channels} channels at {fs:g} Hz, windows {window:g} s every {hop:g} s "
          f"(decimation {tr.q}, {fs / tr.q:g} Hz): {len(per_window)} windows in {wall:.2f} s for {T:.0f} s "
          f"of stream: {rt:.0f}x real time; per window {med:.3f} s (median), i.e. {hop / med:.0f}x real time "
          f"in steady state (target >= 50x); modes per window "
          f"{[p[1] for p in per_window]} (truth {len(F_HZ)} in the band)")
    if args.no_node:
        return 0
    if args.quick:
        return node_benchmark(1, 60.0, 60.0)
    return node_benchmark(args.node_runs, args.node_imu_s, args.node_stream_s or window + 2 * hop + 20.0)


if __name__ == "__main__":
    raise SystemExit(main())
