"""modal_tracker node: rolling-window operational modal analysis of live or replayed accelerations.

A thin adapter over :class:`skewwind_ros.identification.tracker.ModalTracker` (docs/identification.md
"Tracking"). Input (parameter ``input``): ``measured`` (default), the per-sensor accelerometer topics
``/skewwind/accelerometer/<id>`` (sensor_msgs/Imu in the sensors' axes, e.g. those ``skewwind import``
writes; the sensors: parameter ``sensors`` or the twin bridge's accelerometers); or ``predicted``, the
structure node's batched table ``/skewwind/predicted/sensors`` (PointCloud2, Gs axes, one message per step
or lockstep block: a callback carries every sensor's samples). The anemometer topics
``/skewwind/anemometer/<id>`` of the twin bridge give the windows' wind tag. Publishes per closed window
(stream time):

* ``/skewwind/modal/modes`` (std_msgs/String, JSON): the window's modes (f, zeta, uncertainties, shape), each
  with its pairing with the model's modes (MAC, frequency error) and its track id, the window's mean wind;
* ``/skewwind/modal/tracks`` (std_msgs/String, JSON): every track's frequency and damping versus window,
  its reference and drift events;
* ``/skewwind/modal/drift`` (diagnostic_msgs/DiagnosticArray): one status per track seen in this window,
  WARN while it drifts beyond its uncertainty, OK otherwise;

and on /diagnostics the items ``input`` (bad samples dropped and named), ``window`` (the last window's
outcome; its diagnostics), ``drift``, ``worker`` (a window skipped because the OMA fell behind), ``wind``
(a window that went without all its wind after waiting ``wind_wait_s`` for it, or anemometer samples that
came after every window of their time: named and counted; OK again with the next window that has all its
wind) and ``stream`` (the samples taken in). The windows wait for the wind from the first one when the twin
bridge has anemometers (:class:`~skewwind_ros.identification.tracker.ModalTracker`, ``wind``).

Ingestion costs no Python code per message: an Imu subscription is serialized (``raw=True``) and its
callback is the list's own ``append``; every ``flush_period_s`` the buffered messages are read at once from
their CDR bytes (:func:`imu_rows`, one :func:`numpy.frombuffer` per message length), their stamps checked
(:func:`guard_batch`, vectorised :class:`~skewwind_ros.nodes.stamps.StampGuard`) and pushed into the tracker's
preallocated window buffer; the ``stream`` item counts the samples taken in. The OMA of a closed window runs
in a worker thread (never in a callback), its result is published from the timer.
"""

from __future__ import annotations

import os
import queue
import sys
import threading
import traceback

import numpy as np
from rclpy.serialization import deserialize_message

from skewwind_ros import msgs
from skewwind_ros.contract import (
    MODAL_DRIFT_TOPIC,
    MODAL_MODES_TOPIC,
    MODAL_TRACKS_TOPIC,
    SENSORS_TOPIC,
    sensor_topic,
)
from skewwind_ros.dashboard.cdr import stamped_rows
from skewwind_ros.identification.tracker import ModalTracker, ReferenceModes, TrackerConfig
from skewwind_ros.msgs import DiagnosticArray, Imu, PointCloud2, String, Vector3Stamped, qos
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard, read_table
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.structure.sensors import SensorSet
from skewwind_ros.twin import build_layout
from skewwind_ros.twin.structure_stage import modal_of

_AXES = "xyz"
#: windows waiting for the worker beyond which the oldest is skipped (and named)
MAX_PENDING = 3


