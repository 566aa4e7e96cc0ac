"""``replay`` node: publish a bag's topics again, timed, as fast as possible, or in lockstep with the twin.

Reads any MCAP bag (ours, rosbag2's, other tools') with the tolerant
:class:`~skewwind_ros.bag.reader.BagReader`: a damaged bag replays every intact message and the loss is
reported (stdout, ``/diagnostics``, and the JSON ``report_file``); the process exits non-zero only when
nothing could be read. Messages are published as the recorded CDR bytes (no deserialization), each topic
with the reliability and durability its recording offered (latched topics stay latched).

Modes (parameter ``mode``):

``timed``
    the original timing, scaled by ``rate`` (2.0 = twice as fast); ``/clock`` follows the bag's log time
    (every ``clock_period_s`` of bag time, and never behind a published message) so nodes with
    ``use_sim_time`` run on bag time.
``fast``
    as fast as possible, ``/clock`` per ``block_s`` of bag time.
``lockstep``
    as fast as possible but in step with the twin (docs/twin.md, "Lockstep protocol"): the bag is cut into
    blocks of ``block_s`` bag time; for each block replay publishes ``/clock`` at the block's last sample
    time, the block's messages, and then waits until the completion topic (``lockstep_topic``, default
    ``/skewwind/structure/motion``) has been published with a header stamp at or after the last sample time of
    the block (the newest header stamp among topics matching ``lockstep_source_regex``), at most
    ``lockstep_window`` blocks in flight. A completion that does not come within ``lockstep_timeout_s`` (wall
    time) is reported on ``/diagnostics`` as a gap, and replay goes on.

Selection: ``start_offset_s`` / ``end_time_s`` (seconds from the bag's first message), ``topics`` (exact
names) and ``topics_regex``, ``exclude_regex``, ``remap`` (``["/from:=/to", ...]``), ``loop``.

Playback control (rosbag2's ``--delay``, ``--start-paused`` and pause/resume): ``delay_s`` waits that long
(wall time) before every pass; ``paused`` (a parameter that may be set while replay runs: ``ros2 param set
/replay paused false``) holds replay before its next message (timed) or block (fast, lockstep) and lets it
go on when set back to false, the timed schedule shifted by the pause. Started with ``paused:=true`` replay
waits before the first message. ``restamp_to_s`` shifts the
header stamps of every message that starts with a ``std_msgs/Header`` (and ``/clock``) so that the bag's
first message is at that time (e.g. 0, the time base of the twin's lockstep clock); CDR is little endian
here, so the stamp is patched in place without deserializing.
"""

from __future__ import annotations

from collections.abc import Sequence
import json
from pathlib import Path
import re
import struct
import sys
import time
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from skewwind_ros import msgs
from skewwind_ros.bag.reader import BagReader, RawMessage
from skewwind_ros.bag.schemas import message_class
from skewwind_ros.configkit import ConfigError, parse_yaml
from skewwind_ros.contract import CLOCK_TOPIC, MOTION_TOPIC, sensor_topic
from skewwind_ros.nodes import parameters, runtime
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.diagnostics import Health
from skewwind_ros.nodes.params_files import check_params_files, one_line
from skewwind_ros.nodes.stdout_pipe import print_out

_NS = 1_000_000_000


def _qos_from_yaml(text: str, depth: int) -> QoSProfile:
    """Publisher QoS from recorded ``offered_qos_profiles`` (reliability/durability of the first profile).

    Reliable volatile topics get keep-all history (no sample is overwritten before it is acknowledged);
    latched and best-effort ones keep-last ``depth``.
    """
    rel, dur = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    try:  # a bag's own text: bounded (no alias expansion beyond the kit's budget)
        profs = parse_yaml(text, "offered_qos_profiles") if text else None
    except ConfigError:
        profs = None
    if isinstance(profs, list) and profs and isinstance(profs[0], dict):
        p = profs[0]
        r, d = str(p.get("reliability", "")).lower(), str(p.get("durability", "")).lower()
        if r in ("best_effort", "2"):
            rel = ReliabilityPolicy.BEST_EFFORT
        if d in ("transient_local", "1"):
            dur = DurabilityPolicy.TRANSIENT_LOCAL
    if rel == ReliabilityPolicy.RELIABLE and dur == DurabilityPolicy.VOLATILE:
        # keep-all: a slow reliable subscriber makes publish() wait instead of overwriting samples
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=depth, reliability=rel, durability=dur)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=rel, durability=dur)


