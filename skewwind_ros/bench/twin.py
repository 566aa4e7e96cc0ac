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
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path  # noqa: E402
import subprocess
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
import yaml  # noqa: E402

from skewwind_ros import msgs
from skewwind_ros.bench._stalls import StallMonitor, latency_stats, pipe_hop_floor, timer_floor
from skewwind_ros.configkit import load_yaml  # noqa: E402
from skewwind_ros.contract import SENSORS_TOPIC, WIND_TOPIC  # noqa: E402
from skewwind_ros.msgs import PointCloud2, qos
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.rosenv import apply_ros_environment, process_domain_lease
from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict, feedback_pair_cpus
from skewwind_ros.twin import Twin, load_twin_config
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


@contextmanager
def bench_node(env: dict) -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """The benchmark's own ROS node ("bench") and its executor in a context of their own, with ``env``'s
    ROS environment (domain, discovery) applied while it lives; everything torn down on exit."""
    restore_env = apply_ros_environment(env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("bench", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.remove_node(node)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        restore_env()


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench twin", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs")
    args = ap.parse_args(argv)
    try:
        # lazy: optional dependency (ImportError below)
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
    sim = 120.0 if args.quick else 600.0
    sim_nl = 30.0 if args.quick else 120.0
    live_s = 10.0 if args.quick else 30.0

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
        print("  targets: linear lockstep >= 200x, non-linear >= 20x, live p99 <= 10 ms")
        print("  (touched_pct: live samples a stall of the machine's CPUs overlapped; stalled_cpu_pct: share "
              "of CPU time stalled)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
