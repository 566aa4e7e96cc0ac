"""aero_forces node: per-element wind loads in Gs from the wind field and the structure's latest motion.

Subscribes ``/skewwind/wind/elements`` (and, in non-linear mode, ``/skewwind/structure/motion``); publishes
``/skewwind/forces/elements`` (PointCloud2 table: per unit length [N/m, N m/m] in Gs, one row per sample).

* linear mode: buffeting forces only. The self-excited part lives in K_AE/C_AE inside ``structure``; this
  node never emits it (no double counting). Rows are computed for a whole block at once.
* non-linear mode: the full non-linear force at step n uses the element motion of step n-1 (the latest
  ``/skewwind/structure/motion``); one row per message, released when the previous step's motion arrived.

Fault policy: a wind table with the wrong size, fields or frame, or with NaN/inf, is dropped and named on
/diagnostics (item ``wind``); a duplicate, out-of-order or future stamp (beyond ``future_tolerance_s`` ahead
of the node clock) is dropped; rows that fail the plausibility gate (``gate_wind_*``: speed, vertical
turbulence, inclination; :func:`twin.gates.wind_table`) are replaced by the last plausible row (held; the
whole table is dropped before any plausible row), counted and named; a motion table that is wrong is dropped
and the last good motion is held (item ``motion``). An error from the physics while handling a table drops it
(named, :meth:`TwinNode.contained`). Forces that come out non-finite or beyond ``gate_force_npm`` /
``gate_moment_nmpm`` are never published: the step is skipped and an ERROR names it (item ``forces``).
"""

from __future__ import annotations

from collections import deque
import sys

import numpy as np
from rclpy.clock import Clock, ClockType

from skewwind_ros import msgs
from skewwind_ros.contract import FORCE_TOPIC, MOTION_TOPIC, WIND_TOPIC
from skewwind_ros.msgs import PointCloud2, qos
from skewwind_ros.nodes.intra import publish_table
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.stamps import StampGuard, read_table
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import LoadStage, build_layout, gates


