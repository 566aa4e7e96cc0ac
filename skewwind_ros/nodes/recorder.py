"""``recorder`` node: record topics (by name and/or regex, discovered from the graph) into a rosbag2 MCAP bag.

Topics and their types are discovered from the ROS graph every ``discovery_period_s``; each matching topic
gets a *raw* subscription (CDR bytes straight into the bag, no deserialization), with the reliability and
durability its publishers offer (reliable and transient-local when all of them are, as rosbag2 does);
reliable volatile topics get a keep-all reader, so a reliable publisher is slowed down, never outrun. The
subscriptions are on a node of their own that no executor spins: a 2 ms timer drains every reader's queue
in one loop (no executor wake-up and no Python callback per message). The publishers' offered QoS
profiles go into the channel metadata. Messages are appended to the open chunk in memory; a chunk goes to
disk when it is ``chunk_size_bytes`` large or ``chunk_interval_s`` old (timer), which bounds what a
``kill -9`` can lose (``skewwind repair`` recovers the rest). The bag's flush log (``flush_log.jsonl``,
:mod:`skewwind_ros.bag.flushlog`) records, every tick (``min(chunk_interval_s, 0.25)`` s) while messages
arrive and after every chunk, how many messages per topic were handed to the writer and how many had
reached the disk, so that after a ``kill -9`` the loss account says what was lost and bounds what cannot
be known. SIGINT/SIGTERM close the bag cleanly (summary, metadata.yaml, the log's close line).

Provenance (metadata.yaml ``custom_data`` and the ``skewwind`` metadata record): package version, the
``seed``, ``bridge_id`` and the SHA-256 of ``config_file`` given as parameters; without a ``bridge_id``
parameter, the bridge id of a recorded ``/skewwind/bridge/description`` (the latched static description)
goes into metadata.yaml at close.

Static frames: where tf2_msgs has no Python bindings (here: no Kilted wheel) nothing publishes ``/tf_static``,
so the recorder writes it itself: once it has recorded the twin's latched frames (``/skewwind/frames/*``) and
the description, one ``tf2_msgs/msg/TFMessage`` on ``/tf_static`` (transient local, depth 1, as tf2's static
broadcaster offers it) with every static frame (:mod:`skewwind_ros.bag.tf_static`), stamped with the log
time of the first of them; at close with whatever part of them was recorded. Replays in Foxglove or RViz
then place the bridge, the girder nodes and the sensors. With tf2_msgs installed the structure node
publishes ``/tf_static`` and the recorder records it like any other topic.

Log time of a message = the node's clock at reception (sim time with ``use_sim_time``), never earlier than
the previous message of the same topic (readers that sort by log time then keep each topic's order; rmw
receive stamps of a fast stream can step back slightly); publish time = the publisher's source timestamp
(rmw, system clock).

Start gate: with an explicit ``topics`` list the recorder announces itself ready on the lockstep's readiness
topic (:mod:`skewwind_ros.nodes.lockstep`, as node ``recorder``) once each listed topic has a subscription
matched to a publisher; ``skewwind run --wait-for-node recorder`` then steps only after that, so the bag
holds the run from its first samples on (a publisher may match the reader a moment after the reader
matched it: the samples of that moment can still miss the bag, and the loss account counts them). With a
regex only, the recorder cannot know when its topic set is complete, and announces nothing.

Parameters (all read at start-up; ``--ros-args -p name:=value``): docs/bag.md, "Recorder node".
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from pathlib import Path
import re
import sys
import time

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from skewwind_ros.bag import tf_static
from skewwind_ros.bag.metadata import config_label, provenance
from skewwind_ros.bag.schemas import message_class, normalize_type
from skewwind_ros.bag.writer import BagWriter
from skewwind_ros.contract import (
    DESCRIPTION_TOPIC,
    FRAMES_ANEMOMETERS_TOPIC,
    FRAMES_BRIDGE_TOPIC,
    FRAMES_NODES_TOPIC,
    FRAMES_SENSORS_TOPIC,
    TF_STATIC_TOPIC,
)
from skewwind_ros.nodes import parameters, runtime
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.diagnostics import Health
from skewwind_ros.nodes.lockstep import Readiness
from skewwind_ros.nodes.params_files import check_params_files, one_line
from skewwind_ros.nodes.stdout_pipe import print_out

_DEFAULT_EXCLUDE = r"^/(rosout|parameter_events)$"
#: the latched topics /tf_static is made of (argument names of tf_static.static_transforms)
_FRAME_PARTS = {FRAMES_BRIDGE_TOPIC: "bridge", DESCRIPTION_TOPIC: "description", FRAMES_NODES_TOPIC: "nodes",
                FRAMES_SENSORS_TOPIC: "sensors", FRAMES_ANEMOMETERS_TOPIC: "anemometers"}


def _regex_ok(v: str) -> str | None:
    try:
        re.compile(v)
    except re.error as exc:
        return f"invalid regular expression ({exc})"
    return None


def _provenance(config: str, seed: int, bridge: str) -> dict[str, str]:
    """The bag's provenance from the recorder's parameters (the config file hashed, named by
    :func:`config_label`: nothing machine-specific)."""
    cfg = None
    if config:
        p = Path(config)
        if not p.is_file():
            raise ValueError(f"recorder: parameter 'config_file': no such file {config!r}")
        cfg = p.read_bytes()
    prov = provenance(config=cfg, seed=None if seed < 0 else seed, bridge_id=bridge or None,
                      recorder="skewwind_ros recorder node")
    if cfg is not None:
        prov["config_file"] = config_label(config)
        prov["config_sha256"] = hashlib.sha256(cfg).hexdigest()
    return prov


def _never_called(_msg) -> None:
    """The callback of the recorder's subscriptions, whose node no executor spins (``Recorder._drain``)."""


