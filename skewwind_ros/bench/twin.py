"""Twin benchmark: real-time factor in lockstep (nodes as separate processes), composed ROS (the nodes in one
process) and in-process (the ROS-free Twin), and
the live sample -> response latency (p50/p99), on the default bridge at 20 Hz.

Baseline measured in the same run: the node pipeline with one sample per message (``block_size 1``, the
straightforward per-step design) against the batched pipeline (``block_size 20``/``100``). The machine is
shared: absolute timings are noisy; quote ratios and medians.

Live latency is printed with the machine's own floor measured in the same run (``_stalls``): the wake-up
lateness of a plain 20 Hz sleep loop, one inter-process hop through an OS pipe, one bare rclpy hop at
20 Hz, and, during each live
run, the CPU stalls seen by a real-time monitor on every CPU (``touched_pct``: samples whose interval a stall
overlapped; ``p99_untouched_ms``: the p99 of the others).

Issue 16's rows (``--issue`` alone, or after the rows above), each against the peer the issue names,
measured in the same run and interleaved, median of ``--repeat`` runs, with the aim and met / NOT met:
linear lockstep with per-sample topics off (>= 500x; the figure with them on beside it); the non-linear
per-step feedback against a two-process ping-pong of the same message sizes (>= 85 % of its steps/s) and
the composed ROS mode (>= 100x); the live sample -> prediction p99 against a three-process relay of the
same messages with no work (<= 1.5x, over >= 10,000 samples per run: ``--live-s 520``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
from pathlib import Path  # noqa: E402
import subprocess
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import rclpy
from rclpy.node import Node
import yaml  # noqa: E402

from skewwind_ros import msgs
from skewwind_ros.bench._node import bench_node  # also bench bag's and bench estimation's (from here)
from skewwind_ros.bench._stalls import StallMonitor, latency_stats, pipe_hop_floor, timer_floor
from skewwind_ros.configkit import load_yaml  # noqa: E402
from skewwind_ros.contract import SENSORS_TOPIC, WIND_TOPIC  # noqa: E402
from skewwind_ros.msgs import PointCloud2, qos
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.rosenv import apply_ros_environment, process_domain_lease
from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict, feedback_pair_cpus
from skewwind_ros.twin import Twin, build_layout, load_twin_config
from skewwind_ros.twin.config import default_config_path  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _cfg_file(folder: Path, **twin) -> Path:
    base = load_yaml(default_config_path(), what="twin config")  # the configkit's finder and loader
    base["twin"].update(twin)
    p = folder / f"twin_bench_{len(list(folder.glob('twin_bench_*.yaml')))}.yaml"
    p.write_text(yaml.safe_dump(base))
    return p


def in_process(cfg_path: Path, sim_s: float) -> dict:
    """In-process Twin: RTF after construction, and per-step compute time (live-latency analogue)."""
    cfg = load_twin_config(cfg_path)
    t = time.perf_counter()
    tw = Twin(cfg)
    t_init = time.perf_counter() - t
    n = int(round(sim_s / cfg.dt))
    t = time.perf_counter()
    tw.run(n)
    wall = time.perf_counter() - t
    # latency analogue: one sample through wind -> loads -> structure (block of 1)
    lat = []
    tw1 = Twin(cfg.replace(block_size=1), with_flutter=False)
    for _ in range(200):
        t = time.perf_counter()
        tw1.advance(1)
        lat.append(time.perf_counter() - t)
    return {"rtf": sim_s / wall, "wall_s": wall, "init_s": t_init, "lat_p50_ms": 1e3 * np.median(lat),
            "lat_p99_ms": 1e3 * np.percentile(lat, 99)}


_HOP_CHILD = """
import sys, time, numpy as np, rclpy
from skewwind_ros import msgs
from skewwind_ros.msgs import PointCloud2
from skewwind_ros.msgs import qos
from skewwind_ros.nodes.runtime import spin, StopFlag
rclpy.init(); node = rclpy.create_node("bench_hop_sink"); rec = []
on = lambda m: rec.append((msgs.ns_from_stamp(m.header.stamp) * 1e-9, time.time()))
node.create_subscription(PointCloud2, "/skewwind_bench/hop", on, qos.RELIABLE)
end = time.time() + float(sys.argv[2])
spin([node], StopFlag(), until=lambda: time.time() > end)
np.save(sys.argv[1], np.array(rec).reshape(-1, 2)); node.destroy_node(); rclpy.shutdown()
"""


def ros_hop_floor(env: dict, duration_s: float, tmp: Path) -> dict:
    """Latency of one bare rclpy hop (a 200-row element table, reliable, 20 Hz, no work) to a subscriber in
    another process: the per-hop floor of the node pipeline on this machine."""
    out = tmp / "hop.npy"
    child = subprocess.Popen([sys.executable, "-c", _HOP_CHILD, str(out), str(duration_s + 6.0)], env=env)
    restore_env = apply_ros_environment(env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("bench_hop_source", context=ctx)
        pub = node.create_publisher(PointCloud2, "/skewwind_bench/hop", qos.RELIABLE)
        t_wait = time.monotonic() + 20.0
        while pub.get_subscription_count() < 1 and time.monotonic() < t_wait:
            time.sleep(0.05)
        time.sleep(0.5)
        fields = msgs.TABLES[WIND_TOPIC].fields
        tab = np.zeros((1, 200, 6))
        with StallMonitor() as mon:
            due = time.monotonic()
            for _ in range(int(duration_s * 20)):
                due += 0.05
                time.sleep(max(0.0, due - time.monotonic()))
                pub.publish(msgs.table_to_cloud(tab, fields, time.time_ns(), "bridge"))
            time.sleep(0.3)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
        restore_env()
        try:
            child.wait(timeout=30)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()
    a = np.load(out) if out.exists() else np.zeros((0, 2))
    if a.shape[0] < 10:
        return {"error": f"only {a.shape[0]} hop samples arrived"}
    return latency_stats(a[:, 0], a[:, 1], mon)


def _pipeline_spec(cfg_path: Path, mode: str, sim_s: float, aero_mode: str, block: int, per_sample: bool,
                   tmp: Path, composed: bool, pin_chain: bool) -> dict:
    """The supervisor's spec of the four nodes (separate processes, or one composed process)."""
    ps = "true" if per_sample else "false"
    common = ["-p", f"mode:={mode}", "-p", f"config:={cfg_path}", "-p", f"aero_mode:={aero_mode}"]
    anem = common + ["-p", f"block_size:={block}", "-p", f"per_sample_topics:={ps}", "-p", "window:=8",
                     "-p", "expected_nodes:=[aero_forces,structure,flutter_monitor,bench]",
                     "-p", f"duration_s:={sim_s if mode == 'lockstep' else 0.0}", "-p", "gap_timeout_s:=60.0"]
    # as `skewwind run`: the non-linear feedback pair on one CPU (nodes/supervisor.py, ``cpus``)
    chain = feedback_pair_cpus() if pin_chain else {}
    spec = {"nodes": [
        {"name": "structure", "node": "structure", **chain, "args": common + [
            "-p", f"per_sample_topics:={ps}", "-p", "nodes_decimation:=0",
            "-p", f"gather_rows:={'false' if block == 1 and aero_mode == 'linear' else 'true'}"]},
        {"name": "aero_forces", "node": "aero_forces", "args": common, **chain},
        {"name": "flutter_monitor", "node": "flutter_monitor", "args": common},
        {"name": "anemometer", "node": "anemometer", "args": anem}], "log_dir": str(tmp / "logs")}
    if composed:  # the four nodes in one process / one executor (skewwind_ros.nodes.composed)
        glob = common + ["-p", f"per_sample_topics:={ps}", "-p", "nodes_decimation:=0"]
        spec["nodes"] = [{"name": "twin", "cmd": [
            "python", "-m", "skewwind_ros.nodes.composed", "--ros-args", *glob,
            *[a if not a.startswith(("block_size", "window", "expected", "duration_s", "gap_"))
              else f"anemometer:{a}" for a in anem[len(common):]]]}]
    return spec


