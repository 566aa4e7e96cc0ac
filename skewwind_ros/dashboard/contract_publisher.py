"""Publishes the contract topics (docs/topics.md) with prescribed values: the test, benchmark and demo source.

``python -m skewwind_ros.dashboard.contract_publisher --spec JSON`` where the JSON spec holds (all optional)::

    {"bridge_id": "b1", "gs_azimuth_deg": 30.0, "rate_hz": 10, "duration_s": 60,
     "wind": {"A1": [3, 4, 0]},            # mean ENU velocity [m/s] per anemometer
     "turb_mps": 0.5,                     # +-turb alternating on the along-mean-wind component
     "accel": {"S1": 0.01},               # predicted accel: +-amplitude alternating on x, y, z [m/s^2]
     "measured_accel": {"S1": 0.02},
     "gnss": {"S1": 0.1},                 # predicted displacement amplitude [m]
     "flutter": [{"after_s": 0, "level": 0, "margin": 2.2, "U_cr_mps": 55, "U_mean_mps": 25,
                  "direction_from_deg": 217, "message": "ok"}],
     "flutter_hz": 1.0,
     "polar": {"n": 36, "U0": 60, "U1": 20},  # U_cr_3d = U0 + U1 cos(beta_G), U_cr_2d = 1.1 U_cr_3d
     "nan_wind_once": "A1",               # one NaN sample on that anemometer (rejection test) ...
     "nan_wind_tick": 3,                  # ... at this tick (sample index) or the first one after it
                                          #     at which the anemometer topic has a subscriber
     "table_block": 5,                    # also publish the batched tables, 5 rows per message
     "per_sample": true,                  # false: only the tables (the twin's default)
     "sensor_yaw_deg": 0.0,               # sensor axes rotated about z in the bridge frame
     "health": [{"after_s": 1, "name": "skewwind/structure/step", "level": 2, "message": "slow"}],
     "estimated": {"S1": 0.012},          # state_estimator table: accel +-amp on each sensor axis (as the
     "estimated_std": 0.004,              # predicted one) with this std, every 5 samples, items = the
                                          # response sensors in description order (its default layout)
     "trend": {...}}                      # a measured-trend document (latched, once; docs/topics.md)

A flutter step or health item with ``"after_file": PATH`` starts only once that file exists too (a test moves
the publisher on when it has seen the previous step, not after a wall-clock time).

Stamps are wall-clock time (``time.time_ns``), so a subscriber on the same machine can measure latency.
Prints ``contract_publisher: ready`` once its publishers exist.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, Vector3Stamped
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import Imu, PointCloud2
from std_msgs.msg import String

from skewwind_ros import msgs as sm
from skewwind_ros.contract import (
    BATCH_TOPIC,
    DESCRIPTION_TOPIC,
    DIAGNOSTICS_TOPIC,
    ESTIMATED_SENSORS_TOPIC,
    FLUTTER_POLAR_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    FLUTTER_TREND_TOPIC,
    SENSORS_TOPIC,
    sensor_topic,
)
from skewwind_ros.msgs import qos


def _girder_point(s_m: float, radius: float, z: float = 0.0) -> list[float]:
    """A point at arc length ``s_m`` [m] along a girder curved in plan (radius ``radius`` [m]) along Gs X,
    ``z`` [m] above it."""
    return [radius * math.sin(s_m / radius), radius * (1.0 - math.cos(s_m / radius)), z]


def _description(spec: dict) -> tuple[dict, list[list[float]], list[str]]:
    """The bridge description ``spec`` implies, the sensor axes in the bridge frame T_GsS and the response
    sensors' table order.

    A girder curved in plan (length L, radius 2 L) along Gs X, sensors spread evenly along it; sensor axes
    identity, or a rotation about z by ``sensor_yaw_deg`` (tests of the Gs -> sensor-axes conversion of the
    batched tables).
    """
    length = float(spec.get("length_m", 1000.0))
    radius = 2.0 * length
    s_nodes = np.linspace(0.0, length, 51)
    ids = [(sid, "anemometer", 8.0) for sid in spec.get("wind", {})]
    ids += [(sid, "accelerometer", 0.0) for sid in spec.get("accel", {})]
    ids += [(sid, "gnss", 4.0) for sid in spec.get("gnss", {}) if sid not in spec.get("accel", {})]
    sensors = [{"id": sid, "kind": kind,
                "position_m": _girder_point((k + 0.5) * length / len(ids), radius, z)}
               for k, (sid, kind, z) in enumerate(ids)]
    yaw = math.radians(float(spec.get("sensor_yaw_deg", 0.0)))
    T_GsS = [[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]]
    for sen in sensors:
        sen["axes_in_bridge"] = T_GsS
    resp_ids = [sid for sid, kind, _ in ids if kind != "anemometer"]
    desc = {"bridge_id": spec.get("bridge_id", "b1"),
            "gs_azimuth_deg": float(spec.get("gs_azimuth_deg", 0.0)),
            "dt_s": 1.0 / float(spec.get("rate_hz", 10.0)),
            "girder_nodes_m": [_girder_point(x, radius) for x in s_nodes], "sensors": sensors,
            "anemometer_table_order": list(spec.get("wind", {})),
            "sensor_table_order": resp_ids}
    return desc, T_GsS, resp_ids


class _Script:
    """The publishers of ``spec`` on ``node`` and its two timer callbacks: :meth:`tick` (sensor samples and
    batched tables, at ``rate_hz``) and :meth:`flutter_tick` (flutter status and health, at
    ``flutter_hz``)."""

    def __init__(self, node, spec: dict, t_start: float):
        self.sm, self.spec, self.t_start = sm, spec, t_start
        desc = node.create_publisher(String, DESCRIPTION_TOPIC, qos.LATCHED)
        description, self.T_GsS, self.resp_ids = _description(spec)
        desc.publish(sm.json_string(description))
        # batched tables (the twin's default output): one message per "table_block" rows; "per_sample": false
        # publishes ONLY the tables
        self.block = int(spec.get("table_block", 0))
        self.per_sample = bool(spec.get("per_sample", True))
        self.rows: dict[str, list] = {"wind": [], "sensors": [], "t0": []}
        self.tpub_w = self.tpub_s = None
        if self.block:
            self.tpub_w = node.create_publisher(PointCloud2, BATCH_TOPIC, qos.RELIABLE)
            self.tpub_s = node.create_publisher(PointCloud2, SENSORS_TOPIC, qos.RELIABLE)
        self.gnss_ids = set(spec.get("gnss", {}))
        self.est_rows: list = []
        self.est_pub = node.create_publisher(PointCloud2, ESTIMATED_SENSORS_TOPIC, qos.RELIABLE) \
            if "estimated" in spec else None
        if "trend" in spec:
            self.trend_pub = node.create_publisher(String, FLUTTER_TREND_TOPIC, qos.LATCHED)
            self.trend_pub.publish(sm.json_string(spec["trend"]))
        if "polar" in spec:
            p = spec["polar"]
            beta = np.linspace(-np.pi, np.pi, int(p.get("n", 36)), endpoint=False)
            u3 = float(p.get("U0", 60.0)) + float(p.get("U1", 20.0)) * np.cos(beta)
            polar = node.create_publisher(PointCloud2, FLUTTER_POLAR_TOPIC, qos.LATCHED)
            polar.publish(sm.polar_cloud(beta, u3, 1.1 * u3, time.time_ns()))
        self.wind = {k: np.asarray(v, float) for k, v in spec.get("wind", {}).items()}
        self.wpub = {k: node.create_publisher(Vector3Stamped, sensor_topic("anemometer", k), qos.SENSOR)
                     for k in self.wind}
        self.apub = {k: node.create_publisher(Imu, sensor_topic("accelerometer", k, predicted=True),
                                              qos.RELIABLE) for k in spec.get("accel", {})}
        self.mpub = {k: node.create_publisher(Imu, sensor_topic("accelerometer", k), qos.SENSOR)
                     for k in spec.get("measured_accel", {})}
        self.gpub = {k: node.create_publisher(PointStamped, sensor_topic("gnss", k, predicted=True),
                                              qos.RELIABLE) for k in spec.get("gnss", {})}
        self.fpub = node.create_publisher(DiagnosticArray, FLUTTER_STATUS_TOPIC, qos.RELIABLE)
        self.hpub = node.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, qos.RELIABLE)
        self.turb = float(spec.get("turb_mps", 0.0))
        self.nan_once = spec.get("nan_wind_once")
        self.state = {"k": 0, "nan_sent": False, "health_sent": set()}

    def tick(self) -> None:
        """One sample on every sensor topic (and a batched table every ``table_block`` samples)."""
        k = self.state["k"]
        self.state["k"] += 1
        sign = 1.0 if k % 2 == 0 else -1.0
        t_ns = time.time_ns()
        w_row = self._wind_sample(k, sign, t_ns)
        if self.block:
            self._table_row(w_row, sign, t_ns)
        if self.est_pub is not None:
            self._estimated_row(sign, t_ns)
        if not self.per_sample:
            return
        sm, spec = self.sm, self.spec
        for table, pubs, make in ((spec.get("accel", {}), self.apub, sm.imu_from_accel),
                                  (spec.get("measured_accel", {}), self.mpub, sm.imu_from_accel),
                                  (spec.get("gnss", {}), self.gpub, sm.point_stamped)):
            for sid, amp in table.items():
                frame = "bridge" if make is sm.point_stamped else sid
                pubs[sid].publish(make(sign * float(amp) * np.ones(3), t_ns, frame))

    def _wind_sample(self, k: int, sign: float, t_ns: int) -> list[np.ndarray]:
        """Sample ``k`` of every anemometer [m/s, ENU]: the mean +-turb along the mean wind (NaN once if the
        spec asks); published per sample if ``per_sample``; returns the table row."""
        w_row = []
        for sid, v in self.wind.items():
            h = math.hypot(v[0], v[1])
            e = np.array([v[0] / h, v[1] / h, 0.0]) if h > 0 else np.array([1.0, 0.0, 0.0])
            vec = v + sign * self.turb * e
            # the NaN goes out at the first tick from nan_wind_tick on at which a subscriber is matched (a
            # sample published before discovery completes is lost, and the rejection never seen)
            if self.nan_once == sid and not self.state["nan_sent"] \
                    and k >= int(self.spec.get("nan_wind_tick", 3)) \
                    and (not self.per_sample or self.wpub[sid].get_subscription_count() > 0):
                vec = np.array([math.nan, 0.0, 0.0])
                self.state["nan_sent"] = True
            if self.per_sample:
                self.wpub[sid].publish(self.sm.vector3_stamped(vec, t_ns, "enu"))
            if self.block:
                w_row.append(vec)
        return w_row

    def _table_row(self, w_row: list[np.ndarray], sign: float, t_ns: int) -> None:
        """Add one row to the batched tables; publish them once ``table_block`` rows are in."""
        # predicted sensor row in Gs: accelerometers +-amp on each sensor axis (a_Gs = T_GsS a_S),
        # GNSS +-amp displacement in bridge
        spec, rows, sm = self.spec, self.rows, self.sm
        srow = []
        for sid in self.resp_ids:
            amp = float(spec.get("accel", {}).get(sid, 0.0))
            a_gs = np.asarray(self.T_GsS) @ (sign * amp * np.ones(3))
            d = np.zeros(3)
            if sid in self.gnss_ids:
                d = sign * float(spec.get("gnss", {}).get(sid, 0.0)) * np.ones(3)
            srow.append(np.concatenate([a_gs, d]))
        rows["wind"].append(w_row)
        rows["sensors"].append(srow)
        rows["t0"].append(t_ns)
        if len(rows["t0"]) != self.block:
            return
        t0 = rows["t0"][0]
        if not np.isfinite(np.asarray(rows["wind"], float)).all():
            # table_to_cloud refuses NaN (as the twin does): this block goes out per-sample only
            print("contract_publisher: wind table block with NaN not published", flush=True)
            rows["wind"] = []
        if self.wind and rows["wind"]:
            self.tpub_w.publish(sm.table_to_cloud(np.asarray(rows["wind"]), sm.TABLES[BATCH_TOPIC].fields,
                                                  t0, "enu"))
        if self.resp_ids:
            fields = sm.TABLES[SENSORS_TOPIC].fields
            self.tpub_s.publish(sm.table_to_cloud(np.asarray(rows["sensors"]), fields, t0, "bridge"))
        rows.update(wind=[], sensors=[], t0=[])

    def _estimated_row(self, sign: float, t_ns: int) -> None:
        """One row of the estimated-sensors table (accelerometers +-amp on each axis, in Gs; std
        ``estimated_std``); published every 5 rows."""
        amp = self.spec["estimated"]
        sd = float(self.spec.get("estimated_std", 0.004))
        row = []
        for sid in self.resp_ids:
            a_gs = np.asarray(self.T_GsS) @ (sign * float(amp.get(sid, 0.0)) * np.ones(3))
            row.append(np.concatenate([a_gs, np.zeros(3), sd * np.ones(6)]))
        self.est_rows.append((t_ns, row))
        if len(self.est_rows) == 5:
            table = np.asarray([r for _t, r in self.est_rows])
            self.est_pub.publish(self.sm.table_to_cloud(table, self.sm.TABLES[ESTIMATED_SENSORS_TOPIC].fields,
                                                        self.est_rows[0][0], "bridge"))
            self.est_rows = []

    def _due(self, item: dict, el: float) -> bool:
        f = item.get("after_file")
        return float(item.get("after_s", 0.0)) <= el and (not f or os.path.exists(f))

    def flutter_tick(self) -> None:
        """The latest due flutter step as a status, and every due health item."""
        sm = self.sm
        el = time.monotonic() - self.t_start
        steps = [s for s in self.spec.get("flutter", []) if self._due(s, el)]
        t_ns = time.time_ns()
        if steps:
            s = steps[-1]
            vals = {k: s[k] for k in ("margin", "U_cr_mps", "U_mean_mps", "direction_from_deg",
                                      "critical_damping_ratio", "f_cr_hz") if k in s}
            vals["applicable"] = bool(s.get("applicable", True))
            st = sm.diagnostic_status(FLUTTER_STATUS_NAME, int(s.get("level", 0)), s.get("message", ""), vals)
            self.fpub.publish(sm.diagnostic_array([st], t_ns))
        for i, h in enumerate(self.spec.get("health", [])):
            if self._due(h, el):
                st = sm.diagnostic_status(h["name"], int(h["level"]), h.get("message", ""))
                self.hpub.publish(sm.diagnostic_array([st], t_ns))
                self.state["health_sent"].add(i)


def build_node(spec: dict):
    """A node publishing ``spec`` (see module docstring); returns (node, done())."""
    rate = float(spec.get("rate_hz", 10.0))
    duration = float(spec.get("duration_s", 3600.0))
    node = Node("skewwind_contract_publisher")
    t_start = time.monotonic()
    script = _Script(node, spec, t_start)
    node.create_timer(1.0 / rate, script.tick)
    node.create_timer(1.0 / float(spec.get("flutter_hz", 1.0)), script.flutter_tick)
    script.flutter_tick()
    return node, (lambda: time.monotonic() - t_start > duration)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="{}", help="JSON spec (see module docstring)")
    a = ap.parse_args(argv)
    spec = json.loads(a.spec)

    stop = []  # SIGINT / SIGTERM end the loop (no KeyboardInterrupt traceback from inside rclpy)
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node, done = build_node(spec)
    print("contract_publisher: ready", flush=True)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        while rclpy.ok() and not done() and not stop:
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