class Recorder(Node):
    """Record matching topics into a bag (see module docstring)."""

    def __init__(self, stop: runtime.StopFlag | None = None, **kw) -> None:
        super().__init__("recorder", **kw)
        self.stop = stop
        d = parameters.declare
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y_%m_%d-%H_%M_%S")
        self.output = d(self, "output", f"skewwind_{stamp}", "bag folder to create", read_only=True)
        overwrite = d(self, "overwrite", False, "replace the bag in a non-empty output folder (its *.mcap "
                      "and metadata.yaml; rosbag2 has no such option: it refuses an existing folder)",
                      read_only=True)
        self.topic_names = list(d(self, "topics", [""], "exact topic names to record ('' = none)",
                                  read_only=True))
        self.regex = d(self, "regex", "",
                       "record topics whose name matches this regex ('' and no topics: all)",
                       check=_regex_ok, read_only=True)
        self.exclude = d(self, "exclude_regex", _DEFAULT_EXCLUDE, "never record topics matching this regex",
                         check=_regex_ok, read_only=True)
        comp = d(self, "compression", "zstd", "chunk compression", choices=["zstd", "lz4", "none"],
                 read_only=True)
        chunk = d(self, "chunk_size_bytes", 1 << 20, "close a chunk at this uncompressed size", unit="B",
                  range=(1024, 1 << 30), read_only=True)
        interval = d(self, "chunk_interval_s", 1.0, "close a chunk at this age (bounds crash loss)", unit="s",
                     range=(0.01, 3600.0), read_only=True)
        split_mb = d(self, "split_size_mb", 0.0, "start a new file at this size (0: never)", unit="MB",
                     range=(0.0, 1e6), read_only=True)
        split_s = d(self, "split_duration_s", 0.0, "start a new file after this much log time (0: never)",
                    unit="s", range=(0.0, 1e9), read_only=True)
        self.depth = d(self, "qos_depth", 1000, "keep-last depth of every subscription", range=(1, 100000),
                       read_only=True)
        period = d(self, "discovery_period_s", 0.2, "graph polling period for new topics", unit="s",
                   range=(0.01, 60.0), read_only=True)
        fsync = d(self, "fsync", False, "fsync after every chunk", read_only=True)
        thread = d(self, "chunk_thread", False, "compress and write chunks on a thread of their own (the "
                   "drain loop goes on meanwhile; at most 2 chunks queued, then it waits; on a busy 2-core "
                   "machine no faster: BENCHMARKS.md, bag)", read_only=True)
        self.max_messages = d(self, "max_messages", 0, "stop after this many messages (0: no limit)",
                              range=(0, 1 << 62), read_only=True)
        self.max_duration = d(self, "max_duration_s", 0.0, "stop after this wall time (0: no limit)",
                              unit="s", range=(0.0, 1e9), read_only=True)
        seed = d(self, "seed", -1, "provenance: seed of the recorded run (-1: unknown)", range=(-1, 1 << 62),
                 read_only=True)
        bridge = d(self, "bridge_id", "", "provenance: bridge model id", read_only=True)
        config = d(self, "config_file", "", "provenance: configuration file to hash", read_only=True)
        self.topic_names = [t for t in self.topic_names if t]
        self._bridge_param = bool(bridge)
        self._re = re.compile(self.regex) if self.regex else None
        self._ex = re.compile(self.exclude) if self.exclude else None
        prov = _provenance(config, seed, bridge)
        try:
            self.writer = BagWriter(self.output, compression=comp, chunk_size=chunk,
                                    chunk_interval_s=interval,
                                    split_size=int(split_mb * 1e6) if split_mb > 0 else None,
                                    split_duration_s=split_s if split_s > 0 else None, metadata=prov,
                                    fsync=fsync, flush_log_s=min(interval, 0.25), overwrite=overwrite,
                                    chunk_thread=thread)
        except FileExistsError as exc:
            raise ValueError(f"recorder: parameter 'output': bag folder {self.output} is not empty; choose "
                             "another output or set overwrite:=true (skewwind record --overwrite)") from exc
        except OSError as exc:
            raise ValueError(f"recorder: parameter 'output': {exc}") from exc
        self._init_state()
        # the subscriptions live on a node of their own that no executor spins: the executor would wake
        # for every message and take it through a Python callback one at a time (the profile's largest
        # cost at 100x); the drain timer takes each reader's queue in one loop instead
        self._readers = rclpy.create_node("recorder_readers", context=self.context,
                                          start_parameter_services=False, enable_rosout=False)
        self.create_timer(period, self._discover)
        self.create_timer(0.002, self._drain)
        self.create_timer(min(interval, 0.25), self._tick)
        self.create_timer(1.0, self._report)
        self.get_logger().info(f"recording to {self.writer.path} (topics {self.topic_names or '-'}, regex "
                               f"{self.regex or '-'})")
        if self.topic_names:  # start gate (module docstring): every listed topic matched to a publisher
            self._ready = Readiness(self, self._listed_matched, period_s=period)
        self._discover()

    def _listed_matched(self) -> bool:
        """Every listed topic has a subscription matched to at least one publisher (the start gate)."""
        return all(self.subs.get(t) is not None and self.subs[t].get_publisher_count() >= 1
                   for t in self.topic_names)

    def _init_state(self) -> None:
        """Health, subscriptions and the counters of what was recorded (empty at start)."""
        self.health = Health(self)
        self.subs: dict[str, object] = {}
        self._subs: dict[str, tuple[object, int]] = {}
        self._last_t: dict[int, int] = {}
        self.counts: dict[str, int] = {}
        self.total = 0
        self._t_start = time.monotonic()
        self._flushed = 0
        self._rclock = self.get_clock()
        self._sim = bool(self.get_parameter("use_sim_time").value)
        # recorded frame parts (topic -> (CDR, log time)) while /tf_static is still to be written; None: not
        # ours to write (tf2_msgs is installed, so /tf_static is a topic of the graph)
        self._tf_parts: dict[str, tuple[bytes, int]] | None = None if tf_static.tf2_msgs_available() else {}
        self._types: dict[str, str] = {}

    # ----------------------------------------------------------------------------------------------
    def _wanted(self, name: str) -> bool:
        if self._ex is not None and self._ex.search(name):
            return False
        if name in self.topic_names:
            return True
        if self._re is not None:
            return bool(self._re.search(name))
        return not self.topic_names  # neither names nor regex: everything

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subs or not self._wanted(name):
                continue
            if len(types) > 1:
                self.health.fault("discovery",
                                  f"topic {name} has several types {types}; recording {types[0]}")
            typ = normalize_type(types[0])
            try:
                cls = message_class(typ)
            except ImportError as exc:
                self.subs[name] = None
                self.health.fault("discovery", f"cannot record {name}: {exc}")
                continue
            infos = self.get_publishers_info_by_topic(name)
            offered = [i.qos_profile for i in infos]
            if not offered:
                continue  # no publisher yet: QoS unknown, try again on the next poll
            reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
            latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
            # reliable topics: keep-all reader history, so DDS flow control slows a fast publisher down
            # instead of the reader's queue overwriting samples (keep-last would drop the oldest)
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL if reliable and not latched else HistoryPolicy.KEEP_LAST,
                depth=self.depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            cid = self.writer.add_topic(name, typ, qos=offered)
            self._types[name] = typ
            self.counts[name] = 0
            sub = self._readers.create_subscription(cls, name, _never_called, qos, raw=True)
            self.subs[name] = sub
            self._subs[name] = (sub, cid)
            self.get_logger().info(f"recording {name} [{typ}] ({'reliable' if reliable else 'best effort'}"
                                   f"{', latched' if latched else ''})")

    def _note_description(self, data: bytes) -> None:
        """Provenance from the recorded static description: its bridge id, unless set as a parameter."""
        if self._bridge_param:
            return
        try:
            bid = json.loads(deserialize_message(data, String).data).get("bridge_id")
        except (ValueError, AttributeError, TypeError):
            return
        if bid:
            self.writer.metadata["bridge_id"] = str(bid)  # in metadata.yaml custom_data at close

    def _note_frame(self, name: str, data: bytes, t: int) -> None:
        """Keep a recorded frame part; write /tf_static once every part is there (see module docstring)."""
        if self._tf_parts is None:
            return
        self._tf_parts.setdefault(name, (bytes(data), t))
        if len(self._tf_parts) == len(_FRAME_PARTS):
            self._write_tf_static()

    def _write_tf_static(self) -> None:
        """One TFMessage of the recorded frame parts on /tf_static (at most once; a part that cannot be read
        is named on /diagnostics and left out)."""
        parts, times = {}, []
        for name, (data, t) in (self._tf_parts or {}).items():
            try:
                parts[_FRAME_PARTS[name]] = deserialize_message(data, message_class(self._types[name]))
            except Exception as exc:  # noqa: BLE001 - a malformed part: left out, named
                self.health.fault("tf_static", f"{name} left out of /tf_static: {exc}")
                continue
            times.append(t)
        self._tf_parts = None
        if "bridge" not in parts:
            return
        if "description" not in parts:  # the sensor poses have no names without it
            parts.pop("sensors", None)
            parts.pop("anemometers", None)
        try:
            frames = tf_static.static_transforms(**parts)
        except ValueError as exc:
            self.health.fault("tf_static", f"/tf_static not written: {exc}")
            return
        cid = self.writer.add_topic(TF_STATIC_TOPIC, tf_static.TF_MESSAGE_TYPE, qos=[tf_static.TF_STATIC_QOS])
        self.writer.write(cid, tf_static.encode(frames), min(times))
        self.counts[TF_STATIC_TOPIC] = 1
        self.total += 1
        self.get_logger().info(f"wrote {TF_STATIC_TOPIC} with {len(frames)} static frames")

    def _drain(self) -> None:
        """Take every queued message of every subscription (batch path: no executor overhead per message)."""
        if self.writer is None:
            return
        write = self.writer.write
        counts = self.counts
        sim = self._sim
        now = self._rclock.now
        last_t = self._last_t
        for name, (sub, cid) in self._subs.items():
            n = 0
            last = last_t.get(cid, 0)
            with sub.handle:
                take = sub.handle.take_message
                typ = sub.msg_type
                while True:
                    r = take(typ, True)
                    if r is None:
                        break
                    data, info = r
                    t = now().nanoseconds if sim else info["received_timestamp"]
                    if t < last:  # log times never step back within a topic (rmw stamps can, by us)
                        t = last
                    last = t
                    write(cid, data, t, info["source_timestamp"])
                    n += 1
                    if n >= 20000:
                        break
            last_t[cid] = last
            if n:
                counts[name] += n
                self.total += n
                if name == DESCRIPTION_TOPIC:
                    self._note_description(data)
                if name in _FRAME_PARTS:
                    self._note_frame(name, data, last)
        if self.max_messages and self.total >= self.max_messages:
            self._finish("max_messages reached")

    def _tick(self) -> None:
        self.writer.flush_if_due()
        flushed = self.writer.flushed_messages
        if flushed != self._flushed:
            self._flushed = flushed
            print(f"[recorder] flushed {flushed}", flush=True)
        if self.max_duration and time.monotonic() - self._t_start >= self.max_duration:
            self._finish("max_duration_s reached")

    def _report(self) -> None:
        self.health.ok("recording", f"{self.total} messages on {len(self.counts)} topics",
                       {"messages": self.total, "topics": len(self.counts)})
        self.health.publish()

    def _finish(self, why: str) -> None:
        if self.stop is not None and not self.stop:
            self.get_logger().info(f"stopping: {why}")
            self.stop.set(0)

    def close(self) -> None:
        """Close the bag (summary, metadata.yaml) and print what was recorded."""
        if getattr(self, "writer", None) is None:
            return
        n = -1
        while n != self.total:  # what the middleware delivered but no timer took yet (a stop under load)
            n = self.total
            self._drain()
        if self._tf_parts:  # not every frame part came: /tf_static of the parts recorded
            self._write_tf_static()
        path = self.writer.close()
        print(f"[recorder] wrote {self.total} messages on {len(self.counts)} topics to {path}", flush=True)
        for name, n in sorted(self.counts.items()):
            print(f"[recorder]   {name}: {n}", flush=True)
        self.writer = None

    def destroy_node(self) -> None:
        self._readers.destroy_node()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """Console script ``recorder`` (``--ros-args -p output:=bag -p regex:='^/skewwind/'`` ...).

    Spins the recorder node with :func:`runtime.spin` (rclpy's EventsExecutor, as every node of the
    project), shuts down on SIGINT/SIGTERM or ``max_*`` and closes the bag. The recorder needs message info
    (the rmw receive time is the log time, the source time the publish time), and the EventsExecutor fails
    on raw subscriptions that take it (``SystemError: null argument to internal routine`` in rclpy 9); but
    no executor takes the recorder's messages: its subscriptions are on the ``recorder_readers`` node, which
    is never added to an executor, and the drain timer takes them with ``take_message``. The spun node has
    only timers and the diagnostics publisher.

    Exit codes: 0 closed cleanly, 2 bad configuration (the message names the parameter).
    """
    args = list(sys.argv if argv is None else ["recorder", *argv])
    if parameters.help_requested(args):  # the parameters, read from the declarations; no ROS started
        return print_out(parameters.help_text("recorder", [Recorder],
                                              (__doc__ or "").strip().splitlines()[0]))
    try:  # a missing, unreadable or malformed --params-file: one line, not rcl's traceback
        check_params_files(args)
    except (OSError, ValueError) as exc:
        print(f"[recorder] configuration error: {one_line(exc)}", file=sys.stderr, flush=True)
        return 2
    apply_loopback_profile()
    rclpy.init(args=args, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = runtime.StopFlag()
    runtime.install_signal_handlers(stop)
    node = None
    try:
        try:
            node = Recorder(stop)
        except (ValueError, InvalidParameterValueException, InvalidParameterTypeException) as exc:
            print(f"[skewwind] configuration error: {exc}", file=sys.stderr, flush=True)
            return 2
        runtime.spin([node], stop)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return stop.code


if __name__ == "__main__":
    sys.exit(main())