def _pipeline_result(mode: str, arrivals: list[tuple[float, int, int]], n_total: int, dt: float, mon) -> dict:
    """Lockstep: the real-time factor over the arrivals (wall receive time, first stamp ns, rows); live: the
    latency statistics after the start-up transient."""
    if mode == "lockstep":
        rows = sum(a[2] for a in arrivals)
        if rows < n_total or len(arrivals) < 2:
            return {"error": f"only {rows}/{n_total} steps arrived"}
        span = arrivals[-1][0] - arrivals[0][0]
        sim_span = (rows - arrivals[0][2]) * dt
        return {"rtf": sim_span / span, "wall_s": span, "messages": len(arrivals)}
    a = np.array([(s * 1e-9, t) for t, s, _ in arrivals[20:]]).reshape(-1, 2)  # skip the start-up transient
    return latency_stats(a[:, 0], a[:, 1], mon)


def _pipeline(cfg_path: Path, env: dict, mode: str, sim_s: float, aero_mode: str, block: int,
              per_sample: bool, tmp: Path, live_s: float = 0.0, composed: bool = False,
              pin_chain: bool = False) -> dict:
    cfg = load_twin_config(cfg_path)
    n_total = int(round(sim_s / cfg.dt))
    spec = _pipeline_spec(cfg_path, mode, sim_s, aero_mode, block, per_sample, tmp, composed, pin_chain)
    sup = Supervisor(config_from_dict(spec, ROOT), env=env, echo=None)
    arrivals: list[tuple[float, int, int]] = []  # (wall receive time, first stamp ns, rows)

    def on(m):
        arrivals.append((time.time(), msgs.ns_from_stamp(m.header.stamp), m.height))

    mon = StallMonitor()
    with bench_node(env) as (node, ex):
        q = qos.LOCKSTEP if mode == "lockstep" else qos.RELIABLE
        sub = node.create_subscription(PointCloud2, SENSORS_TOPIC, on, q)
        Readiness(node, lambda: sub.get_publisher_count() >= 1)
        sup.start()
        stop = threading.Event()
        try:
            mon.__enter__()
            t0 = time.monotonic()
            deadline = t0 + (600.0 if mode == "lockstep" else 120.0 + live_s)
            while time.monotonic() < deadline and not stop.is_set():
                ex.spin_once(timeout_sec=0.01)
                sup.poll()
                if mode == "lockstep" and sum(a[2] for a in arrivals) >= n_total:
                    break
                if mode == "live" and arrivals and arrivals[-1][0] - arrivals[0][0] >= live_s:
                    break
        finally:
            mon.__exit__()
            sup.stop()
    return _pipeline_result(mode, arrivals, n_total, cfg.dt, mon)


