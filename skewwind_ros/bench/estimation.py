"""State-estimation benchmark: the steady-state filter and smoother on the default bridge against the full
time-varying covariance filter (targets: >= 100x real time in-process; 1 h smoothed in <= 10 s, < 4 GB).

The default bridge (config/twin.yaml: 100 modes, the design storm's mean wind with its aeroelastic terms
and buffeting load model; 10 triaxial accelerometers + 3 GNSS receivers = 39 channels, 20 Hz; 300 states
``[q, q', p]``). The record is Gaussian noise of the channels' size: the cost of a step does not depend on
the values. Timed: the set-up (discretisation, Riccati, smoother gain), the batch filter over the record,
the streaming step the node runs (one sample per call), the RTS smoother over the record, and the baseline
(the covariance propagated every step, :class:`~skewwind_ros.estimation.kalman.CovarianceFilter`) on a short
stretch. Peak RSS from ``resource.getrusage`` (the whole process).

``--node``: the ``state_estimator`` node as a process on the same bridge, live (wall clock), fed a
twin-made bag (:func:`skewwind_ros.bag.sample.generate_sample_bag`, 20 Hz; the accelerometer and GNSS
topics) by the benchmark's own publishers, the recorded CDR bytes as ``skewwind replay`` publishes them
(one set of publishers for every rate, matched once: a replay process per rate would lose the first
samples to discovery, its wait for subscribers being met by the benchmark's own), at 1x and faster rates,
each ``--node-wall-s`` of wall time, one after the other (the node runs on, its stream continues; the bag,
60 s made once and cached in the temporary folder, is looped with its header stamps rewritten in place to
continue, as ``replay``'s ``restamp_to_s`` does). Per rate: samples in (rows published) against
estimates out (rows of ``/skewwind/estimated/sensors``), the lag (arrival of an estimate at the
benchmark minus the time the last channel of its sample was published: one hop in, the node, one hop out),
p50/p99, as a ratio to one bare rclpy hop measured in the same run
(:func:`skewwind_ros.bench.twin.ros_hop_floor`), the node process's CPU share (``/proc``, the solver
process excluded), the pace achieved, the state resets the node reported;
**keeps up**: every sample processed (estimated, or a state reset the node reported: the filter's verdict
on the data, counted apart) and the lag p99 below 1 s (a queue that grows over a slice exceeds that).
Before the runs: the time to the first gain and the node's /diagnostics while it was preparing it (count,
largest gap: the executor answering).
"""

from __future__ import annotations

import argparse
import hashlib
import os
from pathlib import Path
import resource
import signal
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

from skewwind_ros.estimation import CovarianceFilter, SteadyStateFilter
from skewwind_ros.estimation.build import base_load_model, model_factory
from skewwind_ros.estimation.model import twin_parts
from skewwind_ros.twin import load_twin_config
from skewwind_ros.twin.layout import build_layout
from skewwind_ros.twin.structure_stage import StructureStage
from skewwind_ros.twin.wind_stage import storm_of

NOISE = {"accelerometer": 0.002, "gnss": 0.01}


def build(n_modes: int = 100):
    """The estimator model of the default twin config (``n_modes`` modes) and its set-up time [s]."""
    cfg = load_twin_config().replace(n_modes=int(n_modes))
    L = build_layout(cfg)
    parts = twin_parts(StructureStage(cfg, L))
    sensors = [s for s in L.bridge.sensors if s.kind in ("accelerometer", "gnss")]
    t0 = time.perf_counter()
    model = model_factory(parts, base_load_model(parts, storm_of(cfg, L)), sensors, cfg.dt, NOISE)(1.0)
    _ = model.discrete  # the discretisation is part of the set-up
    return model, time.perf_counter() - t0


NS = 1_000_000_000


def _cpu_s(pid: int) -> float:
    """CPU time (user + system) of process ``pid`` so far [s] (its children excluded)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _bag_rows(bag: Path, topics: list[str]) -> list[tuple[int, list]]:
    """The bag's sensor messages grouped by log time: ``[(log_time_ns, [(topic, cdr bytes), ...]), ...]``."""
    # lazy: ROS (rclpy, the bag reader) only for --node: the in-process figures run without it
    from skewwind_ros.bag.reader import BagReader

    rows: dict[int, list] = {}
    for m in BagReader(bag).messages(topics=topics):
        rows.setdefault(m.log_time, []).append((m.topic, m.data))
    return sorted(rows.items())