# ------------------------------------------------------------------------ batched Imu ingestion (CDR)
def imu_rows(datas: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Stamps and linear accelerations of many serialized ``sensor_msgs/Imu`` at once (no message objects).

    Parameters
    ----------
    datas : list of bytes
        CDR of each message (rclpy ``raw=True``), in arrival order.

    Returns
    -------
    t_ns : (m,) int64
        Header stamps [ns].
    acc : (m, 3) float
        ``linear_acceleration`` [m/s^2].
    cov : (m, 3) float
        The diagonal of ``linear_acceleration_covariance`` (< 0: the axis is not measured).
    bad : (k,) int
        Indices of messages this reader cannot read in place (another encapsulation, an inconsistent
        length or frame id, a nanosecond field >= 1e9): their rows are zeros, the caller deserializes them.

    The reader is :func:`skewwind_ros.dashboard.cdr.stamped_rows` (one :func:`numpy.frombuffer` per message
    length; a topic's frame id, hence its length, is normally constant).
    """
    t_ns, acc, cov, _frame, bad = stamped_rows(datas, "sensor_msgs/msg/Imu")
    return t_ns, acc, cov, bad


def guard_batch(guard: StampGuard, t_ns: np.ndarray, health, item: str, now_ns: int | None) -> np.ndarray:
    """:meth:`StampGuard.accept` of every stamp of ``t_ns`` (arrival order): the accepted ones' mask.

    Vectorised when the stamps rise and none leads the later of the node clock and its predecessor by more
    than the guard's tolerance (a stream in order); otherwise stamp by stamp (each problem named)."""
    if len(t_ns) == 0:
        return np.zeros(0, bool)
    last = guard.last
    prev = np.concatenate([[last if last is not None else t_ns[0] - 1], t_ns[:-1]])
    ref = np.maximum(prev, now_ns or 0)
    if last is None:
        ref[0] = now_ns or 0
    if np.all(t_ns > prev) and not np.any((ref > 0) & (t_ns - ref > guard.future_ns)):
        guard.last, guard.restarted = int(t_ns[-1]), False
        return np.ones(len(t_ns), bool)
    return np.array([guard.accept(int(t), health, item, now_ns) for t in t_ns], bool)


class ModalTrackerNode(TwinNode):
    """Accelerations -> identified modes, their pairing with the model, tracks and drift."""

    def __init__(self, stop=None, name: str = "modal_tracker", **kw):
        super().__init__(name, stop, **kw)
        p = {k: param(self, k, d, **o) for k, d, o in _PARAMS}
        nice = param(self, "niceness", "CPU priority offset of this process (the OMA must not delay the "
                     "twin's nodes on a small machine)", range=(0, 19), read_only=True)
        if nice:
            try:
                os.nice(nice)
            except OSError:
                pass

        layout = build_layout(self.cfg)
        sensors = [s.strip() for s in p["sensors"].split(",") if s.strip()] or \
            [s.id for s in layout.sensors if s.kind == "accelerometer"]
        self.input = p["input"]
        rows = {s.id: k for k, s in enumerate(layout.sensors) if s.kind == "accelerometer"}
        if self.input == "predicted" and any(s not in rows for s in sensors):
            raise ValueError(f"{name}: input 'predicted': sensor(s) {[s for s in sensors if s not in rows]} "
                             f"are not accelerometers of the twin bridge ({sorted(rows)})")
        #: predicted input: the sensors' items in the table, the table's width, its row step [ns]
        self._table_items = np.array([rows.get(s, -1) for s in sensors])
        self._table_width, self._table_dt_ns = len(layout.sensors), self.cfg.dt_ns
        axes = p["axes"]
        if not axes or any(a not in _AXES for a in axes) or len(set(axes)) != len(axes):
            raise ValueError(f"{name}: parameter 'axes': {axes!r} must be distinct letters of 'xyz'")
        self.sensors, self.axes = sensors, [_AXES.index(a) for a in axes]
        channels = [f"{s}/{a}" for s in sensors for a in axes]
        fs = p["sample_rate_hz"] or 1.0 / self.cfg.dt
        if self.input == "predicted" and abs(fs * self.cfg.dt - 1.0) > 1e-9:
            raise ValueError(f"{name}: input 'predicted': the table's rows are the twin's steps "
                             f"({1.0 / self.cfg.dt:g} Hz); sample_rate_hz {fs:g} differs")
        modal = None
        if p["pair_with_model"] or not (p["window_s"] and p["f_min_hz"] and p["f_max_hz"]):
            modal = modal_of(self.cfg)
        self.tcfg = self._tracker_config(p, modal, fs)
        ref = self._reference(modal, layout, sensors, axes, self.input == "predicted") \
            if p["pair_with_model"] else None
        self.tracker = ModalTracker(channels, fs, self.tcfg, ref, wind=bool(layout.anemometers))
        self.get_logger().info(f"tracking {len(channels)} channels at {fs:g} Hz: windows of "
                               f"{self.tcfg.window_s:g} s every {self.tcfg.hop_s:g} s, band "
                               f"{self.tcfg.f_min_hz:.4g}..{self.tcfg.f_max_hz:.4g} Hz, decimation "
                               f"{self.tracker.q}"
                               + ("" if ref is None else f", {len(ref.f_hz)} model modes"))
        s = qos.stream(self.mode)
        self.pub_modes = self.create_publisher(String, MODAL_MODES_TOPIC, s)
        self.pub_tracks = self.create_publisher(String, MODAL_TRACKS_TOPIC, s)
        self.pub_drift = self.create_publisher(DiagnosticArray, MODAL_DRIFT_TOPIC, s)
        self._wind: list[tuple[float, np.ndarray]] = []
        self.a_max = self.gate_limits("acceleration_mps2").acceleration_mps2
        self._subscribe(sensors, layout)
        #: samples (messages) accepted per sensor, and messages the in-place reader had to deserialize
        self.received = np.zeros(len(sensors), np.int64)
        self.deserialized = 0
        self.windows_published = self.windows_skipped = 0
        self._late_reported = self._late_wind_reported = 0
        self._todo: queue.Queue = queue.Queue()
        self._done: queue.Queue = queue.Queue()
        self._worker = threading.Thread(target=self._work, name="modal_tracker_oma", daemon=True)
        self._worker.start()
        self.health.ok("window", f"waiting for the first window ({self.tcfg.window_s:g} s of stream)")
        self._timer = self.create_timer(p["flush_period_s"], self._flush, clock=self._steady)

    def _tracker_config(self, p: dict, modal, fs: float) -> TrackerConfig:
        """The tracker's settings from the parameters; 0 = the rule from the model (window, hop, band)."""
        kw_cfg = {k: p[k] for k in ("late_s", "max_order", "max_toeplitz_rows", "segments", "drift_k",
                                    "drift_min_rel_f", "confirm_windows", "wind_wait_s")}
        f1 = float(modal.freqs_hz[0]) if modal is not None else None
        if p["window_s"]:
            kw_cfg.update(window_s=p["window_s"], hop_s=p["hop_s"] or p["window_s"] / 6)
        else:
            kw_cfg["window_s"], kw_cfg["hop_s"] = TrackerConfig.window_rule(1.0 / f1)
            if p["hop_s"]:
                kw_cfg["hop_s"] = p["hop_s"]
        kw_cfg["f_min_hz"] = p["f_min_hz"] or 0.5 * f1
        kw_cfg["f_max_hz"] = p["f_max_hz"] or min(0.4 * fs, 1.2 * float(modal.freqs_hz[-1]))
        return TrackerConfig(**kw_cfg)

    def _subscribe(self, sensors: list[str], layout) -> None:
        """The input subscriptions (module docstring) and their buffers."""
        sq = qos.sensor(self.mode)
        self.subs = []
        # per sensor: serialized messages (the executor's callback is the list's own append: no Python
        # frame, no message object per sample) and, in the composed mode's in-process hand-off, messages
        self._raw: list[list[bytes]] = [[] for _ in sensors]
        self._objs: list[list[Imu]] = [[] for _ in sensors]
        self._stamp_guards = []
        self._tables: list[PointCloud2] = []
        self._table_guard = StampGuard(SENSORS_TOPIC, self.future_tolerance_s)
        if self.input == "predicted":  # one message carries every sensor's samples of a step or block
            self.subs.append(self.stream_subscription(PointCloud2, SENSORS_TOPIC, self._tables.append,
                                                      qos.stream(self.mode), item="input"))
        for j, sid in enumerate(sensors):
            topic = sensor_topic("accelerometer", sid)
            self._stamp_guards.append(StampGuard(topic, self.future_tolerance_s))
            if self.input == "predicted":
                continue
            if self._intra is not None and self._intra.handles(topic):
                self.subs.append(self.stream_subscription(Imu, topic, self._objs[j].append, sq, item="input"))
            else:
                self.subs.append(self.create_subscription(Imu, topic, self._raw[j].append, sq, raw=True))
        for a in layout.anemometers:
            topic = sensor_topic("anemometer", a.id)
            guard = StampGuard(topic, self.future_tolerance_s)
            self.subs.append(self.stream_subscription(Vector3Stamped, topic, self._wind_cb(guard), sq,
                                                      item="input"))

    # ------------------------------------------------------------------------------------------- model
    def _reference(self, modal, layout, sensors, axes, in_gs: bool) -> ReferenceModes | None:
        """The model's modes at the channels (each sensor's own axes, or Gs for the predicted table; dry
        frequencies of the twin bridge)."""

        ids = set(sensors)
        sens = [s for s in layout.bridge.sensors if s.id in ids]
        if not sens:
            self.health.fault("model", "no sensor of the twin bridge among the tracked sensors: modes are "
                              "not paired with the model")
            return None
        ss = SensorSet(modal, sens)
        S = ss.S_Gs if in_gs else ss.S  # (n_s, 3, nm) per unit q in Gs / in each sensor's axes
        ax = [_AXES.index(a) for a in axes]
        phi = S[:, ax, :].reshape(len(sens) * len(ax), -1)
        chans = [f"{s.id}/{a}" for s in sens for a in axes]
        labels = [f"mode {k + 1} ({c})" for k, c in enumerate(modal.classes)]
        self.health.ok("model", f"{modal.n_modes} model modes at {len(sens)} sensors")
        return ReferenceModes(np.asarray(modal.freqs_hz, float), phi, chans, np.asarray(modal.zeta, float),
                              labels)

    # --------------------------------------------------------------------------------------- callbacks
    def _take(self, j: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sensor ``j``'s messages since the last flush: (t_ns, acc (m, 3), cov diagonal (m, 3))."""
        raw, objs = self._raw[j], self._objs[j]
        datas, objs_now = raw[:], objs[:]
        del raw[:len(datas)], objs[:len(objs_now)]  # callbacks run in this thread: nothing lost between
        t_ns, acc, cov, bad = imu_rows(datas)
        if len(bad):  # deserialized by rclpy in their place (the arrival order is the stamp check's)
            self.deserialized += len(bad)
            keep = np.ones(len(datas), bool)
            for k in bad:
                try:
                    m = deserialize_message(datas[k], Imu)
                    t_ns[k], acc[k] = msgs.ns_from_stamp(m.header.stamp), msgs.accel_from_imu(m)
                    cov[k] = np.asarray(m.linear_acceleration_covariance)[[0, 4, 8]]
                except Exception as exc:  # noqa: BLE001 - bytes no reader can read: dropped, named
                    keep[k] = False
                    self.health.drop("input", self._stamp_guards[j].topic, None, f"unreadable Imu message "
                                     f"({type(exc).__name__}: {exc})", "layout")
            t_ns, acc, cov = t_ns[keep], acc[keep], cov[keep]
        if objs_now:
            t_ns = np.concatenate([t_ns, [msgs.ns_from_stamp(m.header.stamp) for m in objs_now]])
            acc = np.vstack([acc, [msgs.accel_from_imu(m) for m in objs_now]])
            cov = np.vstack([cov, [np.asarray(m.linear_acceleration_covariance)[[0, 4, 8]]
                                   for m in objs_now]])
        return t_ns, acc, cov

    def _take_tables(self, now: int | None) -> tuple[np.ndarray, np.ndarray]:
        """The predicted sensor tables since the last flush (layout checked, stamps guarded, each problem
        named): row times [ns] (m,) and the tracked sensors' accelerations (m, n_sensors, 3) in Gs."""
        msgs_now, self._tables[:] = self._tables[:], []
        t_all, a_all = [], []
        for m in msgs_now:
            tab = read_table(m, SENSORS_TOPIC, self._table_width, self.health, "input")
            t0 = msgs.ns_from_stamp(m.header.stamp)
            if tab is None or not self._table_guard.accept(t0, self.health, "input", now):
                continue
            t_all.append(t0 + self._table_dt_ns * np.arange(tab.shape[0], dtype=np.int64))
            a_all.append(tab[:, self._table_items, :3])
        if not t_all:
            return np.zeros(0, np.int64), np.zeros((0, len(self.sensors), 3))
        return np.concatenate(t_all), np.concatenate(a_all)

    def samples_in(self) -> int:
        """Samples accepted so far plus those received and not yet handed to the tracker."""
        waiting = sum(map(len, self._raw)) + sum(map(len, self._objs))
        rows = sum(int(m.height) for m in self._tables) * len(self.sensors)
        return int(self.received.sum()) + waiting + rows

    def _ingest(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every sensor's new samples, checked (stamps, finiteness, the gate: each problem named): sample
        times [s], sensor indices, values on the tracked axes (NaN = a gap)."""
        now = self.clock_ns()
        ts, js, vs = [], [], []
        tables = self._take_tables(now) if self.input == "predicted" else None
        for j in range(len(self.sensors)):
            g = self._stamp_guards[j]
            if tables is not None:
                t_ns, acc = tables[0], tables[1][:, j]
                cov = np.zeros_like(acc)
            else:
                t_ns, acc, cov = self._take(j)
                ok = guard_batch(g, t_ns, self.health, "input", now)
                t_ns, acc, cov = t_ns[ok], acc[ok], cov[ok]
            if not len(t_ns):
                continue
            a, c = acc[:, self.axes], cov[:, self.axes]
            a = np.where(c < 0, np.nan, a)  # an axis the sensor does not measure
            nan = ~np.all(np.isfinite(a), axis=1) & np.all(c >= 0, axis=1)
            for k in np.flatnonzero(nan):
                self.health.drop("input", g.topic, int(t_ns[k]), "non-finite acceleration (kept as a gap)",
                                 "nan")
            big = np.abs(np.where(np.isfinite(a), a, 0.0)) > self.a_max
            for k in np.flatnonzero(big.any(axis=1) & ~nan):
                self.health.drop("input", g.topic, int(t_ns[k]), f"|acceleration| beyond the gate "
                                 f"{self.a_max:g} m/s^2 (kept as a gap)", "range")
            a = np.where(big, np.nan, a)
            self.received[j] += len(t_ns)
            ts.append(t_ns * 1e-9)
            js.append(np.full(len(t_ns), j))
            vs.append(a)
        if not ts:
            return np.zeros(0), np.zeros(0, int), np.zeros((0, len(self.axes)))
        return np.concatenate(ts), np.concatenate(js), np.vstack(vs)

    def _wind_cb(self, guard: StampGuard):
        def cb(m: Vector3Stamped) -> None:
            t_ns = msgs.ns_from_stamp(m.header.stamp)
            if guard.accept(t_ns, self.health, "input", self.clock_ns()):
                self._wind.append((t_ns * 1e-9, msgs.vector3_from_msg(m)))
        return cb

    # ---------------------------------------------------------------------------------- buffer + worker
    def _flush(self) -> None:
        wind, self._wind = self._wind, []
        closed = []
        if wind:
            closed += self.tracker.push_wind([w[0] for w in wind], np.array([w[1] for w in wind]))
        t, j, vals = self._ingest()
        if len(t):
            closed += self._push_rows(t, j, vals, len(self.axes))
            self.health.ok("stream", f"{int(self.received.sum())} samples from {len(self.sensors)} sensors",
                           {"samples": int(self.received.sum()), "deserialized": self.deserialized})
        for w in closed:
            if self._todo.qsize() >= MAX_PENDING:
                old = self._todo.get_nowait()
                self.windows_skipped += 1
                self.health.fault("worker", f"window {old.index} skipped: the OMA falls behind the stream",
                                  {"skipped": self.health.counts.get("worker", 0) + 1})
            self._todo.put(w)
        while True:
            try:
                res = self._done.get_nowait()
            except queue.Empty:
                break
            self._publish(res)

    def _push_rows(self, t, j, vals, na):
        """The flush's samples of every sensor as rows of one stamp each (NaN where a sensor has none), one
        push: every sensor's samples are in before a window closes."""
        tu, inv = np.unique(t, return_inverse=True)
        Y = np.full((len(tu), self.tracker.c), np.nan)
        Y[inv[:, None], j[:, None] * na + np.arange(na)[None, :]] = vals
        return self.tracker.push(tu, Y)

    def _work(self) -> None:
        while True:
            w = self._todo.get()
            if w is None:
                return
            try:  # the tracks are the worker's: their snapshot travels with the result
                res = self.tracker.analyse(w)
                seen = [(tr.id, tr.status, dict(tr.history[-1]), tr.f_ref, tr.zeta_ref, tr.model_index,
                         len(tr.history), len(tr.events)) for tr in self.tracker.tracks
                        if tr.history and tr.history[-1]["window"] == res.index]
                self._done.put((res, self.tracker.tracks_dict(), seen))
            except Exception as exc:  # noqa: BLE001 - a bug in one window must not end the tracking

                print(traceback.format_exc(), file=sys.stderr, flush=True)
                self._done.put(exc)

    def _publish(self, out) -> None:
        if isinstance(out, Exception):
            self.health.fault("window", f"window dropped: error in the OMA: {type(out).__name__}: {out}",
                              error=True)
            return
        res, tracks, seen = out
        self.windows_published += 1
        t_ns = max(0, int(round(res.t_end_s * 1e9)))
        self.pub_modes.publish(msgs.json_string(res.to_dict()))
        self.pub_tracks.publish(msgs.json_string(tracks))
        statuses = []
        for tid, status, last, f_ref, zeta_ref, model, n_win, n_ev in seen:
            lv = msgs.WARN if status == "drifting" else msgs.OK
            statuses.append(msgs.diagnostic_status(
                f"skewwind/modal/track{tid}", lv, f"{status}: f {last['f_hz']:.5g} Hz (reference "
                f"{f_ref:.5g} Hz), zeta {last['zeta']:.3g}",
                {"f_hz": last["f_hz"], "f_ref_hz": f_ref, "zeta": last["zeta"], "zeta_ref": zeta_ref,
                 "model_mode": -1 if model is None else model, "windows": n_win, "events": n_ev},
                hardware_id=self.get_name()))
        self.pub_drift.publish(msgs.diagnostic_array(statuses, t_ns))
        vals = {"window": res.index, "modes": len(res.modes), "channels": len(res.channels),
                "compute_s": round(res.compute_s, 3), "late_samples": self.tracker.late_samples}
        if self.tracker.late_samples > self._late_reported:
            self.health.fault("input", f"{self.tracker.late_samples} samples arrived after their window had "
                              "closed (dropped, counted): raise late_s",
                              {"late_samples": self.tracker.late_samples})
            self._late_reported = self.tracker.late_samples
        if res.modes:
            self.health.ok("window", f"window {res.index} ({res.t_start_s:.1f}..{res.t_end_s:.1f} s): "
                           f"{len(res.modes)} modes, {sum(p is not None for p in res.pairs)} paired", vals)
        else:
            self.health.fault("window", f"window {res.index}: no mode: " + "; ".join(res.diagnostics[-3:]),
                              vals)
        self._report_wind(res)
        drifting = [x[0] for x in seen if x[1] == "drifting"]
        if drifting:
            self.health.fault("drift", f"track(s) {drifting} moved beyond their uncertainty",
                              {"drifting": len(drifting)})
        elif self.health.level("drift") not in ("", "OK"):
            self.health.ok("drift", "no track drifting")
        self.output_resumed()

    def _report_wind(self, res) -> None:
        """Item ``wind`` (module docstring) after the window ``res``."""
        tr = self.tracker
        vals = {"window": res.index, "windows_short_of_wind": tr.windows_short_of_wind,
                "late_wind_samples": tr.late_wind_samples}
        if tr.late_wind_samples > self._late_wind_reported:
            self._late_wind_reported = tr.late_wind_samples
            self.health.fault("wind", f"{tr.late_wind_samples} anemometer samples came after every window of "
                              "their time had gone (dropped, counted): raise wind_wait_s", vals)
        elif res.wind_note:
            self.health.fault("wind", f"window {res.index}: {res.wind_note}", vals)
        elif tr.wind_expected and self.health.level("wind") not in ("", "OK"):
            self.health.ok("wind", f"window {res.index}: tagged with all its wind", vals)

    def close(self) -> None:
        """Stop the worker (called by the runtime before the node is destroyed)."""
        self._todo.put(None)
        self._worker.join(timeout=5.0)


#: (name, description, declare options) of the node's own parameters (defaults:
#: config/nodes/modal_tracker.yaml)
_PARAMS = (
    ("input", "measured: the per-sensor Imu topics (sensor axes); predicted: the structure node's batched "
     "sensor table (Gs axes; one message per step or block)", {"choices": ("measured", "predicted"),
                                                              "read_only": True}),
    ("sensors", "accelerometer ids, comma-separated ('' = the twin bridge's accelerometers)",
     {"read_only": True}),
    ("axes", "sensor axes tracked, letters of 'xyz'", {"read_only": True}),
    ("sample_rate_hz", "sample rate of the accelerometer topics (0 = the twin config's)",
     {"unit": "Hz", "range": (0.0, 1e4), "read_only": True}),
    ("window_s", "window length (0 = 18 first periods of the model, TrackerConfig.window_rule)",
     {"unit": "s", "range": (0.0, 1e6), "read_only": True}),
    ("hop_s", "hop between windows (0 = a sixth of the window)", {"unit": "s", "range": (0.0, 1e6),
                                                                   "read_only": True}),
    ("late_s", "a window closes this long after its end (stream time)", {"unit": "s", "range": (0.0, 600.0),
                                                                          "read_only": True}),
    ("wind_wait_s", "a closed window waits at most this long for its wind (stream time; 0 = a hop)",
     {"unit": "s", "range": (0.0, 3600.0), "read_only": True}),
    ("f_min_hz", "lower end of the band (0 = half the model's first frequency)",
     {"unit": "Hz", "range": (0.0, 1e3), "read_only": True}),
    ("f_max_hz", "upper end of the band (0 = 1.2 x the model's highest, at most 0.4 x the rate)",
     {"unit": "Hz", "range": (0.0, 1e3), "read_only": True}),
    ("max_order", "largest SSI model order", {"range": (2, 400), "read_only": True}),
    ("max_toeplitz_rows", "cap on channels x block rows (the cost of a window)",
     {"range": (10, 10000), "read_only": True}),
    ("segments", "segments per window for the uncertainty", {"range": (0, 20), "read_only": True}),
    ("drift_k", "drift when a mode moves more than this many combined standard uncertainties",
     {"range": (0.5, 100.0), "read_only": True}),
    ("drift_min_rel_f", "... and more than this relative frequency change", {"range": (0.0, 1.0),
                                                                             "read_only": True}),
    ("confirm_windows", "drifting windows that re-base a track on its new value",
     {"range": (1, 100), "read_only": True}),
    ("pair_with_model", "pair the modes with the twin bridge's model modes", {"read_only": True}),
    ("flush_period_s", "period of handing buffered samples to the tracker and publishing results",
     {"unit": "s", "range": (0.01, 10.0), "read_only": True}),
)


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: ModalTrackerNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
