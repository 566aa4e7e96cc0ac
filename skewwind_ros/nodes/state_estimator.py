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
  ``nis_window_s`` is outside its chi-square band, clearing by itself), ``state`` (a reset: no estimate,
  never NaN) and ``input`` (dropped messages).

Samples are put on the model's time grid (stamps rounded to the nearest ``dt``); a grid row is processed
once every live channel has it, or ``late_s`` of stream time after it (then what is missing is missing).
When the anemometers' mean wind over ``wind_window_s`` moves more than ``wind_tolerance_mps`` or
``wind_tolerance_deg`` from the model's, the model (aeroelastic terms, load model, Riccati solution) is
rebuilt in a worker thread and swapped in with the state kept.
"""

from __future__ import annotations

from collections import deque
import sys
import threading

import numpy as np

from skewwind_ros import msgs
from skewwind_ros.contract import ESTIMATED_NODES_TOPIC, ESTIMATED_SENSORS_TOPIC, TABLES, sensor_topic
from skewwind_ros.estimation import SteadyStateFilter
from skewwind_ros.estimation.build import base_load_model, model_factory
from skewwind_ros.estimation.model import make_sensor, twin_parts
from skewwind_ros.estimation.stream import StreamingEstimator
from skewwind_ros.msgs import Imu, PointCloud2, PointStamped, Vector3Stamped, qos
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import StructureStage, build_layout
from skewwind_ros.twin.wind_stage import storm_of

_KIND_MSG = {"accelerometer": Imu, "gnss": PointStamped}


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
        self._build_lock = threading.Lock()
        self._built: tuple | None = None
        self._building = False
        model, kf, self.model_wind = self._build(self.cfg)
        lim = self.gate_limits("acceleration_mps2", "displacement_m")
        gate = [lim.acceleration_mps2 if c.kind == "accelerometer" else lim.displacement_m
                for c in model.channels]
        n_win = max(2, int(round(p["nis_window_s"] / self.cfg.dt)))
        self.est = StreamingEstimator(model, int(round(p["dead_after_s"] / self.cfg.dt)), n_win,
                                      p["nis_confidence"], p["mean_tau_s"], gate, kf=kf,
                                      nis_tolerance=p["nis_tolerance"])
        self._outputs(model)
        self.col = {(s.id, a): j for j, (s, a) in enumerate((s, a) for s in self.sensors for a in range(3))}
        self._rows: dict[int, np.ndarray] = {}
        self._last_k: int | None = None
        self._newest_k: int | None = None
        self._wind: deque = deque()
        self._lock = threading.Lock()
        st = qos.stream(self.mode)
        self.pub_sensors = self.create_publisher(PointCloud2, ESTIMATED_SENSORS_TOPIC, st)
        self.pub_nodes = self.create_publisher(PointCloud2, ESTIMATED_NODES_TOPIC, st)
        sq = qos.sensor(self.mode)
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
        self.health.ok("sensors", f"{len(self.sensors)} sensors ({len(model.channels)} channels) live")
        self.get_logger().info(f"estimating {model.n} states from {len(model.channels)} channels at "
                               f"{1 / self.cfg.dt:g} Hz; {len(self.virtual)} virtual sensors")
        self._timer = self.create_timer(p["flush_period_s"], self._flush, clock=self._steady)

    # ------------------------------------------------------------------------------------------- model
    def _build(self, cfg):
        """(model, solved filter, (U, direction_from_deg)) at the mean wind of ``cfg`` (seconds: a
        Riccati solution)."""
        L = self.layout
        parts = twin_parts(StructureStage(cfg, L))
        make = model_factory(parts, base_load_model(parts, storm_of(cfg, L)), self.sensors, cfg.dt,
                             self.noise)
        model = make(1.0)
        kf = SteadyStateFilter(model)
        U, d = cfg.wind.get("U"), cfg.wind.get("direction_from_deg")
        self.health.ok("model", f"mean wind {U} m/s from {d} deg: {model.nm} modes, Riccati solved",
                       {"U_mps": U, "warnings": len(kf.warnings)})
        for w in kf.warnings:
            self.health.fault("model", w)
        return model, kf, (float(cfg.wind.get("U", 0.0)), float(cfg.wind.get("direction_from_deg", 0.0)))

    def _outputs(self, model) -> None:
        kf = self.est.kf
        acc = model.rows(self.virtual, "acceleration", "Gs").reshape(-1, 3, model.n)
        dis = model.rows(self.virtual, "displacement", "Gs").reshape(-1, 3, model.n)
        self.rows_v = np.concatenate([acc, dis], axis=1).reshape(-1, model.n)  # per sensor: a x3, d x3
        self.std_v = kf.std(self.rows_v).reshape(-1, 6)
        self.rows_n = model.node_rows("displacement")
        self.std_n = kf.std(self.rows_n).reshape(-1, 6)

    def _maybe_rebuild(self) -> None:
        with self._lock:
            w = list(self._wind)
        if self._building or len(w) < 10:
            return
        t = np.array([x[0] for x in w])
        if t[-1] - t[0] < 0.5 * self.p["wind_window_s"]:
            return
        v = np.array([x[1] for x in w]).mean(axis=0)
        U = float(np.hypot(v[0], v[1]))
        if U < 0.1:
            return
        d_from = float(np.degrees(np.arctan2(-v[0], -v[1])) % 360.0)
        dU = abs(U - self.model_wind[0])
        dd = abs((d_from - self.model_wind[1] + 180.0) % 360.0 - 180.0)
        if dU <= self.p["wind_tolerance_mps"] and dd <= self.p["wind_tolerance_deg"]:
            return
        self._building = True
        cfg = self.cfg.replace(wind={**self.cfg.wind, "U": round(U, 2),
                                     "direction_from_deg": round(d_from, 1)})

        def work() -> None:
            try:
                built = self._build(cfg)
            except Exception as exc:  # noqa: BLE001 - a failed rebuild keeps the running model
                self.health.fault("model", f"re-solve at U = {U:.1f} m/s from {d_from:.0f} deg failed "
                                  f"(model kept): {type(exc).__name__}: {exc}")
                built = None
            with self._build_lock:
                self._built, self._building = built, False

        threading.Thread(target=work, name="state_estimator_model", daemon=True).start()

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
        with self._build_lock:
            built, self._built = self._built, None
        if built is not None:
            self.est.set_model(built[0], built[1])
            self.model_wind = built[2]
            self._outputs(built[0])
        self._maybe_rebuild()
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
        if not out:
            return
        X = np.array([x for _k, x in out])
        est = (X @ self.rows_v.T).reshape(len(out), -1, 6)
        sd = np.broadcast_to(self.std_v, est.shape)
        table = np.concatenate([est, sd], axis=-1)
        if np.all(np.isfinite(table)):
            fields = TABLES[ESTIMATED_SENSORS_TOPIC].fields
            self.pub_sensors.publish(msgs.table_to_cloud(table, fields, out[0][0] * self.dt_ns, "bridge"))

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
            self.health.fault("innovation", f"innovations {what} than the model says (NIS {st.nis_sum:.0f} "
                              f"outside [{st.nis_band[0]:.0f}, {st.nis_band[1]:.0f}] over "
                              f"{self.p['nis_window_s']:g} s): the model and the data disagree", vals)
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
)


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: StateEstimatorNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