def _looped(rows: list, n: int, dt_ns: int) -> list:
    """``n`` rows: ``rows`` again and again, every header stamp rewritten in place (CDR, little endian, as
    ``replay``'s ``restamp_to_s``) to continue one ``dt_ns`` apart."""
    s0 = _stamp(rows[0][1][0][1])
    out = []
    for i in range(n):
        t = s0 + i * dt_ns
        stamp = struct.pack("<iI", t // NS, t % NS)
        out.append((t, [(topic, data[:4] + stamp + data[12:]) for topic, data in rows[i % len(rows)][1]]))
    return out


def _twin_bag(config: str | None, duration_s: float, dt: float, say) -> Path:
    """A twin-made bag of ``duration_s`` at the twin's rate (the config's spin-up), cached in the temporary
    folder across runs (the wind field's set-up and the twin take minutes on a loaded machine)."""
    # lazy: ROS (rclpy, the bag reader) only for --node: the in-process figures run without it
    from skewwind_ros.bag.sample import generate_sample_bag
    from skewwind_ros.twin.config import default_config_path

    cfg_file = Path(config) if config else default_config_path()
    key = hashlib.sha256(cfg_file.read_bytes() + f"{duration_s:g}".encode()).hexdigest()[:12]
    bag = Path(tempfile.gettempdir()) / "skewwind_bench_estimation" / f"bag_{key}"
    if not (bag / "metadata.yaml").exists():
        t0 = time.perf_counter()
        generate_sample_bag(bag, config=cfg_file, duration_s=duration_s, rate_hz=1.0 / dt, seed=3,
                            overwrite=True)
        say(f"  twin-made bag {bag}: {duration_s:g} s at {1 / dt:g} Hz, written in "
            f"{time.perf_counter() - t0:.0f} s (cached for the next run)")
    return bag


def _node_cmd(config: str | None, sensor_qos: str) -> list[str]:
    return [sys.executable, "-m", "skewwind_ros.nodes.state_estimator", "--ros-args", "-p", "mode:=live",
            "-p", f"config:={config}" if config else "config:=''", "-p", f"sensor_qos:={sensor_qos}", "-p",
            "diagnostics_period_s:=0.5"]


class _Probe:
    """What the benchmark sees of the node: arrival [monotonic s] of each estimated sample (by stamp) and
    of each status of its ``model`` item."""

    def __init__(self, node, dt_ns: int):
        # lazy: ROS (rclpy, the bag reader) only for --node: the in-process figures run without it
        from skewwind_ros import msgs
        from skewwind_ros.contract import DIAGNOSTICS_TOPIC, ESTIMATED_SENSORS_TOPIC
        from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos

        self.est: dict[int, float] = {}
        self.model: list[tuple[float, int, str]] = []
        self.items: dict[str, tuple[int, str]] = {}  # the node's latest status per item (level, message)
        self.bad: list[str] = []
        self.n_resets = 0

        def on_est(m) -> None:
            now, s0 = time.monotonic(), msgs.ns_from_stamp(m.header.stamp)
            for i in range(m.height):
                self.est[s0 + i * dt_ns] = now

        def on_diag(m) -> None:
            now = time.monotonic()
            self.model.extend((now, st.level[0], st.message) for st in m.status
                              if st.name == "skewwind/state_estimator/model")
            self.items.update({st.name.rsplit("/", 1)[1]: (st.level[0], st.message) for st in m.status
                               if st.name.startswith("skewwind/state_estimator/")})
            self.bad.extend(st.message for st in m.status if st.level[0] > 0)
            for st in m.status:  # the node's own count of its resets (a status carries only the latest)
                if st.name == "skewwind/state_estimator/state":
                    n = next((int(kv.value) for kv in st.values if kv.key == "count"), 0)
                    self.n_resets = max(self.n_resets, n)

        node.create_subscription(PointCloud2, ESTIMATED_SENSORS_TOPIC, on_est, qos.RELIABLE)
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, on_diag, qos.RELIABLE)

    def resets(self) -> int:
        """State resets the node has counted so far (its ``state`` item's fault count: one per reset)."""
        return self.n_resets

    def ready(self) -> bool:
        return any(lv == 0 and "Riccati solved" in m for _t, lv, m in self.model)

    def preparing(self, t_start: float) -> dict:
        prep = [t for t, _lv, m in self.model if "preparing the filter" in m]
        ready = next(t for t, lv, m in self.model if lv == 0 and "Riccati solved" in m)
        return {"ready_s": ready - t_start, "statuses": len(prep),
                "first_s": prep[0] - t_start if prep else np.nan,
                "max_gap_s": float(np.diff([*prep, ready]).max()) if prep else np.nan}


