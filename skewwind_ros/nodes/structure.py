"""structure node: integrates the modal model with the element loads and publishes the predictions.

Subscribes ``/skewwind/forces/elements``. Publishes, per received block (rows = samples):

* ``/skewwind/predicted/accelerometer/<id>`` (sensor_msgs/Imu, dynamic acceleration, gravity removed) and
  ``/skewwind/predicted/gnss/<id>`` (PointStamped, mean + dynamic displacement in ``bridge``), one sample per
  message, the types the field sensors use (parameter ``per_sample_topics``), every
  ``per_sample_decimation``-th sample (a plotting rate; the batched table has every sample);
* ``/skewwind/predicted/sensors`` and ``/skewwind/predicted/nodes`` (batched PointCloud2 tables);
* ``/skewwind/structure/motion`` (element motion at the block's last sample: the feedback of the
  non-linear mode and the step-completion signal of the lockstep protocol);
* /diagnostics item ``latency`` (live mode): p50/p99/max over the last 60 s (sliding, wall time) of the age of
  a sample when its prediction is published (node wall clock minus the sample's stamp; the sample's own
  transport from the anemometer included, the subscriber's not), the first 10 s after the first prediction
  left out (start-up: discovery, first calls, caches), and likewise after a gap in the input (the catch-up
  after an upstream restart is not the pipeline's latency: the statistics restart). WARN when the p99
  exceeds the machine floor plus ``latency_warn_s``; the floor is ``latency_floor_s`` when the site
  configures one (> 0), else measured by
  the node: 3 x the p99 wake-up lateness of a plain 20 Hz sleep loop in a thread of this process over the
  same 60 s (one scheduling wake-up per hop: anemometer -> aero_forces -> structure; on a machine whose CPUs
  stall, BENCHMARKS.md ``## twin``, that floor alone exceeds 10 ms);
* latched: ``/skewwind/bridge/description`` (JSON), ``/skewwind/frames/bridge`` (TransformStamped enu ->
  bridge), ``/skewwind/frames/girder_nodes``, ``/skewwind/frames/sensors`` and
  ``/skewwind/frames/anemometers`` (PoseArray in ``bridge``) — the static frames in standard types — and,
  when tf2_msgs is installed, ``/tf_static`` (one TFMessage with every static frame,
  :mod:`skewwind_ros.bag.tf_static`; without tf2_msgs the recorder writes the same message into its bags).

In linear mode the modal system carries the aeroelastic K_AE/C_AE of the configured mean wind on its left-hand
side (the forces it receives are buffeting only).

Fault policy: a force table with the wrong size, fields or frame, or non-finite values, is dropped and
named on /diagnostics (item ``forces``); a duplicate/out-of-order stamp, or one more than
``future_tolerance_s`` ahead of the node clock, is dropped; rows beyond the plausibility gate
(``gate_force_npm``, ``gate_moment_nmpm``) are never integrated: each is replaced by the last plausible row
(zero buffeting load before the first), counted and named. A block that starts at least one step after the
end of the previous one (stamps rounded to the nearest step, so stamps that straddle step boundaries raise
nothing; steps lost upstream, e.g. a restarted node) is flagged as a gap (item ``gap``) and integration goes
on from the held state. A non-finite state (divergence), or predictions beyond ``gate_acceleration_mps2`` /
``gate_displacement_m``, reset the state to rest and raise an ERROR; they are never published.
"""

from __future__ import annotations

from collections import deque
import sys
import threading
import time

import numpy as np

from skewwind_ros import msgs
from skewwind_ros.bag import schemas, tf_static
from skewwind_ros.contract import (
    DESCRIPTION_TOPIC,
    FORCE_TOPIC,
    FRAMES_ANEMOMETERS_TOPIC,
    FRAMES_BRIDGE_TOPIC,
    FRAMES_NODES_TOPIC,
    FRAMES_SENSORS_TOPIC,
    MOTION_TOPIC,
    NODES_TOPIC,
    SENSORS_TOPIC,
    TF_STATIC_TOPIC,
    sensor_topic,
)
from skewwind_ros.msgs import Imu, PointCloud2, PointStamped, PoseArray, String, TransformStamped, qos
from skewwind_ros.nodes.intra import publish_table
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard, read_table
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import StructureStage, build_layout, description, gates

#: sliding window of the latency statistics [s] and the start-up left out of them [s] (module doc)
LATENCY_WINDOW_S = 60.0
LATENCY_WARMUP_S = 10.0
#: a gap WARN clears after this much contiguous stream time without another gap [s]
GAP_CLEAR_S = 10.0


