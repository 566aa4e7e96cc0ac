"""state_estimator node: the Kalman filter of skewwind_ros.estimation on live or replayed sensor topics.

A thin adapter over :class:`skewwind_ros.estimation.stream.StreamingEstimator` (docs/estimation.md).
Subscribes the measured ``/skewwind/accelerometer/<id>`` (sensor_msgs/Imu, dynamic acceleration in the
sensor's axes) and ``/skewwind/gnss/<id>`` (PointStamped in ``bridge``) topics of the twin bridge's sensors
(parameter ``sensors``), and its anemometers (the mean wind of the model). Publishes, every
``flush_period_s`` of wall time, for the samples completed since the last flush:

* ``/skewwind/estimated/sensors`` (PointCloud2 table, rows = samples, items = the virtual sensors): dynamic
  acceleration and displacement in Gs and the standard deviation of each;
* ``/skewwind/estimated/nodes`` (PointCloud2 table, one row: the latest sample, every ``nodes_every``
  samples): dynamic displacement and rotation at every girder node in Gs with their standard deviations;
* /diagnostics items ``model`` (mean wind of the model, re-solves), ``sensors`` (dead channels named: the
  filter runs on the others), ``innovation`` (WARN while the normalised innovation squared over the last
  ``nis_window_s`` is outside its chi-square band, naming the worst sensor(s), clearing by itself), ``state``
  (a reset: no estimate, never NaN) and ``input`` (dropped messages, and samples dropped from a full backlog
  while no gain is ready).

Samples are put on the model's time grid (stamps rounded to the nearest ``dt``); a grid row is processed
once every live channel has it, or ``late_s`` of stream time after it (then what is missing is missing).
The model (aeroelastic terms, load model, discretisation, Riccati solution: 5-70 s on the default bridge
on a loaded machine) is prepared in a solver process (:mod:`skewwind_ros.estimation.background`: scipy's
Riccati solver holds the GIL, a thread would stop the executor too): the node comes up at once, WARNs
``model`` "preparing the filter" with the stage, the seconds so far and the samples waiting, keeps the
samples that arrive meanwhile (up to ``MAX_WAITING_S`` of stream; beyond, the oldest are dropped and counted
on ``input``) and estimates them all once the gain is ready. When the anemometers' mean wind over
``wind_window_s`` moves more than ``wind_tolerance_mps`` or ``wind_tolerance_deg`` from the model's, the
model is prepared again in the background while the old gain keeps estimating, and swapped in between two
samples with the state kept (a failed re-solve keeps the model and is not retried until the wind moves
again). A dead channel's gain (the Riccati solution without it) comes from a solver process too; the
all-channel gain with zero innovations on it stands in until then.
"""

from __future__ import annotations

from collections import deque
import sys
import threading

import numpy as np

from skewwind_ros import msgs
from skewwind_ros.contract import ESTIMATED_NODES_TOPIC, ESTIMATED_SENSORS_TOPIC, TABLES, sensor_topic
from skewwind_ros.estimation.background import BackgroundCall
from skewwind_ros.estimation.build import PreparedFilter, prepare_filter
from skewwind_ros.estimation.kalman import solve_gain
from skewwind_ros.estimation.model import make_sensor
from skewwind_ros.estimation.stream import StreamingEstimator
from skewwind_ros.msgs import Imu, PointCloud2, PointStamped, Vector3Stamped, qos
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import StructureStage, build_layout
from skewwind_ros.twin.wind_stage import storm_of

_KIND_MSG = {"accelerometer": Imu, "gnss": PointStamped}
#: Stream time of samples that may wait for the filter (its first gain, or a row missing a channel) [s];
#: beyond it the oldest is dropped and counted on ``input`` (12,000 rows of 39 floats at 20 Hz: 3.7 MB).
MAX_WAITING_S = 600.0


