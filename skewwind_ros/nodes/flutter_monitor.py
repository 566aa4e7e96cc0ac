"""flutter_monitor node: the current flutter margin from the mean-wind statistics (number + diagnostics).

Subscribes ``/skewwind/wind/elements``. Publishes once per second of the data's time (sim time in lockstep):

* ``/skewwind/flutter/status`` (DiagnosticArray, one status ``skewwind/flutter``; keys in docs/topics.md),
  also
  forwarded to ``/diagnostics``;
* ``/skewwind/flutter/polar`` (latched PointCloud2: beta_G, U_cr_3d, U_cr_2d), at start-up and again when a
  parameter that changes it is set (``warn_margin`` / ``error_margin`` / ``min_speed_mps`` change only the
  levels; the polar is recomputed on ``recompute_polar:=true``).

With ``measured_modes`` set (or by default on a two-mode section model), it also subscribes the modal
tracker's ``/skewwind/modal/modes`` (one JSON document per OMA window) and publishes after each window

* ``/skewwind/flutter/measured`` (std_msgs/Float64MultiArray, values ``twin.flutter_stage.MEASURED_FIELDS``):
  the measured U_cr with its interval beside the predicted one (``twin.MeasuredStage``, by the regression
  ``twin.flutter.measured_method``), only when there is an estimate; the numbers also join the flutter status
  (``measured_*`` values, ``measured_method`` its name);
* ``/skewwind/flutter/measured_trend`` (latched std_msgs/String JSON, after every window): the trend behind
  it, ``MeasuredMargin.to_dict()`` (windows' U, indicator and its std, fit, U_cr and interval) with
  ``U_cr_predicted_mps`` and ``direction_from_deg`` (null when unknown; never NaN);
* the ``measured`` item on ``/diagnostics``: OK while they agree or while there is no estimate yet (its reason
  in the message), WARN while measured and predicted disagree beyond their uncertainty (clears by itself:
  the history slides). A window document that cannot be used is dropped and named (item ``modal``).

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
import json
import math
import os
import sys

from rcl_interfaces.msg import SetParametersResult
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from skewwind_ros import msgs
from skewwind_ros.contract import (
    FLUTTER_MEASURED_TOPIC,
    FLUTTER_NUMBER_TOPICS,
    FLUTTER_POLAR_TOPIC,
    FLUTTER_STATUS_NAME,
    FLUTTER_STATUS_TOPIC,
    FLUTTER_TREND_TOPIC,
    MODAL_MODES_TOPIC,
    WIND_TOPIC,
)
from skewwind_ros.msgs import DiagnosticArray, PointCloud2, String, qos
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.parameters import declare, param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard, read_table
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import FlutterStage, build_layout, gates
from skewwind_ros.twin.flutter_stage import MEASURED_FIELDS, MeasuredStage
from skewwind_ros.twin.structure_stage import modal_of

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
        self._measured_setup(s)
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
            if self.measured is not None:  # the measured margin (its window history kept) on the new polar
                self.measured.stage = self.stage
                self.stage.measured = self.measured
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

    # ------------------------------------------------------------------------------ measured margin
    def _measured_setup(self, s) -> None:
        p = {k: param(self, k, d, **o) for k, d, o in _MEASURED_PARAMS}
        text = p["measured_modes"].strip()
        if text:
            try:
                modes = [int(x) for x in text.split(",") if x.strip()]
            except ValueError:
                raise ValueError(f"{self.get_name()}: parameter 'measured_modes': {text!r} must be "
                                 "comma-separated model mode indices") from None
        else:
            mm = modal_of(self.cfg)  # a two-mode section model: the coupled pair
            modes = [0, 1] if mm.source != "fe" and mm.n_modes == 2 else []
        self.measured = None
        if not modes:
            self.health.ok("measured", "off: set measured_modes (the critical mode, or the coupled pair, as "
                           "the modal tracker's model mode indices)")
            return
        self.measured = MeasuredStage(self.stage, modes, sector_deg=p["measured_sector_deg"],
                                      min_speed_mps=p["measured_min_speed_mps"],
                                      max_windows=p["measured_max_windows"],
                                      max_age_s=p["measured_max_age_s"],
                                      level=p["measured_level"], rel_tolerance=p["measured_rel_tolerance"])
        self.stage.measured = self.measured
        self.pub_measured = self.create_publisher(Float64MultiArray, FLUTTER_MEASURED_TOPIC, s)
        self.pub_trend = self.create_publisher(String, FLUTTER_TREND_TOPIC, qos.LATCHED)
        self.sub_modes = self.stream_subscription(String, MODAL_MODES_TOPIC, self._on_modes, s, item="modal")
        self.health.ok("measured", f"waiting for OMA windows (model modes {modes}, regression "
                       f"{self.measured.method}: twin.flutter.measured_method)")

    def _on_modes(self, m: String) -> None:
        try:
            doc = json.loads(m.data)
            rep = self.measured.add(doc)
        except (ValueError, TypeError) as exc:  # json.JSONDecodeError is a ValueError
            self.health.drop("modal", MODAL_MODES_TOPIC, None, f"OMA window document dropped: {exc}",
                             "invalid")
            return
        if self.health.level("modal") not in ("", "OK"):
            self.health.ok("modal", "receiving OMA windows")
        vals = {k: rep[k] for k in MEASURED_FIELDS if k in rep}
        vals["windows"] = rep["windows"]
        d = self.measured.last_direction
        U_pred = self.measured.predicted(d) if math.isfinite(d) else math.inf
        self.pub_trend.publish(msgs.json_string(_finite_or_none(
            {**self.measured.last.to_dict(), "U_cr_predicted_mps": U_pred,
             "direction_from_deg": math.degrees(d) % 360 if math.isfinite(d) else None})))
        if rep["usable"]:
            data = [float(rep[k]) for k in MEASURED_FIELDS]
            if all(math.isfinite(x) for x in data):
                msg = Float64MultiArray()
                msg.layout.dim = [MultiArrayDimension(label=",".join(MEASURED_FIELDS), size=len(data),
                                                      stride=len(data))]
                msg.data = data
                self.pub_measured.publish(msg)
        if rep["level"] == "WARN":
            self.health.fault("measured", rep["message"], vals)
        else:
            self.health.ok("measured", rep["message"], vals)

    def close(self) -> None:
        """Stop the background solver (called by the runtime before the node is destroyed)."""
        self.stage.close()


def _finite_or_none(x):
    """``x`` with every non-finite float (NaN, inf: unknown or unbounded) replaced by None, for JSON."""
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


#: (name, description, declare options) of the measured-margin parameters (defaults:
#: config/nodes/flutter_monitor.yaml)
_MEASURED_PARAMS = (
    ("measured_modes", "model modes (the modal tracker's indices) of the critical mode, or of the coupled "
     "pair, "
     "comma-separated ('' = the pair of a two-mode section model, else off)", {"read_only": True}),
    ("measured_sector_deg", "half width of the direction sector around the newest window's direction",
     {"unit": "deg", "range": (1.0, 180.0), "read_only": True}),
    ("measured_min_speed_mps", "windows below this mean speed are left out", {"unit": "m/s",
                                                                              "range": (0.0, 100.0),
                                                                              "read_only": True}),
    ("measured_max_windows", "windows kept in the sliding history",
     {"range": (5, 100000), "read_only": True}),
    ("measured_max_age_s", "windows older than this before the newest leave the history",
     {"unit": "s", "range": (60.0, 1e9), "read_only": True}),
    ("measured_level", "confidence level of the measured interval", {"range": (0.5, 0.999),
                                                                      "read_only": True}),
    ("measured_rel_tolerance", "relative band around the predicted U_cr for the agreement test",
     {"range": (0.0, 1.0), "read_only": True}),
)


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: FlutterMonitorNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