# ---------------------------------------------------------------------------------------------------- peers
# The issue's peers, measured in the same run as the rows they are the yardstick of: plain rclpy processes
# that move the pipeline's messages (same types, sizes, QoS, executor) and do no work. Roles:
#   ping   sends a forces-sized table (1 x E x 6), waits for the reply, sends the next (n steps); writes
#          (wall time of the first send, of the last reply, replies) to OUT
#   pong   answers every table with a motion-sized one (1 x E x 12), same stamp
#   source 20 Hz on the wall-clock grid k dt (released just after each instant, as the anemometer), a
#          wind-sized table stamped with the grid instant
#   relay  answers every table with one of REPLY rows x width x fields, same stamp
_PEER_CHILD = """
import sys, time, numpy as np, rclpy
from skewwind_ros import msgs
from skewwind_ros.msgs import PointCloud2, qos
from skewwind_ros.nodes.runtime import spin, StopFlag, install_signal_handlers
role, sub_t, pub_t, width, nf, out, dur = sys.argv[1:8]
width, nf, dur = int(width), int(nf), float(dur)
q = qos.LOCKSTEP if role in ("ping", "pong") else qos.RELIABLE
rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
node = rclpy.create_node("bench_peer_" + role); stop = StopFlag(); install_signal_handlers(stop)
pub = node.create_publisher(PointCloud2, pub_t, q)
fields = [f"c{k}" for k in range(nf)]
tab = np.zeros((1, width, nf))
end = time.time() + dur
if role == "source":
    while pub.get_subscription_count() < 1 and time.time() < end:
        time.sleep(0.05)
    time.sleep(1.0)
    dt = 50_000_000
    k = time.time_ns() // dt + 1
    while time.time() < end and not stop:
        time.sleep(max(0.0, (k * dt + 300_000 - time.time_ns()) * 1e-9))
        pub.publish(msgs.table_to_cloud(tab, fields, k * dt, "bridge"))
        k = max(k + 1, time.time_ns() // dt)
else:
    n_steps, rec = int(out.split(":")[0]) if role == "ping" else 0, []
    def on(m):
        if role == "ping":
            rec.append(time.time())
            if len(rec) > n_steps:
                stop.set(0); return
        pub.publish(msgs.table_to_cloud(tab, fields, msgs.ns_from_stamp(m.header.stamp) + 1, "bridge"))
    node.create_subscription(PointCloud2, sub_t, on, q)
    if role == "ping":
        while (pub.get_subscription_count() < 1 or node.count_publishers(sub_t) < 1) and time.time() < end:
            time.sleep(0.05)
        time.sleep(0.5)
        t0 = time.time(); rec.append(t0)
        pub.publish(msgs.table_to_cloud(tab, fields, 1, "bridge"))
    spin([node], stop, until=lambda: time.time() > end)
    if role == "ping" and len(rec) > n_steps:
        np.save(out.split(":")[1], np.array([rec[0], rec[-1], len(rec) - 1]))
node.destroy_node(); rclpy.shutdown()
"""