def _virtual(bridge, spec: str, measured: list) -> list:
    """Virtual sensors: ``id@s_m[@y@z]`` comma-separated ('' = the measured sensors) [m]."""
    if not spec.strip():
        return [make_sensor(bridge, s.id, "displacement", s.s_m, s.offset_Ls, "Gs") for s in measured]
    out = []
    for item in (x.strip() for x in spec.split(",") if x.strip()):
        parts = item.split("@")
        try:
            vals = [float(v) for v in parts[1:]]
        except ValueError:
            raise ValueError(f"virtual_sensors: {item!r}: expected id@s_m[@y_m@z_m]") from None
        if len(vals) not in (1, 3):
            raise ValueError(f"virtual_sensors: {item!r}: expected id@s_m[@y_m@z_m]")
        off = (0.0, *vals[1:]) if len(vals) == 3 else (0.0, 0.0, 0.0)
        out.append(make_sensor(bridge, parts[0], "displacement", vals[0], off, "Gs"))
    return out


class StateEstimatorNode(TwinNode):
    """Measured accelerations and GNSS -> estimated response everywhere, with its standard deviation."""

    def __init__(self, stop=None, name: str = "state_estimator", **kw):
        super().__init__(name, stop, **kw)
        p = {k: param(self, k, d, **o) for k, d, o in _PARAMS}
        self.p = p
        self.layout = build_layout(self.cfg)
        br = self.layout.bridge
        want = [s.strip() for s in p["sensors"].split(",") if s.strip()]
        self.sensors = [s for s in br.sensors if s.kind in _KIND_MSG and (not want or s.id in want)]
        missing = sorted(set(want) - {s.id for s in self.sensors})
        if missing or not self.sensors:
            raise ValueError(f"{name}: parameter 'sensors': {missing or want} are not accelerometers or GNSS "
                             f"receivers of bridge {br.id}")
        self.virtual = _virtual(br, p["virtual_sensors"], [s for s in br.sensors if s.kind in _KIND_MSG])
        self.noise = {"accelerometer": p["noise_acceleration_mps2"], "gnss": p["noise_gnss_m"]}
        self.dt_ns = self.cfg.dt_ns
        lim = self.gate_limits("acceleration_mps2", "displacement_m")
        self._gate = [lim.acceleration_mps2 if s.kind == "accelerometer" else lim.displacement_m
                      for s in self.sensors for _a in range(3)]
        self.est: StreamingEstimator | None = None  # until the first gain is ready (solver process)
        self.model_wind: tuple | None = None
        self._solver: BackgroundCall | None = None
        self._solving_for: tuple = ()
        self._failed_wind: tuple | None = None
        self._gain_solver: BackgroundCall | None = None
        self._gain_requests: list = []
        self._gain_for: tuple = ()
        self.col = {(s.id, a): j for j, (s, a) in enumerate((s, a) for s in self.sensors for a in range(3))}
        self._rows: dict[int, np.ndarray] = {}
        self._max_waiting = int(round(MAX_WAITING_S / self.cfg.dt))
        self._last_k: int | None = None
        self._newest_k: int | None = None
        self._wind: deque = deque()
        self._lock = threading.Lock()
        self._start_solve(self.cfg)
        st = qos.stream(self.mode)
        self.pub_sensors = self.create_publisher(PointCloud2, ESTIMATED_SENSORS_TOPIC, st)
        self.pub_nodes = self.create_publisher(PointCloud2, ESTIMATED_NODES_TOPIC, st)
        sq = qos.sensor(self.mode, p["sensor_qos"])
        self.subs = []
        for s in self.sensors:
            topic = sensor_topic(s.kind, s.id)
            guard = StampGuard(topic, self.future_tolerance_s)
            self.subs.append(self.stream_subscription(_KIND_MSG[s.kind], topic, self._sample_cb(s, guard),
                                                      sq, item="input"))
        for a in self.layout.anemometers:
            topic = sensor_topic("anemometer", a.id)
            guard = StampGuard(topic, self.future_tolerance_s)
            self.subs.append(self.stream_subscription(Vector3Stamped, topic, self._wind_cb(guard), sq,
                                                      item="input"))
        self._n_done = 0
        self.health.ok("sensors", f"{len(self.sensors)} sensors ({len(self.col)} channels) live")
        self._report_preparing()
        self._timer = self.create_timer(p["flush_period_s"], self._flush, clock=self._steady)

    # ------------------------------------------------------------------------------------------- model
    def _start_solve(self, cfg) -> None:
        """Build the model at the mean wind of ``cfg`` and solve its filter in a solver process
        (:class:`~skewwind_ros.estimation.background.BackgroundCall`): the executor goes on meanwhile."""
        self._solving_for = (float(cfg.wind.get("U", 0.0)), float(cfg.wind.get("direction_from_deg", 0.0)))
        self._solver = BackgroundCall(prepare_filter, cfg, self.layout, self.sensors, self.virtual,
                                      self.noise, StructureStage, storm_of, name="state_estimator_solver")

    def _poll_solver(self) -> None:
        s = self._solver
        if s is None or not s.poll():
            return
        self._solver = None
        U, d = self._solving_for
        if s.error is not None:
            if self.est is None:  # no filter at all: a real, lasting error (no retry loop)
                self.health.fault("model", f"preparing the filter at U = {U} m/s from {d} deg failed: "
                                  f"{s.error}; no estimates", {"preparing": False}, error=True)
            else:
                self._failed_wind = (U, d)
                self.health.fault("model", f"re-solve at U = {U:.1f} m/s from {d:.0f} deg failed (model "
                                  f"kept): {s.error}")
            return
        self._swap(s.result, s.seconds)

    def _poll_gains(self) -> None:
        """The gain without the dead channels: solved in a solver process too (the estimator meanwhile uses
        the all-channel gain with zero innovations on them), added when it comes, for the model it was
        asked for (a model swapped in meanwhile asks again)."""
        s = self._gain_solver
        if s is not None:
            if not s.poll():
                return
            self._gain_solver = None
            live, model = self._gain_for
            if s.error is not None:
                self.health.fault("sensors", f"the gain without the dead channel(s) could not be solved "
                                  f"({s.error}): zero innovations on them go on")
            else:
                self.est.add_gain(live, s.result, model)
        while self._gain_requests and self._gain_solver is None:
            live, model = self._gain_requests.pop(0)
            if model is self.est.model and self.est.kf.cached_gain(live) is None:
                self._gain_for = (live, model)
                self._gain_solver = BackgroundCall(solve_gain, model, self.est.kf.keep[live],
                                                   name="state_estimator_gain")

    def _swap(self, prep: PreparedFilter, seconds: float) -> None:
        """Use a prepared filter from now on, all of it at once (between two samples: the executor is the
        only thread that processes samples)."""
        first = self.est is None
        if first:
            n_win = max(2, int(round(self.p["nis_window_s"] / self.cfg.dt)))
            self.est = StreamingEstimator(prep.model, int(round(self.p["dead_after_s"] / self.cfg.dt)), n_win,
                                          self.p["nis_confidence"], self.p["mean_tau_s"], self._gate,
                                          kf=prep.kf, nis_tolerance=self.p["nis_tolerance"],
                                          request_gain=lambda live: self._gain_requests.append(
                                              (live, self.est.model)))
        else:
            self.est.set_model(prep.model, prep.kf)
        self.rows_v, self.std_v, self.rows_n, self.std_n = prep.rows_v, prep.std_v, prep.rows_n, prep.std_n
        self.model_wind = prep.wind
        self._failed_wind = None
        U, d = prep.wind
        self.health.ok("model", f"mean wind {U} m/s from {d} deg: {prep.model.nm} modes, Riccati solved "
                       f"in {seconds:.1f} s (solver process)",
                       {"U_mps": U, "warnings": len(prep.kf.warnings), "prepared_s": round(seconds, 2),
                        "preparing": False})
        for w in prep.kf.warnings:
            self.health.fault("model", w)
        if first:
            m = prep.model
            self.get_logger().info(f"estimating {m.n} states from {len(m.channels)} channels at "
                                   f"{1 / self.cfg.dt:g} Hz ({len(self.virtual)} virtual sensors), "
                                   f"{len(self._rows)} waiting samples")

    def _report_preparing(self) -> None:
        """No gain yet: WARN on ``model`` with the stage, the time so far and the samples waiting."""
        s = self._solver
        if s is None:
            return
        U, d = self._solving_for
        with self._lock:
            n = len(self._rows)
        self.health.fault("model", f"preparing the filter (mean wind {U} m/s from {d} deg): {s.stage}, "
                          f"{s.elapsed_s:.1f} s so far; {n} samples waiting (estimated once the gain is "
                          "ready)",
                          {"preparing": True, "elapsed_s": round(s.elapsed_s, 1), "waiting": n})

    def _report_resolving(self) -> None:
        s = self._solver
        if s is None or self.health.level("model") != "OK":
            return
        (U0, d0), (U, d) = self.model_wind, self._solving_for
        self.health.ok("model", f"mean wind {U0} m/s from {d0} deg (estimating); re-solving for {U} m/s "
                       f"from {d} deg in the background: {s.stage}, {s.elapsed_s:.1f} s so far",
                       {"U_mps": U0, "preparing": True, "elapsed_s": round(s.elapsed_s, 1)})

    def _moved(self, U: float, d_from: float, ref: tuple | None) -> bool:
        if ref is None:
            return True
        dd = abs((d_from - ref[1] + 180.0) % 360.0 - 180.0)
        return abs(U - ref[0]) > self.p["wind_tolerance_mps"] or dd > self.p["wind_tolerance_deg"]

    def _maybe_rebuild(self) -> None:
        with self._lock:
            w = list(self._wind)
        if self._solver is not None or len(w) < 10:
            return
        t = np.array([x[0] for x in w])
        if t[-1] - t[0] < 0.5 * self.p["wind_window_s"]:
            return
        v = np.array([x[1] for x in w]).mean(axis=0)
        U = float(np.hypot(v[0], v[1]))
        if U < 0.1:
            return
        d_from = float(np.degrees(np.arctan2(-v[0], -v[1])) % 360.0)
        if not self._moved(U, d_from, self.model_wind) or not self._moved(U, d_from, self._failed_wind):
            return  # within tolerance of the model, or of a re-solve that failed there
        self._start_solve(self.cfg.replace(wind={**self.cfg.wind, "U": round(U, 2),
                                                 "direction_from_deg": round(d_from, 1)}))

    def close(self) -> None:
        """Stop a running solver process (called by the runtime before the node is destroyed)."""
        for s in (self._solver, self._gain_solver):
            if s is not None:
                s.close()

    # --------------------------------------------------------------------------------------- callbacks
    def _sample_cb(self, s, guard: StampGuard):
        def cb(m) -> None:
            t_ns = msgs.ns_from_stamp(m.header.stamp)
            if not guard.accept(t_ns, self.health, "input", self.clock_ns()):
                return
            if s.kind == "accelerometer":
                v = msgs.accel_from_imu(m)
                cov = np.asarray(m.linear_acceleration_covariance)[[0, 4, 8]]
                v = np.where(cov < 0, np.nan, v)
            else:
                if m.header.frame_id not in ("bridge", ""):
                    self.health.drop("input", guard.topic, t_ns, f"frame {m.header.frame_id!r} (expected "
                                     "'bridge')", "frame")
                    return
                v = msgs.point_from_msg(m)
            k = int(round(t_ns / self.dt_ns))
            with self._lock:
                if self._last_k is not None and k <= self._last_k:
                    self.health.drop("input", guard.topic, t_ns, "arrived after its sample was processed "
                                     "(raise late_s)", "late")
                    return
                row = self._rows.get(k)
                if row is None:
                    row = self._rows[k] = np.full(len(self.col), np.nan)
                    if len(self._rows) > self._max_waiting:  # bounded: the oldest goes, counted and named
                        k_old = min(self._rows)
                        del self._rows[k_old]
                        self.health.drop("input", guard.topic, k_old * self.dt_ns, "more than "
                                         f"{MAX_WAITING_S:g} s of samples waiting for the filter: the oldest "
                                         "sample dropped", "backlog")
                for a in range(3):
                    row[self.col[(s.id, a)]] = v[a]
                self._newest_k = k if self._newest_k is None else max(self._newest_k, k)
        return cb

    def _wind_cb(self, guard: StampGuard):
        def cb(m: Vector3Stamped) -> None:
            t_ns = msgs.ns_from_stamp(m.header.stamp)
            if guard.accept(t_ns, self.health, "input", self.clock_ns()):
                v = msgs.vector3_from_msg(m)
                if np.all(np.isfinite(v)):
                    with self._lock:
                        self._wind.append((t_ns * 1e-9, v))
                        while self._wind and self._wind[-1][0] - self._wind[0][0] > self.p["wind_window_s"]:
                            self._wind.popleft()
        return cb

    # ----------------------------------------------------------------------------------------- flush
    def _ready_rows(self) -> list[tuple[int, np.ndarray]]:
        late = int(round(self.p["late_s"] * 1e9 / self.dt_ns))
        live = ~self.est.dead
        with self._lock:
            out = []
            for k in sorted(self._rows):
                row = self._rows[k]
                old = self._newest_k is not None and k <= self._newest_k - late
                if old or np.isfinite(row[live]).all():
                    out.append((k, self._rows.pop(k)))
                else:
                    break
            if out:
                self._last_k = out[-1][0]
        return out

    def _flush(self) -> None:
        self._poll_solver()
        if self.est is None:  # no gain yet: the samples wait (bounded, counted), the model item says so
            self._report_preparing()
            return
        self._poll_gains()
        self._maybe_rebuild()
        self._report_resolving()
        rows = self._ready_rows()
        if not rows:
            return
        out, k0, st = [], None, None
        prev = rows[0][0] - 1 if self._n_done == 0 else None
        for k, y in rows:
            if prev is not None and k - prev > 1:  # a gap of the stream: predict through it (bounded)
                for _ in range(min(k - prev - 1, int(self.p["max_gap_s"] / self.cfg.dt))):
                    self.est.step(np.full(y.size, np.nan))
            prev = k
            x, st = self.est.step(y)
            self._n_done += 1
            if x is None:
                self.health.fault("state", f"state reset at {k * self.dt_ns * 1e-9:.3f} s: {st.reset} "
                                  "(no estimate published for this sample)", error=True)
                continue
            if k0 is None:
                k0 = k
            out.append((k, x))
            if self._n_done % self.p["nodes_every"] == 0:
                self._publish_nodes(k, x)
        self._publish_sensors(out)
        self._report(st)
        self.output_resumed()

    def _publish_sensors(self, out) -> None:
        """One table per run of consecutive samples (a table has one stamp, its rows one ``dt`` apart: a gap
        or a reset inside a flush starts a new table)."""
        if not out:
            return
        ks = np.array([k for k, _x in out])
        X = np.array([x for _k, x in out])
        est = (X @ self.rows_v.T).reshape(len(out), -1, 6)
        table = np.concatenate([est, np.broadcast_to(self.std_v, est.shape)], axis=-1)
        fields = TABLES[ESTIMATED_SENSORS_TOPIC].fields
        for run in np.split(np.arange(len(out)), np.flatnonzero(np.diff(ks) != 1) + 1):
            if np.all(np.isfinite(table[run])):
                self.pub_sensors.publish(msgs.table_to_cloud(table[run], fields, int(ks[run[0]]) * self.dt_ns,
                                                             "bridge"))

    def _publish_nodes(self, k: int, x: np.ndarray) -> None:
        u = (self.rows_n @ x).reshape(-1, 6)
        table = np.concatenate([u, self.std_n], axis=-1)[None]
        if np.all(np.isfinite(table)):
            fields = TABLES[ESTIMATED_NODES_TOPIC].fields
            self.pub_nodes.publish(msgs.table_to_cloud(table, fields, k * self.dt_ns, "bridge"))

    def _report(self, st) -> None:
        if st is None:
            return
        if st.dead:
            self.health.fault("sensors", f"dead channel(s) {', '.join(st.dead)} (no valid sample for "
                              f"{self.p['dead_after_s']:g} s): estimating from the others",
                              {"dead": len(st.dead)})
        elif self.health.level("sensors") not in ("", "OK"):
            self.health.ok("sensors", "every channel live")
        vals = {"nis_window_sum": round(st.nis_sum, 2), "band_lo": round(st.nis_band[0], 2),
                "band_hi": round(st.nis_band[1], 2)}
        if st.nis_level in ("high", "low"):
            what = "larger" if st.nis_level == "high" else "smaller"
            worst = ", ".join(f"{sid} ({r:.3g})" for sid, r in st.nis_sensors)
            vals["worst_sensor"] = st.nis_sensors[0][0] if st.nis_sensors else ""
            self.health.fault("innovation", f"innovations {what} than the model says (NIS {st.nis_sum:.0f} "
                              f"outside [{st.nis_band[0]:.0f}, {st.nis_band[1]:.0f}] over "
                              f"{self.p['nis_window_s']:g} s): the model and the data disagree; worst "
                              f"sensor(s), NIS per degree of freedom (1 = as the model says): {worst}", vals)
        elif st.nis_level == "ok" and self.health.level("innovation") not in ("", "OK"):
            self.health.ok("innovation", "innovations within their chi-square band", vals)
        if self.health.level("state") not in ("", "OK") and st.ok:
            self.health.ok("state", "estimating")