class AeroForcesNode(TwinNode):
    """Wind field (+ motion) -> element loads."""

    def __init__(self, stop=None, name: str = "aero_forces", **kw):
        super().__init__(name, stop, **kw)
        self.layout = build_layout(self.cfg)
        self.E = self.layout.n_elements
        self.dt_ns = self.cfg.dt_ns
        self.loads = LoadStage(self.cfg, self.layout)
        self.nonlinear = self.cfg.aero.mode == "nonlinear"
        s = qos.stream(self.mode)
        self.limits = self.gate_limits("wind_speed_mps", "wind_vertical_mps", "wind_inclination_rad",
                                       "force_npm", "moment_nmpm")
        self._passed = gates.loads_key(self.limits)
        self._last_w: np.ndarray | None = None  # last plausible wind row (E, 6)
        self.pub = self.stream_publisher(PointCloud2, FORCE_TOPIC, s)
        self.guard = StampGuard(WIND_TOPIC, self.future_tolerance_s)
        self.sub_wind = self.stream_subscription(PointCloud2, WIND_TOPIC, self._on_wind, s, item="wind")
        # (step, stamp [ns], wind row (E, 6)) awaiting motion; the stamp is the wind's own (a live grid need
        # not lie on multiples of dt), the step its nearest multiple of dt
        self.pending: deque[tuple[int, int, np.ndarray]] = deque()
        self.motion = np.zeros((self.E, 12))
        self.motion_step = -1   # step of self.motion (-1: at rest)
        self.awaiting: int | None = None  # step whose motion we wait for before releasing the next row
        if self.nonlinear:
            self.mguard = StampGuard(MOTION_TOPIC, self.future_tolerance_s)
            self.sub_motion = self.stream_subscription(PointCloud2, MOTION_TOPIC, self._on_motion, s,
                                                       item="motion")
        need_motion = self.nonlinear

        def ready() -> bool:
            # matched endpoints (not the graph view): a message sent now reaches the peer
            ok = self.pub.get_subscription_count() >= 1 and self.sub_wind.get_publisher_count() >= 1
            return ok and (not need_motion or self.sub_motion.get_publisher_count() >= 1)

        self.readiness = Readiness(self, ready)
        self.gap_s = param(self, "gap_timeout_s", "non-linear: wall time waiting for the motion of a "
                             "step before holding the last motion and going on", unit="s",
                             range=(0.05, 3600.0))
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.awaiting_since = 0
        self.create_timer(0.1, self._check_late, clock=self.steady)
        self.health.ok("forces", f"{self.cfg.aero.mode} {self.cfg.aero.model}, {self.E} elements")

    def _publish(self, F: np.ndarray, t0_ns: int) -> bool:
        v = gates.loads(F, self.limits)  # NaN/inf fail it too (checked by name below)
        if not v.all_ok:
            if not np.all(np.isfinite(F)):
                self.health.fault("forces", f"non-finite force at t={t0_ns} ns: step skipped", error=True)
            else:
                self.health.fault("forces", f"implausible force at t={t0_ns} ns: {v.reason}: step skipped",
                                  {"stamp_ns": t0_ns}, error=True)
            return False
        # F is the load stage's fresh array (handed over without a copy in the composed mode), with the
        # verdict: the structure node in the same process does not gate it again
        publish_table(self.pub, FORCE_TOPIC, F, t0_ns, "bridge", owned=True, passed=self._passed)
        self.output_resumed()
        return True

    def _on_wind(self, m: PointCloud2) -> None:
        t0 = msgs.ns_from_stamp(m.header.stamp)
        W = read_table(m, WIND_TOPIC, self.E, self.health, "wind")
        if W is None or not self.guard.accept(t0, self.health, "wind", self.clock_ns()):
            return
        if self.guard.restarted:
            self.pending.clear()
            self.motion[:] = 0.0
            self.motion_step, self.awaiting = -1, None
            self._last_w = None
        if self.health.level("wind") != "OK":
            self.health.ok("wind", "receiving")
        W = self._gate(W, t0)
        if W is None:
            return
        if not self.nonlinear:
            self._publish(self.loads.forces(W), t0)
            return
        k0 = (t0 + self.dt_ns // 2) // self.dt_ns
        for i in range(W.shape[0]):
            self.pending.append((k0 + i, t0 + i * self.dt_ns, W[i]))
        self._release()

    def _gate(self, W: np.ndarray, t0: int) -> np.ndarray | None:
        """Rows of ``W`` that fail the plausibility gate replaced by the last plausible row (None: nothing
        plausible yet, table dropped)."""
        v = gates.wind_table(W, self.limits)
        if not v.all_ok:
            W = gates.hold_last(W, v.ok, self._last_w)
            if W is None:
                self.health.drop("wind", WIND_TOPIC, t0, f"implausible: {v.reason}", "range")
                return None
            self.health.drop("wind", WIND_TOPIC, t0, f"implausible: {v.reason}; {v.n_bad} row(s) replaced by "
                             "the last plausible row", "range", {"rows": v.n_bad})
        self._last_w = np.array(W[-1])
        return W

    def _release(self) -> None:
        while self.pending and self.awaiting is None:
            k, t, w = self.pending.popleft()
            try:
                F = self.loads.forces(w[None], self.motion)
            except Exception as exc:  # noqa: BLE001 - an error from the physics drops this step only
                self.health.drop("forces", WIND_TOPIC, t, "error computing the loads: "
                                 f"{type(exc).__name__}: {exc}", "error", error=True)
                continue
            if self._publish(F, t):
                self.awaiting = k
                self.awaiting_since = self.steady.now().nanoseconds

    def _check_late(self) -> None:
        if self.awaiting is None:
            return
        waited = (self.steady.now().nanoseconds - self.awaiting_since) * 1e-9
        if waited > self.gap_s:
            self.health.fault("motion", f"no {MOTION_TOPIC} for step {self.awaiting} within {self.gap_s} s: "
                              "holding the last motion (gap)", error=True)
            self.awaiting = None
            self._release()

    def _on_motion(self, m: PointCloud2) -> None:
        t = msgs.ns_from_stamp(m.header.stamp)
        X = read_table(m, MOTION_TOPIC, self.E, self.health, "motion")
        if X is None or not self.mguard.accept(t, self.health, "motion"):
            return
        self.motion = X[-1].copy()
        k = (t + self.dt_ns // 2) // self.dt_ns
        self.motion_step = k
        if self.awaiting is not None and k >= self.awaiting:
            self.awaiting = None
        self._release()


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: AeroForcesNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