def _peer_procs(env: dict, roles: list[tuple], pin: dict | None = None) -> list[subprocess.Popen]:
    """Start one peer process per (role, sub topic, pub topic, width, fields, out, duration_s)."""
    procs = []
    for r in roles:
        p = subprocess.Popen([sys.executable, "-c", _PEER_CHILD, *map(str, r)], env=env)
        if pin and r[0] in ("ping", "pong"):
            try:
                os.sched_setaffinity(p.pid, set(pin["cpus"]))
            except OSError:
                pass
        procs.append(p)
    return procs


def _reap(procs: list[subprocess.Popen], timeout_s: float) -> None:
    for p in procs:
        try:
            p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def ping_pong(env: dict, n_steps: int, tmp: Path, E: int, pin_pair: bool = True) -> dict:
    """Peer of the non-linear per-step feedback row: two processes bouncing a forces-sized table (1 x E x 6)
    and a motion-sized one (1 x E x 12), ``n_steps`` round trips, reliable keep-all (lockstep QoS), the
    EventsExecutor; steps/s and the equivalent real-time factor at 20 Hz."""
    out = tmp / "pingpong.npy"
    out.unlink(missing_ok=True)
    dur = 60.0 + n_steps * 0.05
    pin = feedback_pair_cpus() if pin_pair else None
    procs = _peer_procs(env, [("pong", "/skewwind_bench/ping", "/skewwind_bench/pong", E, 12, "-", dur),
                              ("ping", "/skewwind_bench/pong", "/skewwind_bench/ping", E, 6,
                               f"{n_steps}:{out}", dur)], pin)
    _reap(procs[1:], dur + 30)
    _reap(procs[:1], 1.0)
    if not out.exists():
        return {"error": "ping-pong did not complete"}
    t0, t1, n = np.load(out)
    return {"steps_per_s": n / (t1 - t0), "rtf": n * 0.05 / (t1 - t0), "steps": int(n)}


