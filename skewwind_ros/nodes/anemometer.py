"""anemometer node: sonic-anemometer samples and the wind field at every girder element.

Sources (parameter ``source``):

``simulated``  the streaming turbulence generator of the wind package (design storm of the twin config); the
               node publishes each anemometer on ``/skewwind/anemometer/<id>`` (Vector3Stamped, ENU, one
               sample per message), all anemometers batched on ``/skewwind/anemometer/batch`` and the field at
               every element on ``/skewwind/wind/elements`` (PointCloud2 table, layout in docs/topics.md).
``measured``   subscribes to ``/skewwind/anemometer/<id>`` (replayed or live field data) and publishes the
               element field reconstructed from the sensors that are healthy (twin.WindStage.from_measured).

Clock modes: in ``lockstep`` this node is the clock master (publishes /clock, releases ``block_size``
samples per message, waits for the structure's completion, docs/twin.md); in ``live`` it publishes one sample
per ``dt`` of wall time, stamped on the step grid ``k dt`` of the wall clock and released just after that
instant (never stamped ahead of the wall clock; the sample timer is re-armed when it drifts off the grid);
a late timer releases the steps it missed together; one later by more than 1 s skips them, named as a gap on
item ``live``). Measured source
in lockstep: a block is released once every anemometer has a sample at or after the block's last step
(replayed data arrive at their own pace), or after ``measured_wait_s`` of wall time, whichever comes first;
the sensors still behind then follow the silent-sensor policy and the wait is named on /diagnostics (item
``measured``). Before the first measured sample nothing is released (WARN after ``measured_wait_s``).

Fault policy for measured input (each named on /diagnostics, ``skewwind/anemometer/<id>``, counted): NaN/inf
sample -> dropped, last good value held; duplicate or out-of-order stamp -> dropped; a stamp more than
``future_tolerance_s`` ahead of the node clock (lockstep: ``lockstep_future_tolerance_s`` ahead of the next
step to release) -> dropped, never the sensor's high-water mark; wrong frame_id -> dropped; a speed or
vertical component beyond the plausibility gate (``gate_wind_speed_mps``, ``gate_wind_vertical_mps``) or a
spike (Hampel rule, ``gate_spike_*``; :mod:`skewwind_ros.twin.gates`) -> dropped; no accepted sample for
``silent_timeout_s`` (also when all its samples are dropped) -> sensor marked silent and the field is built
from the remaining sensors (degrade); no healthy sensor -> the field is held at the mean wind (turbulence
zero) and an ERROR is raised. The measured mean wind is over the last ``mean_window_s`` (sliding). An error
while building a block of the field (item ``field``) publishes the held field for that block, ERROR.
Nothing non-finite is ever published.
"""

from __future__ import annotations

import sys

from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg

from skewwind_ros import msgs
from skewwind_ros.contract import BATCH_TOPIC, CLOCK_TOPIC, MOTION_TOPIC, WIND_TOPIC, sensor_topic
from skewwind_ros.msgs import PointCloud2, Vector3Stamped, qos
from skewwind_ros.nodes.intra import publish_table
from skewwind_ros.nodes.lockstep import ReadyWatcher
from skewwind_ros.nodes.parameters import param
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.twin_node import TwinNode
from skewwind_ros.twin import WindStage, build_layout
from skewwind_ros.twin.wind_stage import ConditionalField

#: live mode: a sample timer later than this many steps skips them (a gap) instead of releasing them at once
LIVE_CATCHUP_STEPS = 20
#: live mode: the sample timer ticks this long after each grid instant k dt [ns], and is re-armed after this
#: many consecutive ticks more than dt/4 behind it
LIVE_ARM_MARGIN_NS = 300_000
LIVE_REARM_TICKS = 5


