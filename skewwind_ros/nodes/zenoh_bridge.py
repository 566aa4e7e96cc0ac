"""``zenoh_bridge`` node: republishes the twin's contract topics to zenoh (raw CDR and JSON summaries).

Usage::

    zenoh_bridge [--config config/zenoh_bridge.yaml] [--bridge-id ID] [--listen EP] [--connect EP]
                 [--ros-args ...]

Key expressions, encodings, the latest-state queryable and the liveliness tokens are described in
:mod:`skewwind_ros.dashboard.zenoh_io` and docs/dashboard.md. Read-only: nothing received over zenoh is
written into ROS (no zenoh subscriber feeds a ROS publisher, no services, no parameter services).

Messages arrive from rclpy as serialized CDR (``raw=True``): raw republishing forwards the bytes without
deserializing them; only the topics the summaries need are deserialized.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
import faulthandler
import signal
import sys
import time
from typing import Any

from skewwind_ros.dashboard.cdr import VECTOR_OFFSET, stamped_vector
from skewwind_ros.dashboard.config import BridgeConfig, ConfigError, load_yaml, split_ros_args
from skewwind_ros.dashboard.state import DashboardState
from skewwind_ros.dashboard.topics import TopicSpec, apply_message, message_class, select
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.params_files import check_params_files, one_line


def parse_args(argv: list[str]) -> tuple[BridgeConfig, list[str]]:
    """Bridge config from ``--config`` plus overrides; returns (config, ROS args)."""
    argv, ros_args = split_ros_args(argv)
    ap = argparse.ArgumentParser(prog="zenoh_bridge", description=__doc__.splitlines()[0])
    ap.add_argument("--config", help="YAML file with a 'zenoh_bridge:' section")
    ap.add_argument("--bridge-id")
    ap.add_argument("--listen", action="append", help="zenoh endpoint to listen on (replaces the config's)")
    ap.add_argument("--connect", action="append", help="zenoh endpoint to connect to (replaces the config's)")
    ap.add_argument("--no-summaries", action="store_true", help="raw topics only")
    ap.add_argument("--summary-period-s", type=float)
    ap.add_argument("--twin-timeout-s", type=float)
    a = ap.parse_args(argv)
    d = dict(load_yaml(a.config, "zenoh_bridge")) if a.config else {}
    src = a.config or "<command line>"
    if a.bridge_id is not None:
        d["bridge_id"] = a.bridge_id
    if a.no_summaries:
        d["summaries"] = False
    if a.summary_period_s is not None:
        d["summary_period_s"] = a.summary_period_s
    if a.twin_timeout_s is not None:
        d["twin_timeout_s"] = a.twin_timeout_s
    if a.listen is not None or a.connect is not None:
        z = dict(d.get("zenoh") or {})
        if a.listen is not None:
            z["listen"] = a.listen
        if a.connect is not None:
            z["connect"] = a.connect
        d["zenoh"] = z
    return BridgeConfig.from_dict(d, src), ros_args


def _to_state(st: DashboardState, spec: TopicSpec, sid: str | None, data: bytes,
              decode: Callable[[], Any]) -> None:
    """Apply one serialized (CDR) message of topic ``spec`` to the summaries' state ``st``.

    Per-sample streams read their stamp and vector in place (:mod:`~skewwind_ros.dashboard.cdr`); anything
    else, or an unusual encoding, goes through ``decode()`` (the deserialized message) and
    :func:`~skewwind_ros.dashboard.topics.apply_message`. Raises ValueError for a message the state refuses.
    """
    if spec.type_name in VECTOR_OFFSET:  # per-sample streams: read stamp + vector in place
        try:
            t, x, y, z = stamped_vector(data, spec.type_name)
        except ValueError:  # unusual encoding: take the general path
            apply_message(st, spec, sid, decode())
        else:
            if spec.role == "wind":
                st.add_wind(sid, t, (x, y, z))
            else:
                st.add_response(spec.role, spec.source, sid, t, (x, y, z))
    else:
        apply_message(st, spec, sid, decode())


def make_node(cfg: BridgeConfig, batch_s: float = 0.005):
    """The bridge node class (constructed with a :class:`~skewwind_ros.nodes.runtime.StopFlag`); built on
    call so rclpy and zenoh load only after the configuration was read (a config error is reported first)."""
    # lazy: rclpy and zenoh load only after the configuration was read (a config error is reported first)
    from rclpy.node import Node
    from rclpy.serialization import deserialize_message

    # lazy: loads rclpy/zenoh, as above
    from skewwind_ros.dashboard.ros_io import ContractSubscriber
    from skewwind_ros.dashboard.zenoh_io import BridgePublisher, open_session, raw_key

    class ZenohBridgeNode(Node):
        def __init__(self, stop):
            super().__init__("skewwind_zenoh_bridge", start_parameter_services=False)
            self.session = open_session(cfg.zenoh)
            self.state = DashboardState(window_s=cfg.window_s) if cfg.summaries else None
            self.pub = BridgePublisher(self.session, cfg.bridge_id, self.state, cfg.congestion_control)
            self._keys: dict[str, str] = {}
            self._classes: dict[str, type] = {}
            self._raw: dict[str, bool] = {}
            self._last_rx = -1e9
            self.n_too_large = 0
            self._warned: dict[str, float] = {}

            def want(topic, spec):
                self._raw[topic] = select(cfg.raw_topics, topic)
                if self._raw[topic]:
                    self._keys[topic] = raw_key(cfg.bridge_id, topic)
                self._classes[topic] = message_class(spec.type_name)
                return self._raw[topic] or self.state is not None

            self.contract = ContractSubscriber(self, self._on_msg, want=want, raw=True,
                                               poll_s=cfg.topic_poll_s, timer=False)
            self.get_logger().info(
                f"zenoh bridge {cfg.bridge_id!r}: listen {cfg.zenoh.listen}, connect {cfg.zenoh.connect}, "
                f"multicast scouting {'on' if cfg.zenoh.multicast_scouting else 'off'}")

        def _on_msg(self, topic, spec, sid, data: bytes):
            self._last_rx = time.monotonic()
            if len(data) > cfg.max_payload_bytes:
                self.n_too_large += 1
                self._warn(topic, f"message of {len(data)} bytes exceeds max_payload_bytes; not forwarded")
                return
            if self._raw.get(topic):
                self.pub.publish_raw(self._keys[topic], spec.type_name, data)
            st = self.state
            if st is None:
                return
            try:
                _to_state(st, spec, sid, data, lambda: deserialize_message(data, self._classes[topic]))
            except ValueError as exc:
                st.reject(topic, str(exc))
                self._warn(topic, f"rejected: {exc}")

        def _warn(self, topic, text):
            now = time.monotonic()
            if now - self._warned.get(topic, -1e9) > 10.0:
                self._warned[topic] = now
                self.get_logger().warning(f"{topic}: {text}")

        def tick(self):
            self.pub.set_twin_alive(time.monotonic() - self._last_rx < cfg.twin_timeout_s)
            if self.state is not None:
                self.pub.publish_summaries()

        def spin(self, stop):
            # lazy: loads rclpy/zenoh, as above
            from skewwind_ros.dashboard.ros_io import drain_spin

            drain_spin(self, self.contract, lambda: bool(stop), [(cfg.summary_period_s, self.tick)],
                       batch_s=batch_s)

        def close(self):
            counts = ", ".join(f"{k.split('/', 2)[2]} {n}" for k, n in sorted(self.pub.n_by_key.items()))
            self.get_logger().info(f"forwarded {self.pub.n_raw} raw messages ({counts or 'none'}), "
                                   f"{self.pub.n_summaries} summaries; {self.n_too_large} too large")
            self.contract.close()
            self.pub.close()
            self.session.close()

    return ZenohBridgeNode


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg, ros_args = parse_args(argv)
    except ConfigError as exc:
        print(f"zenoh_bridge: configuration error: {exc}", file=sys.stderr)
        return 2
    try:  # a missing, unreadable or malformed --params-file: one line, not rcl's traceback
        check_params_files(ros_args)
    except (ConfigError, OSError) as exc:
        print(f"zenoh_bridge: configuration error: {one_line(exc)}", file=sys.stderr)
        return 2

    # lazy: rclpy and zenoh load only after the configuration was read (a config error is reported first)
    import rclpy

    # lazy: loads rclpy, as above
    from skewwind_ros.nodes.runtime import StopFlag, install_signal_handlers

    faulthandler.register(signal.SIGUSR1)  # `kill -USR1 <pid>` prints every thread's stack (operations aid)

    apply_loopback_profile()
    rclpy.init(args=["zenoh_bridge", *ros_args], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = StopFlag()
    install_signal_handlers(stop)
    node = None
    try:
        node = make_node(cfg)(stop)
        print(f"zenoh_bridge: starting (bridge_id {cfg.bridge_id}, listen {cfg.zenoh.listen}, "
              f"connect {cfg.zenoh.connect})", flush=True)
        node.spin(stop)
    except KeyboardInterrupt:
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return stop.code


if __name__ == "__main__":
    sys.exit(main())