def relay(env: dict, duration_s: float, node: Node, ex, E: int, S: int) -> dict:
    """Peer of the live row: a 20 Hz source (element-wind-sized table, stamped on the wall-clock grid) and two
    relay processes (forces-sized, then sensors-sized tables), no work, to this process's subscriber: the
    same three hops as anemometer -> aero_forces -> structure -> subscriber. Latency = arrival - stamp."""
    arrivals: list[tuple[float, float]] = []

    def on(m):
        arrivals.append((msgs.ns_from_stamp(m.header.stamp) * 1e-9, time.time()))

    sub = node.create_subscription(PointCloud2, "/skewwind_bench/relay_out", on, qos.RELIABLE)
    dur = duration_s + 20.0
    procs = _peer_procs(env, [
        ("relay", "/skewwind_bench/relay_b", "/skewwind_bench/relay_out", S, 6, "-", dur + 30),
        ("relay", "/skewwind_bench/relay_a", "/skewwind_bench/relay_b", E, 6, "-", dur + 30),
        ("source", "-", "/skewwind_bench/relay_a", E, 6, "-", dur)])
    mon = StallMonitor()
    try:
        t_end = time.monotonic() + dur + 60.0
        with mon:
            while time.monotonic() < t_end and procs[2].poll() is None:
                ex.spin_once(timeout_sec=0.01)
                if arrivals and arrivals[-1][1] - arrivals[0][1] >= duration_s:
                    break
    finally:
        for p in procs:
            p.terminate()
        _reap(procs, 10.0)
        node.destroy_subscription(sub)
    a = np.array(arrivals[20:]).reshape(-1, 2)
    if a.shape[0] < 10:
        return {"error": f"only {a.shape[0]} relay samples arrived"}
    return latency_stats(a[:, 0], a[:, 1], mon)


#: issue 16's rows of the twin (``--rows``)
ISSUE_ROWS = ("linear", "nonlinear", "live")


def _median(runs: list[dict], key: str) -> float:
    vals = [r[key] for r in runs if key in r]
    return float(np.median(vals)) if vals else float("nan")


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def issue_rows(env: dict, tmp: Path, lin: Path, nl: Path, sim: float, sim_nl: float, live_s: float,
               repeat: int, show, which: tuple[str, ...] = ISSUE_ROWS) -> None:
    """Issue 16's three twin rows (``which``), each against its peer in the same run (interleaved), median
    of ``repeat`` runs; prints the aim and met / NOT met per row."""
    cfg = load_twin_config(lin)
    E, S = build_layout(cfg).n_elements, len(build_layout(cfg).sensors)
    print(f"issue 16 rows (median of {repeat}; peers interleaved in the same run):")
    if "linear" in which:
        _linear_row(env, tmp, lin, sim, repeat, show)
    if "nonlinear" in which:
        _nonlinear_row(env, tmp, nl, sim_nl, repeat, show, cfg.dt, E)
    if "live" in which:
        _live_row(env, tmp, lin, sim, live_s, repeat, show, E, S)


def _linear_row(env: dict, tmp: Path, lin: Path, sim: float, repeat: int, show) -> None:
    lin_runs = [_pipeline(lin, env, "lockstep", sim, "linear", 100, False, tmp) for _ in range(repeat)]
    for k, r in enumerate(lin_runs):
        show(f"  run {k + 1}: lockstep linear, 4 processes, block 100", r)
    rps = _pipeline(lin, env, "lockstep", sim, "linear", 100, True, tmp)
    show("  (with per-sample topics on, 1 run)", rps)
    m = _median(lin_runs, "rtf")
    print(f"  LINEAR lockstep, per-sample topics off: rtf {m:.0f}x (with them on {rps.get('rtf', 0):.0f}x); "
          f"aim >= 500x: {_verdict(m >= 500)}")