class AnemometerNode(TwinNode):
    """Publishes anemometer samples and the element wind field; lockstep clock master."""

    def __init__(self, stop=None, name: str = "anemometer", **kw):
        super().__init__(name, stop, **kw)
        p = self._declare_parameters()
        self.layout = build_layout(self.cfg)
        self.dt_ns = self.cfg.dt_ns
        # the wind does not depend on the motion: blocks in both aero modes (aero_forces splits them into
        # per-step loads in non-linear mode); live mode releases one sample per dt
        self.block = 1 if self.mode == "live" else (p["block_size"] or self.cfg.block_size)
        dur = p["duration_s"]
        self.n_total = (self.cfg.n_steps if dur < 0 else int(round(dur / self.cfg.dt)) if dur > 0 else 0)
        self.stream = qos.stream(self.mode)
        # simulated source: the stream's segment hops made ahead in a thread (none in vain past a finite run)
        self.wind = WindStage(self.cfg, self.layout, ahead=1 if self.source == "simulated" else 0)
        if self.n_total and self.source == "simulated":
            self.wind.stream.ahead_until = self.n_total
        self.ids = [s.id for s in self.layout.anemometers]
        self.pub_wind = self.stream_publisher(PointCloud2, WIND_TOPIC, self.stream)
        if self.source == "simulated":
            self._simulated_publishers()
        else:
            self._measured_inputs(p)
        self.step = 0  # next step index to release (lockstep) / steps released (live)
        self._k_next: int | None = None  # live: next step of the wall-clock grid k dt to release
        self._late_ticks = 0             # live: consecutive ticks more than dt/4 behind their grid instant
        self._tick_timer = None
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.mode == "lockstep":
            self._lockstep_master()
        else:
            if self.source == "simulated":
                self.wind.start_prefetch()  # segment hops off the sample timer's thread
            self._arm()
        self.health.ok("source", f"{self.source}, {len(self.ids)} anemometers, {self.layout.n_elements} "
                       f"elements, block {self.block}")

    def _declare_parameters(self) -> dict:
        """Declare the node's parameters: those used after construction become attributes, the read-only
        ones needed only while the node is built are returned by name."""
        self.source = param(self, "source", "wind source", choices=("simulated", "measured"),
                              read_only=True)
        bs = param(self, "block_size", "samples per lockstep message (0 = config)",
                     range=(0, 10000), read_only=True)
        self.window = param(self, "window", "lockstep blocks in flight", range=(1, 1000))
        self.late_s = param(self, "late_timeout_s", "wall time before a late step is reported",
                              unit="s", range=(0.01, 3600.0))
        self.gap_s = param(self, "gap_timeout_s", "wall time before a late step is given up (gap)",
                             unit="s", range=(0.05, 3600.0))
        self.expected = param(self, "expected_nodes", "nodes that must be ready before lockstep starts")
        dur = param(self, "duration_s", "simulated time to run (-1 = config spin-up + duration; "
                      "0 = unbounded)", unit="s", range=(-1.0, 1e9), read_only=True)
        self.exit_when_done = param(self, "exit_when_done", "exit once the run is complete")
        self.per_sample = param(self, "per_sample_topics",
                                  "also publish /skewwind/anemometer/<id> one sample per message")
        self.per_sample_every = param(self, "per_sample_decimation", "per-sample topics: only the samples "
                                      "whose step index is a multiple of N (1 = every sample)",
                                      range=(1, 100000))
        self.silent_s = param(self, "silent_timeout_s", "measured source: silence before a sensor is "
                                "degraded", unit="s", range=(0.01, 3600.0))
        self.recon = param(self, "reconstruction", "measured source: element field from the "
                             "sensors' mean fluctuation (average, immediate) or by conditional simulation "
                             "(conditional, up to 2 conditional_hop_s behind)",
                             choices=("average", "conditional"), read_only=True)
        c_hop = param(self, "conditional_hop_s", "segment hop of the conditional stream", unit="s",
                        range=(0.5, 3600.0), read_only=True)
        c_long = param(self, "conditional_long_hop_s", "long-segment hop of the conditional "
                         "stream's low band (lowest frequency 1/(2 this))", unit="s", range=(1.0, 86400.0),
                         read_only=True)
        self.measured_wait_s = param(self, "measured_wait_s", "measured source, lockstep: wall time "
                                       "to wait for late sensors before a block is released without them "
                                       "(0 = do not wait)", unit="s", range=(0.0, 3600.0))
        mean_window_s = param(self, "mean_window_s", "measured source: the mean wind (speed, direction) of "
                              "the field is over the last this of each sensor's samples", unit="s",
                              range=(1.0, 86400.0), read_only=True)
        sensor_qos = param(self, "sensor_qos", "QoS of measured input in live mode",
                             choices=("sensor_data", "reliable"), read_only=True)
        return {"block_size": bs, "duration_s": dur, "conditional_hop_s": c_hop,
                "conditional_long_hop_s": c_long, "mean_window_s": mean_window_s, "sensor_qos": sensor_qos}

    def _simulated_publishers(self) -> None:
        """Simulated source: the batch of all anemometers and one topic per anemometer."""
        self.pub_batch = self.create_publisher(PointCloud2, BATCH_TOPIC, self.stream)
        self.pub_sensor = {i: self.create_publisher(Vector3Stamped, sensor_topic("anemometer", i),
                                                    qos.sensor(self.mode)) for i in self.ids}

    def _measured_inputs(self, p: dict) -> None:
        """Measured source: the conditional stream (if chosen), the gated buffer of the sensors' samples
        and a subscription per anemometer, each callback contained (a bad sample never ends the node)."""
        self.cond = (ConditionalField(self.wind, p["conditional_hop_s"], p["conditional_long_hop_s"])
                     if self.recon == "conditional" else None)
        silent_steps = max(1, int(round(self.silent_s / self.cfg.dt)))
        lim = self.gate_limits("wind_speed_mps", "wind_vertical_mps", "spike_window_s", "spike_k",
                               "spike_floor_mps")
        self.measured = self.wind.measured_buffer(self.ids, silent_steps=silent_steps, limits=lim,
                                                  mean_window_s=p["mean_window_s"],
                                                  future_tolerance_s=self.future_tolerance_s)
        for i in self.ids:
            topic = sensor_topic("anemometer", i)
            self.create_subscription(Vector3Stamped, topic,
                                     self.contained(topic, f"anemometer/{i}",
                                                    lambda m, i=i: self._on_measured(i, m)),
                                     qos.sensor(self.mode, p["sensor_qos"]))

    def _lockstep_master(self) -> None:
        """Lockstep: the clock master's /clock publisher, the watch for the other nodes' readiness, the
        subscription to the structure's completions and the release timer (steady clock)."""
        self.pub_clock = self.create_publisher(ClockMsg, CLOCK_TOPIC, qos.LOCKSTEP)
        self.watch = ReadyWatcher(self)
        self.acked = -1          # last completed step index
        self.started = False
        self._waiting_since: int | None = None  # measured source: wall time the next block began waiting
        self._idle_since: int | None = None  # measured source: since when lockstep waits for any sample
        self.last_progress = self.steady.now().nanoseconds
        self.sub_motion = self.stream_subscription(PointCloud2, MOTION_TOPIC, self._on_motion,
                                                   self.stream)
        self.wind_readers = sum(n in self.expected for n in ("aero_forces", "flutter_monitor"))
        self.last_release = self.last_progress
        self.create_timer(0.01, self._lockstep_tick, clock=self.steady)

    # ---------------------------------------------------------------- publishing
    def _release(self, n: int, t0_ns: int) -> None:
        if self.source == "simulated":
            self._release_simulated(n, t0_ns)
            return
        try:
            self._release_measured(n, t0_ns)
        except Exception as exc:  # noqa: BLE001 - nothing the measured data carry may end the node
            self.health.fault("field", f"error building the field for t={t0_ns * 1e-9:.3f} s from the "
                              f"measured samples ({type(exc).__name__}: {exc}): field held at the configured "
                              "mean wind, no turbulence, for this block", error=True)
            publish_table(self.pub_wind, WIND_TOPIC, self.wind.held_field(n), t0_ns, "bridge")

    def _release_simulated(self, n: int, t0_ns: int) -> None:
        anem, field = self.wind.next_block(n)
        # the element field first: it is what the pipeline waits for
        publish_table(self.pub_wind, WIND_TOPIC, field, t0_ns, "bridge")
        self.pub_batch.publish(msgs.table_to_cloud(anem, msgs.TABLES[BATCH_TOPIC].fields, t0_ns, "enu"))
        if self.per_sample:
            for k in range(n):
                t = t0_ns + k * self.dt_ns
                if round(t / self.dt_ns) % self.per_sample_every:
                    continue
                for j, i in enumerate(self.ids):
                    self.pub_sensor[i].publish(msgs.vector3_stamped(anem[k, j], t, "enu"))
        self.output_resumed()

    def _release_measured(self, n: int, t0_ns: int) -> None:
        if self.cond is not None:
            r = self.cond.push(self.measured, t0_ns, n, self.dt_ns, self.health)
            if r is not None:
                publish_table(self.pub_wind, WIND_TOPIC, r[1], r[0], "bridge")
            else:
                return
        else:
            field = self.wind.field_from_measured(self.measured, t0_ns, n, self.dt_ns, self.health)
            publish_table(self.pub_wind, WIND_TOPIC, field, t0_ns, "bridge")
        self.output_resumed()  # after a restart: the restart WARN clears 10 s after the first output

    def _on_measured(self, sid: str, m: Vector3Stamped) -> None:
        # the reference of the future-stamp check: the wall clock (live), the next step to release (lockstep)
        now = self.step * self.dt_ns if self.mode == "lockstep" else self.get_clock().now().nanoseconds
        self.measured.add(sid, msgs.ns_from_stamp(m.header.stamp), m.header.frame_id,
                          msgs.vector3_from_msg(m), self.health, now_ns=now)

    def close(self) -> None:
        """Stop background work (called by the runtime before the node is destroyed)."""
        self.wind.stop_prefetch()

    # ---------------------------------------------------------------- live
    def _arm(self) -> None:
        """Live: start the sample timer just after the next instant of the wall-clock step grid ``k dt``.

        A sample is stamped with its grid instant and released at the first tick at or after it, so a stamp
        is never ahead of the wall clock, and its age at release is the timer's phase behind the grid (kept
        near ``LIVE_ARM_MARGIN_NS`` by re-arming when the steady and the wall clock drift apart). Stamps on
        whole multiples of ``dt`` also keep the stages' nearest-step index exact.
        """
        if self._tick_timer is not None:
            self.destroy_timer(self._tick_timer)
        now = self.get_clock().now().nanoseconds
        delay_ns = (-now) % self.dt_ns + LIVE_ARM_MARGIN_NS
        armer = None

        def start() -> None:
            self.destroy_timer(armer)
            self._tick_timer = self.create_timer(self.cfg.dt, self._live_tick, clock=self.steady)
            self._live_tick()

        armer = self._tick_timer = self.create_timer(delay_ns * 1e-9, start, clock=self.steady)

    def _live_tick(self) -> None:
        if self.n_total and self.step >= self.n_total:
            if self.exit_when_done:
                self.finish(0)
            return
        now = self.get_clock().now().nanoseconds
        k_now = now // self.dt_ns  # the newest grid instant k dt at or before now
        if self._k_next is None:
            self._k_next = k_now
        if k_now < self._k_next:  # an early tick (the clocks drifted): this step is out already
            return
        # the timer's phase behind the grid drifts with the steady vs wall clock rate: re-arm once it stays
        # above dt/4 (a single late tick after a stall keeps the timer's schedule and is not counted)
        self._late_ticks = self._late_ticks + 1 if now - k_now * self.dt_ns > self.dt_ns // 4 else 0
        n = k_now - self._k_next + 1
        if n > LIVE_CATCHUP_STEPS:
            self.health.fault("live", f"sample timer late by {(n - 1) * self.cfg.dt:.2f} s: {n - 1} steps "
                              "skipped (gap)", {"steps_skipped": int(n - 1)})
            self._k_next, n = k_now, 1
        elif self.health.level("live") not in ("", "OK") and n == 1:
            self.health.ok("live", "on time")
        if self.n_total:
            n = min(n, self.n_total - self.step)
        self._release(n, self._k_next * self.dt_ns)
        self._k_next += n
        self.step += n
        if self._late_ticks >= LIVE_REARM_TICKS:
            self._late_ticks = 0
            self._arm()

    # ---------------------------------------------------------------- lockstep
    def _measured_covered(self, t_last_ns: int, now: int) -> bool:
        """Measured source: may the block ending at ``t_last_ns`` be built (every sensor has reached it, or
        ``measured_wait_s`` of wall time has passed waiting for the ones behind)?"""
        behind = self.measured.behind(t_last_ns) if self.measured_wait_s > 0 else []
        if not behind:
            if self._waiting_since is not None and self.health.level("measured") != "OK":
                self.health.ok("measured", "every anemometer has reached the released steps")
            self._waiting_since = None
            return True
        if not self.measured.accepted.any():  # no sample accepted from any sensor yet
            self._idle_since = self._idle_since or now
            if (now - self._idle_since) * 1e-9 >= self.measured_wait_s \
                    and self.health.level("measured") != "WARN":
                self.health.fault("measured", f"waiting for the first measured sample on "
                                  f"{sensor_topic('anemometer', '{' + ','.join(self.ids) + '}')} "
                                  "(no block released yet)")
            return False  # nothing measured yet: the clock does not start on an empty field
        if self._waiting_since is None:  # the wait for the sensors behind starts once data flow
            self._waiting_since = now
        waited = (now - self._waiting_since) * 1e-9
        if waited < self.measured_wait_s:
            return False
        self.health.fault("measured", f"released the block ending at t={t_last_ns * 1e-9:.2f} s after "
                          f"waiting {waited:.1f} s: {behind} had not reached it (silent-sensor policy "
                          "applies)",
                          {"behind": len(behind)})
        self._waiting_since = None
        return True

    def _on_motion(self, m: PointCloud2) -> None:
        k = (msgs.ns_from_stamp(m.header.stamp) // self.dt_ns)
        if k > self.acked:
            self.acked = int(k)
            self.last_progress = self.steady.now().nanoseconds
            if self.health.level("lockstep") != "OK":
                self.health.ok("lockstep", f"step {k} completed")
        self._lockstep_tick()

    def _lockstep_tick(self) -> None:
        if not self.started:
            if not (self.watch.all_ready(self.expected)
                    and self.pub_wind.get_subscription_count() >= self.wind_readers
                    and self.sub_motion.get_publisher_count() >= 1):
                return
            self.started = True
            self.get_logger().info(f"lockstep: all of {self.expected} ready; starting ({self.n_total} steps, "
                                   f"block {self.block})")
            self.last_progress = self.steady.now().nanoseconds
        now = self.steady.now().nanoseconds
        while (not self.n_total or self.step < self.n_total) and \
                self.step - 1 - self.acked < self.window * self.block:
            n = self.block if not self.n_total else min(self.block, self.n_total - self.step)
            t0 = self.step * self.dt_ns
            if self.source == "measured" and not self._measured_covered(t0 + (n - 1) * self.dt_ns, now):
                break
            self.pub_clock.publish(msgs.clock_msg(t0))
            self._release(n, t0)
            self.step += n
            self.last_release = self.steady.now().nanoseconds
        if self.n_total and self.acked >= self.n_total - 1:
            if self.exit_when_done:
                self.get_logger().info(f"lockstep: all {self.n_total} steps completed")
                self.pub_clock.publish(msgs.clock_msg(self.n_total * self.dt_ns))
                self.finish(0)
            return
        waited = (now - max(self.last_progress, self.last_release)) * 1e-9
        if self.step - 1 <= self.acked:  # nothing in flight: waiting for input, not for the pipeline
            return
        if waited > self.gap_s:
            lost = self.step - 1 - self.acked
            self.health.fault("lockstep", f"gap: steps {self.acked + 1}..{self.step - 1} not completed by "
                              f"structure within {self.gap_s} s; giving them up and continuing",
                              {"steps_lost": lost}, error=True)
            self.acked = self.step - 1
            self.last_progress = now
        elif waited > self.late_s and self.health.level("lockstep") == "OK":
            self.health.fault("lockstep", f"late: waiting {waited:.1f} s for {MOTION_TOPIC} of step "
                              f"{self.acked + 1}")


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: AnemometerNode(stop)], argv)


if __name__ == "__main__":
    sys.exit(main())
