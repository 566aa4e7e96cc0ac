"""flutter_monitor node: the current flutter margin from the mean-wind statistics (number + diagnostics).

Subscribes ``/skewwind/wind/elements``. Publishes once per second of the data's time (sim time in lockstep):

* ``/skewwind/flutter/status`` (DiagnosticArray, one status ``skewwind/flutter``; keys in docs/topics.md),
  also
  forwarded to ``/diagnostics``;
* ``/skewwind/flutter/polar`` (latched PointCloud2: beta_G, U_cr_3d, U_cr_2d), at start-up and again when a
  parameter that changes it is set (``warn_margin`` / ``error_margin`` / ``min_speed_mps`` change only the
  levels; the polar is recomputed on ``recompute_polar:=true``).

Thresholds are parameters (validated: 0 < error_margin <= warn_margin). Bad wind tables (layout, NaN,
duplicate, out-of-order or future stamps) are dropped and named (item ``wind``); rows beyond the plausibility
gate (``gate_wind_*``, :func:`twin.gates.wind_table`) are left out of the statistics, counted and named; an
error from the physics while handling a table drops it (named); the statistics are over the sliding window
``twin.flutter.window_s`` (a past fault is forgotten after that long); non-finite statistics are never
published (``+inf`` margin means no flutter below the
solver's U_max, documented in docs/topics.md, and is sent as the string "inf").
"""

from __future__ import annotations

from dataclasses import replace
import os
import sys

from rcl_interfaces.msg import SetParametersResult
from std_msgs.msg import Float64

from skewwind_ros import msgs
from skewwind_ros.contract import (
    FLUTTER_NUMBER_TOPICS,
    FLUTTER_POLAR_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    WIND_TOPIC,
)
from skewwind_ros.msgs import DiagnosticArray, PointCloud2, qos
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.parameters import declare, param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard, read_table
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import FlutterStage, build_layout, gates

_LEVEL = {"OK": msgs.OK, "WARN": msgs.WARN, "ERROR": msgs.ERROR}


class FlutterMonitorNode(TwinNode):
    """Mean wind -> flutter margin status."""

    def __init__(self, stop=None, name: str = "flutter_monitor", **kw):
        super().__init__(name, stop, **kw)
        f = self.cfg.flutter
        self.warn = declare(self, "warn_margin", f.warn_margin, "margin below which the level is WARN",
                            range=(1.0, 100.0))
        self.error = declare(self, "error_margin", f.error_margin, "margin below which the level is ERROR",
                             range=(0.1, 100.0), check=lambda v: None if v <= self.warn else
                             f"must be <= warn_margin ({self.warn})")
        self.min_speed = declare(self, "min_speed_mps", f.min_speed_mps, "mean speed below which the "
                                 "margin is "
                                 "not applicable", unit="m/s", range=(0.0, 200.0))
        param(self, "recompute_polar", "set true to recompute and republish the U_cr polar")
        nice = param(self, "niceness", "CPU priority offset of this process (the margin solves must "
                       "not delay the sample -> prediction path on a small machine)", range=(0, 19),
                       read_only=True)
        if nice:
            try:
                os.nice(nice)
            except OSError:
                pass
        self.layout = build_layout(self.cfg)
        self.E = self.layout.n_elements
        # live: margin re-solves in a worker thread (a solve never delays the statuses or, in the composed
        # mode, the other nodes); lockstep: in the call (deterministic)
        self.stage = FlutterStage(self._cfg_now(), self.layout, background=self.mode == "live")
        s = qos.stream(self.mode)
        self.pub_status = self.create_publisher(DiagnosticArray, FLUTTER_STATUS_TOPIC, s)
        self.pub_polar = self.create_publisher(PointCloud2, FLUTTER_POLAR_TOPIC, qos.LATCHED)
        # the status's margin, U_cr and U_mean as plottable numbers (NaN = unknown is never sent)
        self.pub_numbers = {k: self.create_publisher(Float64, t, s) for k, t in FLUTTER_NUMBER_TOPICS.items()}
        self._publish_polar()
        self.limits = self.gate_limits("wind_speed_mps", "wind_vertical_mps", "wind_inclination_rad")
        self.guard = StampGuard(WIND_TOPIC, self.future_tolerance_s)
        self.sub_wind = self.stream_subscription(PointCloud2, WIND_TOPIC, self._on_wind, s, item="wind")
        self.add_on_set_parameters_callback(self._on_params)
        self.readiness = Readiness(self, lambda: self.sub_wind.get_publisher_count() >= 1)

    def _cfg_now(self):
        return self.cfg.replace(flutter=replace(self.cfg.flutter, warn_margin=self.warn,
                                                error_margin=self.error,
                                                min_speed_mps=self.min_speed))

    def _publish_polar(self) -> None:
        b, u3, u2 = self.stage.polar()
        self.pub_polar.publish(msgs.polar_cloud(b, u3, u2, max(self.get_clock().now().nanoseconds, 0)))
        self.health.ok("polar", f"U_cr polar over {len(b)} directions published")

    def _on_params(self, params) -> SetParametersResult:
        vals = {p.name: p.value for p in params}
        warn = vals.get("warn_margin", self.warn)
        err = vals.get("error_margin", self.error)
        if err > warn:
            return SetParametersResult(successful=False,
                                       reason=f"error_margin {err} must be <= warn_margin {warn}")
        self.warn, self.error = warn, err
        self.min_speed = vals.get("min_speed_mps", self.min_speed)
        self.stage.fc = self._cfg_now().flutter
        if vals.get("recompute_polar"):
            self.stage.close()
            self.stage = FlutterStage(self._cfg_now(), self.layout, background=self.mode == "live")
            self._publish_polar()
        return SetParametersResult(successful=True)

    def _on_wind(self, m: PointCloud2) -> None:
        t0 = msgs.ns_from_stamp(m.header.stamp)
        W = read_table(m, WIND_TOPIC, self.E, self.health, "wind")
        if W is None or not self.guard.accept(t0, self.health, "wind", self.clock_ns()):
            return
        v = gates.wind_table(W, self.limits)
        if not v.all_ok:
            self.health.drop("wind", WIND_TOPIC, t0, f"implausible: {v.reason}; {v.n_bad} row(s) left out of "
                             "the mean-wind statistics", "range", {"rows": v.n_bad})
        elif self.health.level("wind") not in ("", "OK"):
            self.health.ok("wind", "receiving")
        for t_ns, st in self.stage.update(t0, W, self.cfg.dt_ns, ok=v.ok):
            vals = {k: v for k, v in st.items() if k not in ("level", "message")}
            s = msgs.diagnostic_status(FLUTTER_STATUS_NAME, _LEVEL[st["level"]], st["message"], vals,
                                       hardware_id=self.layout.bridge.id)
            arr = msgs.diagnostic_array([s], t_ns)
            self.pub_status.publish(arr)
            self.health.pub.publish(arr)
            for key, pub in self.pub_numbers.items():
                if st[key] == st[key]:  # not NaN
                    pub.publish(Float64(data=float(st[key])))
            self.output_resumed()

    def close(self) -> None:
        """Stop the background solver (called by the runtime before the node is destroyed)."""
        self.stage.close()


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: FlutterMonitorNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