def _nonlinear_row(env: dict, tmp: Path, nl: Path, sim_nl: float, repeat: int, show, dt: float,
                   E: int) -> None:
    ratios, comp = [], []
    for k in range(repeat):
        pp = ping_pong(env, int(round(sim_nl / dt)), tmp, E)
        show(f"  run {k + 1}: PEER two-process ping-pong (1x{E}x6 / 1x{E}x12)", pp)
        r = _pipeline(nl, env, "lockstep", sim_nl, "nonlinear", 1, False, tmp, pin_chain=True)
        show(f"  run {k + 1}: lockstep non-linear, 4 processes, pair on 1 CPU", r)
        if "rtf" in r and "rtf" in pp:
            ratios.append({"ratio": r["rtf"] / pp["rtf"]})
        c = _pipeline(nl, env, "lockstep", sim_nl, "nonlinear", 0, False, tmp, composed=True)
        show(f"  run {k + 1}: lockstep non-linear, composed ROS (1 process)", c)
        comp.append(c)
    mr, mc = _median(ratios, "ratio"), _median(comp, "rtf")
    print(f"  NON-LINEAR per-step feedback: {100 * mr:.0f} % of the ping-pong's steps/s, aim >= 85 %: "
          f"{_verdict(mr >= 0.85)}; composed ROS rtf {mc:.0f}x, aim >= 100x: {_verdict(mc >= 100)}")


def _live_row(env: dict, tmp: Path, lin: Path, sim: float, live_s: float, repeat: int, show, E: int,
              S: int) -> None:
    lat = []
    for k in range(repeat):
        with bench_node(env) as (node, ex):
            rel = relay(env, live_s, node, ex, E, S)
        show(f"  run {k + 1}: PEER three-process relay, no work", rel)
        r = _pipeline(lin, env, "live", sim, "linear", 1, True, tmp, live_s=live_s)
        show(f"  run {k + 1}: live linear, 4 processes", r)
        if "lat_p99_ms" in r and "lat_p99_ms" in rel:
            lat.append({"ratio": r["lat_p99_ms"] / rel["lat_p99_ms"], "n": r["samples"]})
    ml = _median(lat, "ratio")
    n = min((x["n"] for x in lat), default=0)
    print(f"  LIVE sample -> prediction p99: {ml:.2f}x the relay's p99 ({n}+ samples per run), aim <= 1.5x "
          f"over >= 10,000 samples: {_verdict(ml <= 1.5 and n >= 10_000)}"
          + ("" if n >= 10_000 else " (fewer samples than the aim asks: --live-s 520)"))