class _WakeupFloor:
    """The machine's scheduling floor as this process sees it: the wake-up lateness of a plain 20 Hz sleep
    loop in a daemon thread (no ROS, no executor: the node's own work does not raise it), kept over the last
    ``LATENCY_WINDOW_S``."""

    def __init__(self, period_s: float = 0.05):
        self.period_s = period_s
        self.late: deque[tuple[float, float]] = deque()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="latency-floor", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        nxt = time.monotonic() + self.period_s
        while not self._stop.is_set():
            time.sleep(max(0.0, nxt - time.monotonic()))
            now = time.monotonic()
            self.late.append((now, max(0.0, now - nxt)))
            while self.late and self.late[0][0] < now - LATENCY_WINDOW_S:
                self.late.popleft()
            nxt = max(nxt + self.period_s, now)

    def p99_s(self, now: float) -> float:
        """p99 wake-up lateness [s] over the window (0 before the first samples)."""
        vals = [x for t, x in list(self.late) if t >= now - LATENCY_WINDOW_S]
        return float(np.percentile(vals, 99)) if vals else 0.0

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)


class StructureNode(TwinNode):
    """Loads -> modal integration -> predicted sensor and node responses."""

    def __init__(self, stop=None, name: str = "structure", **kw):
        super().__init__(name, stop, **kw)
        self.per_sample = param(self, "per_sample_topics",
                                  "publish per-sensor Imu/PointStamped topics (one sample per message)")
        self.per_sample_every = param(self, "per_sample_decimation", "per-sample topics: only the samples "
                                      "whose step index is a multiple of N (1 = every sample)",
                                      range=(1, 100000))
        self.nodes_every = param(self, "nodes_decimation", "publish /skewwind/predicted/nodes every "
                                   "N-th "
                                   "block (0 = never)", range=(0, 100000))
        self.latency_warn_s = param(self, "latency_warn_s", "live mode: WARN when the p99 age of a "
                                      "sample at prediction (wall clock minus its stamp, last 60 s) exceeds "
                                      "the machine floor by more than this", unit="s", range=(0.0001, 3600.0))
        self.latency_floor_s = param(self, "latency_floor_s", "live mode: the site's machine floor of the "
                                     "sample -> prediction age (0 = measured by the node: 3 x the p99 "
                                     "wake-up lateness of a 20 Hz sleep loop)", unit="s", range=(0.0, 3600.0))
        self._ages: deque[tuple[float, float]] = deque()   # (wall time [s], age [s]), last LATENCY_WINDOW_S
        self._first_out: float | None = None
        self._floor = _WakeupFloor() if self.mode == "live" and self.latency_floor_s <= 0 else None
        self.gather = param(self, "gather_rows", "lockstep: gather one-step results into blocks of "
                              "twin.block_size before publishing the sensor table", read_only=True)
        self.layout = build_layout(self.cfg)
        self.E = self.layout.n_elements
        self.dt_ns = self.cfg.dt_ns
        self.model = StructureStage(self.cfg, self.layout)
        self.limits = self.gate_limits("force_npm", "moment_nmpm", "acceleration_mps2", "displacement_m")
        self._passed = gates.loads_key(self.limits)
        self._last_f: np.ndarray | None = None   # last plausible load row (E, 6)
        s = qos.stream(self.mode)
        self.guard = StampGuard(FORCE_TOPIC, self.future_tolerance_s)
        self.sub_forces = self.stream_subscription(PointCloud2, FORCE_TOPIC, self._on_forces, s,
                                                   item="forces")
        self.pub_motion = self.stream_publisher(PointCloud2, MOTION_TOPIC, s)
        self.pub_sensors = self.create_publisher(PointCloud2, SENSORS_TOPIC, s)
        self.pub_nodes = self.create_publisher(PointCloud2, NODES_TOPIC, s)
        self.acc = [(s_.id, self.create_publisher(Imu, sensor_topic(s_.kind, s_.id, predicted=True), s), k)
                    for k, s_ in enumerate(self.layout.sensors) if s_.kind == "accelerometer"]
        self.gnss = [(s_.id, self.create_publisher(PointStamped, sensor_topic(s_.kind, s_.id, predicted=True),
                                                   s), k)
                     for k, s_ in enumerate(self.layout.sensors) if s_.kind == "gnss"]
        self._latched()
        self.expected_k: int | None = None   # step the next block should start at
        self._gap_k: int | None = None       # step of the last gap still flagged
        self._rows: list[np.ndarray] = []
        self._rows_t0 = 0
        self.blocks = 0
        n_motion_readers = 2 if self.cfg.aero.mode == "nonlinear" else 1

        def ready() -> bool:
            need = n_motion_readers if self.mode == "lockstep" else 0
            return (self.sub_forces.get_publisher_count() >= 1
                    and self.pub_motion.get_subscription_count() >= need)

        self.readiness = Readiness(self, ready)
        self.health.ok("model", f"{self.model.n_modes} modes, {self.E} elements, {len(self.layout.sensors)} "
                       f"sensors; {self.cfg.aero.mode} aero; wave loads not modelled")

    def _diag_tick(self) -> None:
        """Live mode: the sample -> prediction age over the last 60 s as diagnostics item ``latency``."""
        now = time.monotonic()
        while self._ages and self._ages[0][0] < now - LATENCY_WINDOW_S:
            self._ages.popleft()
        if self.mode == "live" and self._ages:
            a = 1e3 * np.array([x for _t, x in self._ages])
            p50, p99, mx = (float(np.median(a)), float(np.percentile(a, 99)), float(a.max()))
            if self._floor is not None:
                floor_ms, src = 3e3 * self._floor.p99_s(now), "measured: 3 x p99 wake-up lateness"
            else:
                floor_ms, src = 1e3 * self.latency_floor_s, "configured"
            thr = floor_ms + 1e3 * self.latency_warn_s
            vals = {"p50_ms": round(p50, 3), "p99_ms": round(p99, 3), "max_ms": round(mx, 3),
                    "samples": int(a.size), "floor_ms": round(floor_ms, 3), "threshold_ms": round(thr, 3)}
            text = (f"sample -> prediction age over the last {a.size} samples: p50 {p50:.1f} ms, "
                    f"p99 {p99:.1f} ms (machine floor {floor_ms:.1f} ms, {src})")
            if p99 > thr:
                # a stable message: the numbers are in the values, the WARN is logged once per episode
                self.health.fault("latency", "p99 sample -> prediction age above the machine floor + "
                                  "latency_warn_s (values: p99_ms, threshold_ms)", vals)
            else:
                self.health.ok("latency", text, vals)
        elif self.mode == "live" and self.health.level("latency") not in ("OK", ""):
            self.health.ok("latency", "statistics restarted after a gap in the input (warming up)")
        super()._diag_tick()

    def close(self) -> None:
        """Stop the floor-measuring thread (called by the runtime before the node is destroyed)."""
        if self._floor is not None:
            self._floor.stop()

    def _latched(self) -> None:
        L = self.layout
        desc_json = description(self.cfg, L)
        desc = self.create_publisher(String, DESCRIPTION_TOPIC, qos.LATCHED)
        desc.publish(msgs.json_string(desc_json))
        fm = tf_static.frame_messages(L)
        self._keep = [desc]
        for typ, topic, m in ((TransformStamped, FRAMES_BRIDGE_TOPIC, fm["bridge"]),
                              (PoseArray, FRAMES_NODES_TOPIC, fm["nodes"]),
                              (PoseArray, FRAMES_SENSORS_TOPIC, fm["sensors"]),
                              (PoseArray, FRAMES_ANEMOMETERS_TOPIC, fm["anemometers"])):
            pub = self.create_publisher(typ, topic, qos.LATCHED)
            pub.publish(m)
            self._keep.append(pub)
        if tf_static.tf2_msgs_available():  # all static frames in one TFMessage, as tf2 does
            pub = self.create_publisher(schemas.message_class(tf_static.TF_MESSAGE_TYPE), TF_STATIC_TOPIC,
                                        qos.LATCHED)
            frames = tf_static.static_transforms(description=desc_json, **fm)
            pub.publish(tf_static.encode(frames))
            self._keep.append(pub)

    def _publish_sensors(self, rows: np.ndarray, t0: int) -> None:
        """Batched sensor table. Lockstep with one-step force messages (non-linear mode): rows are gathered
        into blocks of ``twin.block_size`` (the per-step loop then costs one message less per step); live
        mode publishes every step at once (latency)."""
        if self.mode == "live" or rows.shape[0] > 1 or not self.gather:
            self.pub_sensors.publish(msgs.table_to_cloud(rows, msgs.TABLES[SENSORS_TOPIC].fields, t0,
                                                         "bridge"))
            return
        if not self._rows:
            self._rows_t0 = t0
        self._rows.append(rows[0])
        if len(self._rows) >= self.cfg.block_size or (t0 // self.dt_ns + 1) % self.cfg.block_size == 0:
            self.pub_sensors.publish(msgs.table_to_cloud(np.array(self._rows),
                                                         msgs.TABLES[SENSORS_TOPIC].fields, self._rows_t0,
                                                         "bridge"))
            self._rows = []

    def _gate(self, F: np.ndarray, t0: int, passed: tuple | None = None) -> np.ndarray:
        """Rows of ``F`` beyond the load gate replaced by the last plausible row (zero before the first).
        ``passed``: the producer's verdict in the composed mode (``msgs.LocalTable.passed``); the gate is not
        run again when aero_forces passed the table under this node's limits."""
        if passed is not None and passed == self._passed:
            self._last_f = F[-1]  # a read-only table: kept without a copy
            return F
        v = gates.loads(F, self.limits)
        if not v.all_ok:
            F = gates.hold_last(F, v.ok, self._last_f if self._last_f is not None else np.zeros(F.shape[1:]))
            self.health.drop("forces", FORCE_TOPIC, t0, f"implausible: {v.reason}; {v.n_bad} row(s) not "
                             "integrated, the last plausible load held instead", "range", {"rows": v.n_bad})
        self._last_f = F[-1] if not F.flags.writeable else np.array(F[-1])
        return F

    def _on_forces(self, m: PointCloud2) -> None:
        t0 = msgs.ns_from_stamp(m.header.stamp)
        F = read_table(m, FORCE_TOPIC, self.E, self.health, "forces")
        if F is None or not self.guard.accept(t0, self.health, "forces", self.clock_ns()):
            return
        k0 = (t0 + self.dt_ns // 2) // self.dt_ns  # the nearest step: stamps may straddle step boundaries
        if self.guard.restarted:
            self.model.reset()
            self.expected_k = None
            self._last_f = None
        missing = 0 if self.expected_k is None else int(k0 - self.expected_k)
        if missing >= 1:
            if self._rows:  # flush gathered rows before the gap
                self.pub_sensors.publish(msgs.table_to_cloud(np.array(self._rows),
                                                             msgs.TABLES[SENSORS_TOPIC].fields, self._rows_t0,
                                                             "bridge"))
                self._rows = []
            self.health.fault("gap", f"gap in {FORCE_TOPIC}: expected step {self.expected_k}, got {k0} "
                              f"({missing} steps missing); integrating on from the held state",
                              {"steps_missing": missing})
            self._gap_k = k0
            # the catch-up after a gap (an upstream restart) is not the pipeline's latency: the statistics
            # restart and leave out LATENCY_WARMUP_S of output, as at start-up
            self._ages.clear()
            self._first_out = None
        else:
            if self.health.level("forces") != "OK":
                self.health.ok("forces", "receiving")
            if self._gap_k is not None and (k0 - self._gap_k) * self.dt_ns >= GAP_CLEAR_S * 1e9:
                # a past gap is forgotten once the stream has been contiguous for GAP_CLEAR_S of its own time
                self.health.ok("gap", f"no gap for {GAP_CLEAR_S:g} s of stream time (last one before step "
                               f"{self._gap_k})")
                self._gap_k = None
        self.expected_k = k0 + F.shape[0]
        F = self._gate(F, t0, getattr(m, "passed", None))
        out = self.model.step(F)
        if out is None:
            self.health.fault("state", f"non-finite state at step {k0}: reset to rest", error=True)
            self.model.reset()
            return
        v = gates.responses(out.sensors, self.limits)
        if not v.all_ok:
            self.health.fault("state", f"implausible prediction at step {k0}: {v.reason}: not published, "
                              "state reset to rest", error=True)
            self.model.reset()
            return
        n = F.shape[0]
        t_last = t0 + (n - 1) * self.dt_ns
        if self.mode == "lockstep" or self.cfg.aero.mode == "nonlinear":
            # motion first: the critical path of the non-linear loop and the lockstep completion signal
            publish_table(self.pub_motion, MOTION_TOPIC, out.motion[None], t_last, "bridge", owned=True)
            self._publish_sensors(out.sensors, t0)
        else:  # live linear: the prediction first (latency); motion only for observers
            self._publish_sensors(out.sensors, t0)
            publish_table(self.pub_motion, MOTION_TOPIC, out.motion[None], t_last, "bridge", owned=True)
        if self.mode == "live":  # age of the block's newest sample when its prediction went out
            mono = time.monotonic()
            self._first_out = self._first_out or mono
            if mono - self._first_out >= LATENCY_WARMUP_S:
                self._ages.append((mono, self.get_clock().now().nanoseconds * 1e-9 - t_last * 1e-9))
        self.blocks += 1
        if self.nodes_every and self.blocks % self.nodes_every == 0:
            self.pub_nodes.publish(msgs.table_to_cloud(out.nodes, msgs.TABLES[NODES_TOPIC].fields, t0,
                                                       "bridge"))
        if self.per_sample:
            for k in range(n):
                t = t0 + k * self.dt_ns
                if round(t / self.dt_ns) % self.per_sample_every:
                    continue
                for sid, pub, j in self.acc:
                    pub.publish(msgs.imu_from_accel(out.sensor_accel_local[k, j], t, sid))
                for _sid, pub, j in self.gnss:
                    pub.publish(msgs.point_stamped(out.sensors[k, j, 3:6], t, "bridge"))
        self.output_resumed()


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: StructureNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