def _feed(ex, pubs: dict, rows: list, rate: float, dt: float, sent: dict) -> float:
    """Publish ``rows`` (bag CDR) timed at ``rate`` x real time, spinning ``ex`` in between; ``sent``: stamp
    of each row -> the time its last message was published [monotonic s]. Returns the pace achieved."""
    t0 = time.monotonic()
    for i, (_lt, items) in enumerate(rows):
        due = t0 + i * dt / rate
        while (left := due - time.monotonic()) > 0:
            ex.spin_once(timeout_sec=min(left, 0.005))
        for topic, data in items:
            pubs[topic].publish(data)
        sent[_stamp(items[0][1])] = time.monotonic()
        ex.spin_once(timeout_sec=0.0)
    span = time.monotonic() - t0
    return (len(rows) - 1) * dt / span if span > 0 else np.nan


def _stamp(cdr: bytes) -> int:
    """Header stamp [ns] of a CDR message that starts with a std_msgs/Header (after the encapsulation)."""
    sec, nsec = struct.unpack_from("<iI", cdr, 4)
    return sec * NS + nsec


def node_live(rates=(1.0, 2.0, 5.0, 10.0, 20.0), wall_s: float = 20.0, config: str | None = None,
              sensor_qos: str = "sensor_data", hop_s: float = 15.0, stop_at_first_miss: bool = True,
              bag_s: float = 60.0, say=print) -> dict:
    """The ``state_estimator`` node live on twin-made data (module docstring); returns the figures
    (``preparing``, ``floor``, ``runs``: one dict per rate, ``fastest_kept_up``); prints one line a row."""
    # lazy: ROS (rclpy, the bag reader) only for --node: the in-process figures run without it
    from skewwind_ros.bench.twin import bench_node, ros_hop_floor
    from skewwind_ros.contract import sensor_topic
    from skewwind_ros.msgs import Imu, PointStamped, qos
    from skewwind_ros.nodes.rosenv import process_domain_lease

    cfg = load_twin_config(config)
    sensors = [s for s in build_layout(cfg).bridge.sensors if s.kind in ("accelerometer", "gnss")]
    spans = [wall_s * r for r in rates]
    env = process_domain_lease().env()
    env.update({"OPENBLAS_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"})
    out: dict = {"runs": []}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        topics = {sensor_topic(s.kind, s.id): Imu if s.kind == "accelerometer" else PointStamped
                  for s in sensors}
        bag_rows = _bag_rows(_twin_bag(config, bag_s, cfg.dt, say), list(topics))
        rows = _looped(bag_rows, int(round(sum(spans) / cfg.dt)), cfg.dt_ns)
        say(f"  fed: {len(rows)} samples of {len(topics)} sensors at {1 / cfg.dt:g} Hz, the bag's "
            f"{len(bag_rows)} looped with continuing stamps")
        fl = out["floor"] = ros_hop_floor(env, hop_s, tmp)
        say(f"  FLOOR: one bare rclpy hop, 20 Hz, no work: p50 {fl.get('lat_p50_ms', np.nan):.2f} ms, "
            f"p99 {fl.get('lat_p99_ms', np.nan):.2f} ms")
        with bench_node(env) as (node, ex), open(tmp / "node.log", "w") as log:
            probe = _Probe(node, cfg.dt_ns)
            pubs = {t: node.create_publisher(c, t, qos.RELIABLE) for t, c in topics.items()}
            t_start = time.monotonic()
            proc = subprocess.Popen(_node_cmd(config, sensor_qos), env=env, stdout=log,
                                    stderr=subprocess.STDOUT)
            try:
                while proc.poll() is None and time.monotonic() - t_start < 900.0 and not (
                        probe.ready() and all(p.get_subscription_count() >= 1 for p in pubs.values())):
                    ex.spin_once(timeout_sec=0.05)
                if not probe.ready():
                    raise RuntimeError(f"no gain: {(tmp / 'node.log').read_text()[-2000:]}")
                pr = out["preparing"] = probe.preparing(t_start)
                say(f"  node up: first gain after {pr['ready_s']:.1f} s (solver process); while preparing "
                    f"{pr['statuses']} 'preparing the filter' statuses from {pr['first_s']:.1f} s on "
                    f"(process start, discovery), largest gap {pr['max_gap_s']:.2f} s (period 0.5 s)")
                a = 0
                for r, span in zip(rates, spans):
                    part = rows[a:a + int(round(span / cfg.dt))]
                    a += len(part)
                    sent: dict[int, float] = {}
                    n_reset = probe.resets()
                    c0, w0 = _cpu_s(proc.pid), time.monotonic()
                    pace = _feed(ex, pubs, part, r, cfg.dt, sent)
                    last, n_est = time.monotonic(), -1  # the estimates: until all, or 20 s with none new
                    while time.monotonic() - last < 20.0 and n_est < len(sent):
                        ex.spin_once(timeout_sec=0.05)
                        n = sum(1 for t in sent if t in probe.est)
                        if n != n_est:
                            n_est, last = n, time.monotonic()
                    cpu = 100.0 * (_cpu_s(proc.pid) - c0) / (time.monotonic() - w0)
                    out["runs"].append(_run_figures(r, sent, probe.est, fl, cpu, pace,
                                                    probe.resets() - n_reset))
                    say(_run_line(out["runs"][-1]))
                    if stop_at_first_miss and not out["runs"][-1]["keeps_up"]:
                        break
            finally:
                _stop(proc)
    kept = [x["rate"] for x in out["runs"] if x["keeps_up"]]
    out["fastest_kept_up"] = max(kept) if kept else 0.0
    return out