def _all_rows(env: dict, tmp: Path, lin: Path, nl: Path, sim: float, sim_nl: float, live_s: float,
              show) -> None:
    """Every configuration once: in-process, lockstep (block sizes, composed, per-sample topics, per-step
    baseline, non-linear), the machine's floor and live."""
    show("in-process linear (Twin, no ROS)", in_process(lin, sim))
    show("in-process non-linear (Twin, no ROS)", in_process(nl, sim_nl))
    r20 = _pipeline(lin, env, "lockstep", sim, "linear", 20, False, tmp)
    show("lockstep linear, 4 processes, block 20 (1 s)", r20)
    r100 = _pipeline(lin, env, "lockstep", sim, "linear", 100, False, tmp)
    show("lockstep linear, 4 processes, block 100 (5 s)", r100)
    show("lockstep linear, block 100, composed ROS (1 process)",
         _pipeline(lin, env, "lockstep", sim, "linear", 100, False, tmp, composed=True))
    rps = _pipeline(lin, env, "lockstep", sim, "linear", 100, True, tmp)
    show("lockstep linear, block 100 + per-sample sensor topics", rps)
    sim_b = min(sim, 60.0)
    lin_b = _cfg_file(tmp, spinup_s=0.0, duration_s=sim_b)
    r1 = _pipeline(lin_b, env, "lockstep", sim_b, "linear", 1, False, tmp)
    show("BASELINE lockstep linear, block 1 (per-step messages)", r1)
    show("lockstep non-linear (per-step feedback), 4 processes, unpinned",
         _pipeline(nl, env, "lockstep", sim_nl, "nonlinear", 1, False, tmp))
    rnl = _pipeline(nl, env, "lockstep", sim_nl, "nonlinear", 1, False, tmp, pin_chain=True)
    show("lockstep non-linear, 4 processes, aero+structure on 1 CPU", rnl)
    show("lockstep non-linear, composed ROS (1 process)",
         _pipeline(nl, env, "lockstep", sim_nl, "nonlinear", 0, False, tmp, composed=True))
    show("FLOOR: plain 20 Hz sleep loop, no ROS (wake-up lateness)", timer_floor(min(live_s, 15.0)))
    show("FLOOR: one OS-pipe hop between processes, 20 Hz, no ROS", pipe_hop_floor(min(live_s, 15.0)))
    show("FLOOR: one bare rclpy hop, 20 Hz, no work", ros_hop_floor(env, live_s, tmp))
    rl = _pipeline(lin, env, "live", sim, "linear", 1, True, tmp, live_s=live_s)
    show("live linear, 4 processes: anemometer sample -> prediction", rl)
    show("live linear, composed ROS (1 process)",
         _pipeline(lin, env, "live", sim, "linear", 1, True, tmp, live_s=live_s, composed=True))
    best = max(r.get("rtf", 0.0) for r in (r20, r100))
    if r1.get("rtf"):
        print(f"  ratio batched / per-step messages (lockstep linear): {best / r1['rtf']:.1f}x")
    print("  (touched_pct: live samples a stall of the machine's CPUs overlapped; stalled_cpu_pct: share "
          "of CPU time stalled)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench twin", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    ap.add_argument("--issue", action="store_true", help="only issue 16's three rows against their peers")
    ap.add_argument("--rows", default=",".join(ISSUE_ROWS),
                    help=f"issue rows to run, comma-separated (default all: {','.join(ISSUE_ROWS)})")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each issue row (median)")
    ap.add_argument("--live-s", type=float, default=None, help="seconds of each live run (default 30; "
                    "the issue's 10,000 samples at 20 Hz: 520)")
    args = ap.parse_args(argv)
    try:
        # lazy: optional dependency (ImportError below)
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    sim = 120.0 if args.quick else 600.0
    sim_nl = 30.0 if args.quick else 120.0
    live_s = args.live_s or (10.0 if args.quick else 30.0)

    env = process_domain_lease().env()  # a domain no other run on this machine holds; loopback discovery
    env.update({"OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"})

    n_modes = load_twin_config().n_modes
    print(f"default bridge (bjornafjorden_curved_5km), 20 Hz, {n_modes} modes; lockstep {sim:.0f} s linear / "
          f"{sim_nl:.0f} s non-linear simulated; machine load {os.getloadavg()[0]:.1f} (shared, noisy)")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        lin = _cfg_file(tmp, spinup_s=0.0, duration_s=sim)
        nl = _cfg_file(tmp, spinup_s=0.0, duration_s=sim_nl, aero={"mode": "nonlinear", "model": "3d"})
        rows = []

        def show(name, r):
            rows.append((name, r))
            txt = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items())
            print(f"  {name:<58} {txt}", flush=True)

        if not args.issue:
            _all_rows(env, tmp, lin, nl, sim, sim_nl, live_s, show)
        which = tuple(r.strip() for r in args.rows.split(",") if r.strip())
        unknown = sorted(set(which) - set(ISSUE_ROWS))
        if unknown:
            ap.error(f"unknown --rows {unknown}; choose from {list(ISSUE_ROWS)}")
        issue_rows(env, tmp, lin, nl, sim, sim_nl, live_s, max(1, args.repeat), show, which)
    return 0


if __name__ == "__main__":
    sys.exit(main())