#: (name, description, declare options) of the node's own parameters (defaults:
#: config/nodes/state_estimator.yaml)
_PARAMS = (
    ("sensors", "measured sensor ids, comma-separated ('' = every accelerometer and GNSS of the bridge)",
     {"read_only": True}),
    ("virtual_sensors", "virtual sensors id@s_m[@y_m@z_m], comma-separated ('' = the measured ones)",
     {"read_only": True}),
    ("noise_acceleration_mps2", "accelerometer noise std", {"unit": "m/s^2", "range": (1e-9, 10.0),
                                                            "read_only": True}),
    ("noise_gnss_m", "GNSS noise std", {"unit": "m", "range": (1e-9, 10.0), "read_only": True}),
    ("late_s", "a grid row is processed this long after it (stream time) if a live channel is missing",
     {"unit": "s", "range": (0.0, 60.0), "read_only": True}),
    ("dead_after_s", "a channel without valid samples this long is dead (and live again after as many "
     "good ones)", {"unit": "s", "range": (0.05, 3600.0), "read_only": True}),
    ("max_gap_s", "a stream gap longer than this is not predicted through", {"unit": "s",
                                                                              "range": (0.0, 3600.0),
                                                                              "read_only": True}),
    ("mean_tau_s", "time constant of the running mean removed from every channel (0: none)",
     {"unit": "s", "range": (0.0, 1e6), "read_only": True}),
    ("nis_window_s", "sliding window of the innovation test", {"unit": "s", "range": (0.1, 1e5),
                                                                "read_only": True}),
    ("nis_confidence", "two-sided confidence of its chi-square band", {"range": (0.5, 0.999999),
                                                                        "read_only": True}),
    ("nis_tolerance", "model error tolerated: the window's NIS per degree of freedom must also leave "
     "[1 / (1 + tol), 1 + tol]", {"range": (0.0, 100.0), "read_only": True}),
    ("nodes_every", "publish the girder-node table every this many samples", {"range": (1, 100000),
                                                                              "read_only": True}),
    ("wind_window_s", "window of the anemometers' mean wind", {"unit": "s", "range": (1.0, 86400.0),
                                                                "read_only": True}),
    ("wind_tolerance_mps", "re-solve the model when the mean speed moves more than this",
     {"unit": "m/s", "range": (0.0, 100.0), "read_only": True}),
    ("wind_tolerance_deg", "... or the mean direction more than this", {"unit": "deg", "range": (0.0, 180.0),
                                                                         "read_only": True}),
    ("flush_period_s", "wall period of processing the completed samples and publishing",
     {"unit": "s", "range": (0.01, 10.0), "read_only": True}),
    ("sensor_qos", "QoS of the measured input in live mode", {"choices": ("sensor_data", "reliable"),
                                                               "read_only": True}),
)


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: StateEstimatorNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