def parse_remaps(items: Sequence[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` -> ``{"/a": "/b"}``; ValueError naming a malformed entry."""
    out = {}
    for it in items:
        if not it:
            continue
        if ":=" not in it:
            raise ValueError(f"replay: parameter 'remap': entry {it!r} is not of the form '/from:=/to'")
        a, b = (x.strip() for x in it.split(":=", 1))
        if not a.startswith("/") or not b.startswith("/"):
            raise ValueError(f"replay: parameter 'remap': entry {it!r} needs absolute topic names")
        out[a] = b
    return out


def _regex_ok(v: str) -> str | None:
    try:
        re.compile(v)
    except re.error as exc:
        return f"invalid regular expression ({exc})"
    return None


def _header_stamp(data: bytes, cls: Any) -> int | None:
    try:
        m = deserialize_message(data, cls)
    except Exception:  # noqa: BLE001 - a message without a readable header: no stamp
        return None
    h = getattr(m, "header", None)
    return None if h is None else msgs.ns_from_stamp(h.stamp)


def _has_header(cls: Any) -> bool:
    """True when the message's first field is a std_msgs/Header (its stamp is then CDR bytes 4..12)."""
    fields = list(cls.get_fields_and_field_types().items())
    return bool(fields) and fields[0][1] in ("std_msgs/Header", "std_msgs/msg/Header")


def _shift_header(data: bytes, shift_ns: int) -> bytes:
    """CDR bytes with the leading header stamp moved back by ``shift_ns`` (clamped at 0).

    Layout: 4-byte encapsulation header, then ``builtin_interfaces/Time`` = int32 sec, uint32 nanosec.
    """
    fmt = "<iI" if data[1] == 1 else ">iI"  # encapsulation: 0x0001 CDR little endian, 0x0000 big endian
    sec, nsec = struct.unpack_from(fmt, data, 4)
    t = max(sec * _NS + nsec - shift_ns, 0)
    b = bytearray(data)
    struct.pack_into(fmt, b, 4, t // _NS, t % _NS)
    return bytes(b)


class Replay(Node):
    """Publish a bag (see module docstring). Drive it with :meth:`run`."""

    def __init__(self, stop: runtime.StopFlag, **kw: Any) -> None:
        super().__init__("replay", **kw)
        self.stop = stop
        d = parameters.declare
        bag = d(self, "bag", "", "bag folder or .mcap file to replay", read_only=True)
        self.rate = d(self, "rate", 1.0, "time scale of timed mode (2 = twice as fast)", range=(1e-3, 1e6),
                      read_only=True)
        start_s = d(self, "start_offset_s", 0.0, "start this far after the bag's first message", unit="s",
                    range=(0.0, 1e12), read_only=True)
        end_s = d(self, "end_time_s", 0.0, "stop at this time after the bag's first message (0: the end)",
                  unit="s", range=(0.0, 1e12), read_only=True)
        self.loop = d(self, "loop", False, "replay again and again", read_only=True)
        names = [t for t in d(self, "topics", [""], "exact topics to replay ('' = all)", read_only=True) if t]
        regex = d(self, "topics_regex", "", "replay topics matching this regex ('' = all)", check=_regex_ok,
                  read_only=True)
        remap = parse_remaps(d(self, "remap", [""], "topic remappings '/from:=/to'", read_only=True))
        self.publish_clock = d(self, "publish_clock", True, "publish /clock from the bag's time",
                               read_only=True)
        self.clock_period_ns = int(d(self, "clock_period_s", 0.01, "bag-time period of /clock in timed mode",
                                     unit="s", range=(0.0, 3600.0), read_only=True) * _NS)
        self.mode = d(self, "mode", "timed", "timing mode", choices=["timed", "fast", "lockstep"],
                      read_only=True)
        self.block_ns = int(d(self, "block_s", 0.5, "bag time per block (fast and lockstep modes)", unit="s",
                              range=(1e-4, 3600.0), read_only=True) * _NS)
        ls_topic = d(self, "lockstep_topic", MOTION_TOPIC, "completion topic of a step",
                     read_only=True)
        ls_type = d(self, "lockstep_type", "sensor_msgs/msg/PointCloud2", "type of the completion topic",
                    read_only=True)
        self.ls_source = re.compile(d(self, "lockstep_source_regex", "^" + sensor_topic("anemometer", ""),
                                      "topics whose header stamps define a block's sample time",
                                      check=_regex_ok, read_only=True))
        self.ls_window = d(self, "lockstep_window", 1, "blocks in flight in lockstep mode", range=(1, 1000),
                           read_only=True)
        self.ls_timeout = d(self, "lockstep_timeout_s", 5.0, "wall time to wait for a step's completion",
                            unit="s", range=(0.01, 3600.0), read_only=True)
        depth = d(self, "qos_depth", 1000, "keep-last depth of the publishers", range=(1, 100000),
                  read_only=True)
        self.wait_subs_s = d(self, "wait_for_subscribers_s", 0.0,
                             "wait up to this long for every publisher (/clock included) to have a "
                             "subscriber", unit="s", range=(0.0, 3600.0), read_only=True)
        self.report_file = d(self, "report_file", "", "write the loss report as JSON here", read_only=True)
        exclude = d(self, "exclude_regex", "", "never replay topics matching this regex ('' = none)",
                    check=_regex_ok, read_only=True)
        self.delay_s = d(self, "delay_s", 0.0, "wall time to wait before every pass (rosbag2's --delay)",
                         unit="s", range=(0.0, 3600.0), read_only=True)
        d(self, "paused", False, "hold replay before its next message (set false to resume; start "
          "with true: rosbag2's --start-paused)")
        restamp = d(self, "restamp_to_s", -1.0,
                    "shift every header stamp and /clock so that the bag's first message is at this time "
                    "(-1: keep the recorded stamps)", unit="s", range=(-1.0, 1e10), read_only=True)
        if not bag:
            raise ValueError("replay: parameter 'bag' is required (a bag folder or .mcap file)")
        self.health = Health(self)
        self.reader = self._open_bag(bag)
        self.t0 = self.reader.start_ns
        self.shift_ns = 0 if restamp < 0 else self.t0 - int(round(restamp * _NS))
        self.start_ns = self.t0 + int(start_s * _NS)
        self.end_ns = self.t0 + int(end_s * _NS) if end_s > 0 else None
        self.pubs: dict[str, Any] = {}
        self.out_topic: dict[str, str] = {}
        self.skipped: dict[str, str] = {}
        self._cls: dict[str, Any] = {}
        self._restamp: set[str] = set()
        self._make_publishers(names, re.compile(regex) if regex else None, remap, depth,
                              re.compile(exclude) if exclude else None)
        self.clock_pub = (self.create_publisher(msgs.Clock, CLOCK_TOPIC, QoSProfile(depth=depth))
                          if self.publish_clock else None)
        self.published = 0
        self.dropped = 0
        self.steps_done_ns = -1
        self.gaps = 0
        if self.mode == "lockstep":
            self.create_subscription(message_class(ls_type), ls_topic, self._on_done,
                                     QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))

    def _open_bag(self, bag: str) -> BagReader:
        """Read the bag; print its report (with the loss account), write ``report_file``, and name an
        incomplete bag on /diagnostics."""
        reader = BagReader(bag)
        rep = reader.report
        print(f"[replay] {rep.text()}", flush=True)
        if self.report_file:
            Path(self.report_file).write_text(json.dumps(rep.to_dict(), indent=1))
        if not rep.intact:
            loss = rep.loss
            problems = f"; {len(loss.problems)} problem(s): {loss.problems[0]}" if loss.problems else ""
            self.health.fault("bag", f"bag {'damaged' if not rep.files_complete else 'incomplete'}: "
                              f"{rep.recovered} messages recovered; {loss.text()}{problems}",
                              {"recovered": rep.recovered, "lost_known": loss.lost, "loss_exact": loss.exact,
                               "unknown_tail_s": -1.0 if loss.tail_bound_s is None else loss.tail_bound_s})
        return reader

    def _make_publishers(self, names: list[str], rx: re.Pattern[str] | None, remap: dict[str, str],
                         depth: int, exclude: re.Pattern[str] | None = None) -> None:
        """One publisher per selected topic, with its recorded QoS; unreplayable topics are named."""
        for name, info in self.reader.topics.items():
            if names and name not in names:
                continue
            if rx is not None and not rx.search(name):
                continue
            if exclude is not None and exclude.search(name):
                continue
            if self.publish_clock and name == CLOCK_TOPIC:
                self.skipped[name] = "replay publishes /clock itself (publish_clock)"
                continue
            try:
                cls = message_class(info.type)
            except (ImportError, ValueError) as exc:
                self.skipped[name] = str(exc)
                continue
            out = remap.get(name, name)
            self._cls[name] = cls
            if self.shift_ns and _has_header(cls):
                self._restamp.add(name)
            self.out_topic[name] = out
            self.pubs[name] = self.create_publisher(cls, out, _qos_from_yaml(info.qos_yaml, depth))
        for name, why in self.skipped.items():
            self.get_logger().warning(f"not replaying {name}: {why}")

    # ----------------------------------------------------------------------------------------------
    def _on_done(self, msg: Any) -> None:
        h = getattr(msg, "header", None)
        if h is not None:
            self.steps_done_ns = max(self.steps_done_ns, msgs.ns_from_stamp(h.stamp))

    def selected(self) -> list[RawMessage]:
        """Messages to replay (topic filter and time window applied), in log-time order."""
        return list(self.reader.messages(topics=list(self.pubs), start_ns=self.start_ns, end_ns=self.end_ns))

    def _publish(self, ex: SingleThreadedExecutor, m: RawMessage) -> None:
        """Publish one message; when the middleware refuses (reliable queue full), wait and retry."""
        pub = self.pubs[m.topic]
        data = m.data
        if m.topic in self._restamp:
            data = _shift_header(data, self.shift_ns)
        try:
            pub.publish(data)
        except RCLError:
            t_end = time.monotonic() + self.ls_timeout
            while True:
                self._spin(ex, 0.001)
                try:
                    pub.publish(data)
                    break
                except RCLError:
                    if time.monotonic() > t_end or self.stop:
                        self.dropped += 1
                        self.health.fault("publish", f"{m.topic}: publish refused for {self.ls_timeout} s; "
                                          f"message at {m.log_time} ns dropped", {"dropped": self.dropped},
                                          error=True)
                        return
        self.published += 1

    def _pub_clock(self, t_ns: int) -> None:
        if self.clock_pub is not None:
            self.clock_pub.publish(msgs.clock_msg(max(t_ns - self.shift_ns, 0)))

    def _spin(self, ex: SingleThreadedExecutor, timeout: float) -> None:
        ex.spin_once(timeout_sec=timeout)

    def wait_for_subscribers(self, ex: SingleThreadedExecutor) -> None:
        """Wait up to ``wait_for_subscribers_s`` until every publisher has a subscriber: each replayed
        topic's and the ``/clock`` publisher's (its first messages go out with the first block; a
        subscriber that joins later misses them). Starts anyway after the wait, naming the topics
        without a subscriber."""
        if self.wait_subs_s <= 0:
            return
        pubs = {self.out_topic[n]: p for n, p in self.pubs.items()}
        if self.clock_pub is not None:
            pubs[CLOCK_TOPIC] = self.clock_pub
        t_end = time.monotonic() + self.wait_subs_s
        while time.monotonic() < t_end and not self.stop:
            if all(p.get_subscription_count() > 0 for p in pubs.values()):
                return
            self._spin(ex, 0.02)
        missing = [t for t, p in pubs.items() if p.get_subscription_count() == 0]
        if missing:
            self.get_logger().warning(f"starting without subscribers on {missing}")

    def run(self, ex: SingleThreadedExecutor) -> None:
        """Replay once (or until stopped when ``loop``)."""
        todo = self.selected()
        if not todo:
            print("[replay] nothing to replay in the selected topics and time window", flush=True)
            return
        self.wait_for_subscribers(ex)
        wall0 = time.perf_counter()
        n0 = self.published
        passes = 0
        while not self.stop:
            self._delay(ex)
            if self.mode == "timed":
                self._run_timed(ex, todo)
            else:
                self._run_blocks(ex, todo, lockstep=self.mode == "lockstep")
            if not self.loop:
                break
            passes += 1
            if not self.stop:
                print(f"[replay] loop: pass {passes} done, {self.published - n0} messages published",
                      flush=True)
        el = max(time.perf_counter() - wall0, 1e-9)
        n = self.published - n0
        print(f"[replay] published {n} messages in {el:.3f} s ({n / el:.0f} msg/s), mode {self.mode}"
              + (f", {self.gaps} lockstep gaps" if self.gaps else ""), flush=True)

    def _delay(self, ex: SingleThreadedExecutor) -> None:
        """``delay_s`` of wall time before a pass (spinning: parameters and subscriptions stay served)."""
        if self.delay_s <= 0:
            return
        print(f"[replay] delay {self.delay_s:g} s before playing", flush=True)
        t_end = time.monotonic() + self.delay_s
        while not self.stop and time.monotonic() < t_end:
            self._spin(ex, min(0.05, max(t_end - time.monotonic(), 0.0)))

    def _hold(self, ex: SingleThreadedExecutor) -> float:
        """While parameter ``paused`` is true: wait (spinning); returns the wall time held [s]."""
        if not self.get_parameter("paused").value:
            return 0.0
        t0 = time.perf_counter()
        print(f"[replay] paused after {self.published} messages (set parameter paused to false to resume)",
              flush=True)
        while not self.stop and self.get_parameter("paused").value:
            self._spin(ex, 0.05)
        print(f"[replay] resumed after {self.published} messages", flush=True)
        return time.perf_counter() - t0

    def _run_timed(self, ex: SingleThreadedExecutor, todo: list[RawMessage]) -> None:
        first = todo[0].log_time
        wall0 = time.perf_counter()
        last_clock = None
        for k, m in enumerate(todo):
            if self.stop:
                return
            wall0 += self._hold(ex)  # the schedule moves on by the pause
            target = wall0 + (m.log_time - first) / _NS / self.rate
            while True:
                now = time.perf_counter()
                if now >= target:
                    break
                self._spin(ex, min(target - now, 0.05))
            if last_clock is None or m.log_time - last_clock >= self.clock_period_ns:
                self._pub_clock(m.log_time)
                last_clock = m.log_time
            self._publish(ex, m)
            if k % 500 == 499:
                self._spin(ex, 0.0)

    def linger(self, ex: SingleThreadedExecutor, timeout_s: float = 5.0) -> None:
        """Before exiting: wait until reliable subscribers acknowledged everything (bounded)."""
        t_end = time.monotonic() + timeout_s
        for p in [*self.pubs.values(), self.clock_pub]:
            if p is None or p.get_subscription_count() == 0:
                continue
            left = max(t_end - time.monotonic(), 0.0)
            try:
                p.wait_for_all_acked(Duration(seconds=left))
            except Exception:  # noqa: BLE001 - best effort (best-effort publishers have nothing to ack)
                pass
        self._spin(ex, 0.05)

    def _block_target(self, block: list[RawMessage]) -> int:
        t = None
        for m in reversed(block):
            if self.ls_source.search(m.topic):
                s = _header_stamp(m.data, self._cls[m.topic])
                if s is not None:
                    s -= self.shift_ns if m.topic in self._restamp else 0
                    t = s if t is None else max(t, s)
                    break
        return block[-1].log_time if t is None else t

    def _run_blocks(self, ex: SingleThreadedExecutor, todo: list[RawMessage], lockstep: bool) -> None:
        i, n = 0, len(todo)
        pending: list[int] = []
        while i < n and not self.stop:
            self._hold(ex)
            block_end = todo[i].log_time + self.block_ns
            j = i
            while j < n and todo[j].log_time < block_end:
                j += 1
            block = todo[i:j]
            self._pub_clock(block[-1].log_time)
            for m in block:
                self._publish(ex, m)
            self._spin(ex, 0.0)
            if lockstep:
                pending.append(self._block_target(block))
                while len(pending) >= self.ls_window and not self.stop:
                    self._await(ex, pending.pop(0))
            i = j
        while lockstep and pending and not self.stop:
            self._await(ex, pending.pop(0))

    def _await(self, ex: SingleThreadedExecutor, target_ns: int) -> None:
        t_end = time.monotonic() + self.ls_timeout
        while self.steps_done_ns < target_ns and not self.stop:
            if time.monotonic() > t_end:
                self.gaps += 1
                self.health.fault("lockstep", f"no completion on the lockstep topic for sample time "
                                  f"{target_ns} ns within {self.ls_timeout} s: gap, going on",
                                  {"step_ns": target_ns, "gaps": self.gaps}, error=True)
                return
            self._spin(ex, 0.01)


def main(argv: list[str] | None = None) -> int:
    """Console script ``replay`` (``--ros-args -p bag:=path -p mode:=lockstep`` ...).

    Exit codes: 0 replayed (possibly a damaged bag: see the report), 1 nothing could be read, 2 bad
    configuration.
    """
    args = list(sys.argv if argv is None else ["replay", *argv])
    if parameters.help_requested(args):  # the parameters, read from the declarations; no ROS started
        return print_out(parameters.help_text("replay", [Replay], (__doc__ or "").strip().splitlines()[0]))
    try:  # a missing, unreadable or malformed --params-file: one line, not rcl's traceback
        check_params_files(args)
    except (OSError, ValueError) as exc:
        print(f"[replay] configuration error: {one_line(exc)}", file=sys.stderr, flush=True)
        return 2
    apply_loopback_profile()
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = runtime.StopFlag()
    runtime.install_signal_handlers(stop)
    node = None
    code = 0
    ex = SingleThreadedExecutor()
    try:
        try:
            node = Replay(stop)
        except (ValueError, FileNotFoundError, InvalidParameterTypeException,
                InvalidParameterValueException) as exc:
            print(f"[replay] configuration error: {exc}", file=sys.stderr, flush=True)
            return 2
        if node.reader.report.recovered == 0:
            print("[replay] nothing could be read from the bag", file=sys.stderr, flush=True)
            return 1
        ex.add_node(node)
        node.run(ex)
        node.health.publish()
        node.linger(ex)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            ex.remove_node(node)
            node.destroy_node()
        ex.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