def _run_figures(r: float, sent: dict, est: dict, floor: dict, cpu: float, pace: float,
                 resets: int) -> dict:
    """One rate's figures; kept up = every sample processed (estimated, or reset and reported: a verdict
    of the filter on the data, not of the pace) and the lag p99 below 1 s."""
    done = [t for t in sent if t in est]
    lag = np.array([est[t] - sent[t] for t in done]) * 1e3
    p50, p99 = (float(np.percentile(lag, q)) if lag.size else np.nan for q in (50, 99))
    f50, f99 = floor.get("lat_p50_ms", np.nan), floor.get("lat_p99_ms", np.nan)
    return {"rate": r, "samples_in": len(sent), "estimated": len(done), "lag_p50_ms": p50, "lag_p99_ms": p99,
            "lag_p50_floor_x": p50 / f50, "lag_p99_floor_x": p99 / f99, "cpu_pct": cpu, "pace": pace,
            "resets": resets, "keeps_up": bool(sent) and len(done) + resets == len(sent) and p99 < 1000.0}


def _run_line(x: dict) -> str:
    return (f"  node, fed at {x['rate']:g}x: {x['estimated']}/{x['samples_in']} samples estimated "
            f"({x['samples_in'] - x['estimated'] - x['resets']} lost), lag p50 {x['lag_p50_ms']:.1f} ms "
            f"({x['lag_p50_floor_x']:.0f}x the hop floor), p99 {x['lag_p99_ms']:.1f} ms "
            f"({x['lag_p99_floor_x']:.0f}x), node CPU {x['cpu_pct']:.0f} % of a core, fed at "
            f"{x['pace']:.2f}x, {x['resets']} state resets: "
            f"{'keeps up' if x['keeps_up'] else 'does NOT keep up'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="skewwind bench estimation", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 modes, 10 min of record, 20 baseline steps")
    ap.add_argument("--modes", type=int, default=100, help="modes of the model")
    ap.add_argument("--hours", type=float, default=1.0, help="record length [h]")
    ap.add_argument("--node", action="store_true", help="the state_estimator node live on replayed twin data "
                    "(instead of the in-process figures)")
    ap.add_argument("--rates", type=float, nargs="+", default=[1.0, 2.0, 5.0, 10.0, 20.0],
                    help="--node: replay rates, ascending (stops after the first one not kept up)")
    ap.add_argument("--node-wall-s", type=float, default=20.0, help="--node: wall time per rate [s]")
    ap.add_argument("--sensor-qos", choices=("sensor_data", "reliable"), default="sensor_data",
                    help="--node: the node's input QoS (default the deployment's: sensor_data)")
    args = ap.parse_args(argv)
    if args.node:
        wall = 8.0 if args.quick else args.node_wall_s
        print(f"state_estimator node, live (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs): "
              f"default bridge, {load_twin_config().n_modes} modes, accelerometers + GNSS at 20 Hz, fed a "
              f"twin-made bag's CDR as replay publishes it, {wall:g} s of wall time per rate, sensor_qos "
              f"{args.sensor_qos}", flush=True)
        res = node_live(args.rates, wall, sensor_qos=args.sensor_qos, hop_s=8.0 if args.quick else 15.0,
                        say=lambda t: print(t, flush=True))
        print(f"  fastest rate kept up: {res['fastest_kept_up']:g}x (target: keeps up live, 1x)")
        return 0
    hours = 1 / 6 if args.quick else args.hours
    model, t_model = build(20 if args.quick else args.modes)
    t0 = time.perf_counter()
    kf = SteadyStateFilter(model)
    J, _Ps = kf.smoother_gain
    t_gain = time.perf_counter() - t0
    n_t = int(round(hours * 3600 / model.dt))
    m = len(model.channels)
    y = np.random.default_rng(0).standard_normal((n_t, m)) * np.sqrt(model.R) * 50
    t0 = time.perf_counter()
    kf.filter(y)
    t_filter = time.perf_counter() - t0
    g, x = kf.gain, np.zeros(model.n)
    n_live = min(n_t, 4000)
    t0 = time.perf_counter()
    for k in range(n_live):  # what the node does per sample
        x = g.F @ x + g.K @ y[k]
    t_live = (time.perf_counter() - t0) / n_live
    t0 = time.perf_counter()
    kf.smooth(y)
    t_smooth = time.perf_counter() - t0
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux
    n_base = 20 if args.quick else 100
    cf = CovarianceFilter(model)
    t0 = time.perf_counter()
    cf.filter(y[:n_base])
    t_base = (time.perf_counter() - t0) / n_base
    per_step = t_filter / n_t
    load = os.getloadavg()[0]
    print(f"estimation (load average {load:.1f} on {os.cpu_count()} CPUs): default bridge, {model.nm} modes "
          f"({model.n} states), {m} channels at "
          f"{1 / model.dt:g} Hz, {hours:g} h = {n_t} steps")
    print(f"  set-up: model + discretisation {t_model:.2f} s, Riccati + smoother gain {t_gain:.2f} s "
          "(once per mean-wind state)")
    print(f"  filter (batch): {t_filter:.2f} s = {per_step * 1e6:.1f} us/step = "
          f"{hours * 3600 / t_filter:.0f}x real time (target >= 100x)")
    print(f"  filter (streaming, one sample per call): {t_live * 1e6:.1f} us/step = "
          f"{model.dt / t_live:.0f}x real time")
    print(f"  smoother (filter + RTS pass): {t_smooth:.2f} s for {hours:g} h (target <= 10 s for 1 h); "
          f"peak RSS {rss_gb:.2f} GB (target < 4 GB)")
    print(f"  baseline: time-varying covariance filter {t_base * 1e3:.1f} ms/step = "
          f"{model.dt / t_base:.1f}x real time; steady state is {t_base / per_step:.0f}x faster (batch), "
          f"{t_base / t_live:.0f}x (streaming); storing its covariances for {hours:g} h would take "
          f"{n_t * model.n**2 * 8 / 1e9:.0f} GB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
