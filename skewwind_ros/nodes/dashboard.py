"""``dashboard`` node: serves the live web dashboard on 127.0.0.1 from ROS subscriptions or a zenoh bridge.

Usage::

    dashboard [--config config/dashboard.yaml] [--host IP] [--port N] [--source ros|zenoh]
              [--connect tcp/HOST:PORT] [--bridge-id ID] [--ros-args ...]

Prints ``dashboard: serving http://HOST:PORT/`` once the page is up (port 0 = any free port). Read-only:
no services, no parameter services, no write routes (docs/dashboard.md).
"""

from __future__ import annotations

import signal
import sys
import threading
import time

from skewwind_ros.configkit import ArgumentParser
from skewwind_ros.dashboard.config import ConfigError, DashboardConfig, load_yaml, split_ros_args
from skewwind_ros.dashboard.server import DashboardServer
from skewwind_ros.dashboard.state import DashboardState
from skewwind_ros.dashboard.topics import apply_message, message_class
from skewwind_ros.dashboard.zenoh_io import RemoteState, ZenohSource, open_session
from skewwind_ros.nodes.dds_profile import apply_loopback_profile
from skewwind_ros.nodes.params_files import check_params_files, one_line


def parse_args(argv: list[str]) -> tuple[DashboardConfig, list[str]]:
    """Dashboard config from ``--config`` plus command-line overrides; returns (config, ROS args)."""
    argv, ros_args = split_ros_args(argv)
    ap = ArgumentParser(prog="dashboard", description=__doc__.splitlines()[0])  # one-line usage errors
    ap.add_argument("--config", help="YAML file with a 'dashboard:' section (default: built-in defaults)")
    ap.add_argument("--host", help="bind address (default 127.0.0.1)")
    ap.add_argument("--port", type=int, help="TCP port (0 = any free port)")
    ap.add_argument("--source", choices=("ros", "zenoh"))
    ap.add_argument("--bridge-id", help="with --source zenoh: bridge id to subscribe")
    ap.add_argument("--connect", action="append", help="with --source zenoh: endpoint to connect to")
    ap.add_argument("--zenoh-mode", choices=("raw", "state"),
                    help="with --source zenoh: decode raw CDR (needs ROS messages) or poll the bridge's "
                         "state (no ROS needed)")
    ap.add_argument("--window-s", type=float, help="statistics window [s]")
    a = ap.parse_args(argv)
    d: dict = {}
    src = a.config or "<command line>"
    if a.config:
        d = dict(load_yaml(a.config, "dashboard"))
    for key, val in (("host", a.host), ("port", a.port), ("source", a.source), ("bridge_id", a.bridge_id),
                     ("window_s", a.window_s), ("zenoh_mode", a.zenoh_mode)):
        if val is not None:
            d[key] = val
    if a.connect:
        z = dict(d.get("zenoh") or {})
        z["connect"] = a.connect
        d["zenoh"] = z
    return DashboardConfig.from_dict(d, src), ros_args


def _decode(type_name: str, payload: bytes):
    # lazy: the dashboard runs without ROS (zenoh modes): rclpy only on its ROS path
    from rclpy.serialization import deserialize_message

    return deserialize_message(payload, message_class(type_name))


def _run_ros(cfg: DashboardConfig, state: DashboardState, server: DashboardServer,
             ros_args: list[str], stop: threading.Event) -> int:
    # lazy: the dashboard runs without ROS (zenoh modes): rclpy only on its ROS path
    import rclpy
    from rclpy.node import Node

    # lazy: loads rclpy; the dashboard runs without ROS
    from skewwind_ros.dashboard.ros_io import ContractSubscriber, drain_spin

    class DashboardNode(Node):
        def __init__(self):
            super().__init__("skewwind_dashboard", start_parameter_services=False)
            self._warned: dict[str, float] = {}

            def handle(topic, spec, sid, msg):
                try:
                    apply_message(state, spec, sid, msg)
                except ValueError as exc:
                    state.reject(topic, str(exc))
                    now = time.monotonic()
                    if now - self._warned.get(topic, -1e9) > 10.0:
                        self._warned[topic] = now
                        self.get_logger().warning(f"rejected a message on {topic}: {exc}")
                server.notify()

            self.contract = ContractSubscriber(self, handle, poll_s=cfg.topic_poll_s, timer=False)

    if stop.is_set():  # Ctrl-C while rclpy was loading
        return 0
    apply_loopback_profile()
    rclpy.init(args=["dashboard", *ros_args], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    try:
        node = DashboardNode()
        try:
            # one wait serves every message that arrived meanwhile (no batching pause: latency matters here)
            drain_spin(node, node.contract, stop.is_set, [], batch_s=0.0)
        finally:
            node.contract.close()
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


def _run_zenoh(cfg: DashboardConfig, state: DashboardState, server: DashboardServer,
               stop: threading.Event) -> int:
    session = open_session(cfg.zenoh)
    try:
        if cfg.zenoh_mode == "state":  # no ROS here: serve the bridge's own snapshots
            remote = RemoteState(session, cfg.bridge_id)
            server.broadcaster.state = remote
            while not stop.is_set():
                remote.poll()
                server.notify()
                stop.wait(cfg.state_poll_s)
            remote.close()
        else:
            src = ZenohSource(session, cfg.bridge_id, state, _decode, on_update=server.notify)
            src.prime()
            while not stop.wait(0.5):
                pass
            src.close()
    finally:
        session.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg, ros_args = parse_args(argv)
    except ConfigError as exc:
        print(f"dashboard: configuration error: {exc}", file=sys.stderr)
        return 2
    try:  # a missing, unreadable or malformed --params-file: one line, not rcl's traceback
        check_params_files(ros_args)
    except (ConfigError, OSError) as exc:
        print(f"dashboard: configuration error: {one_line(exc)}", file=sys.stderr)
        return 2
    state = DashboardState(window_s=cfg.window_s, max_alarms=cfg.max_alarms, stale_after_s=cfg.stale_after_s,
                           estimated_sensors=cfg.estimated_sensors or None)
    try:
        server = DashboardServer(state, host=cfg.host, port=cfg.port, max_clients=cfg.max_clients,
                                 allowed_hosts=cfg.allowed_hosts, min_interval_s=cfg.min_push_interval_s)
    except OSError as exc:
        print(f"dashboard: cannot bind {cfg.host}:{cfg.port}: {exc}", file=sys.stderr)
        return 2
    # SIGINT/SIGTERM set ``stop`` from here on, before the page is announced: a Ctrl-C while the source
    # still starts (rclpy or zenoh loading) ends the same clean way as one while it serves
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    server.start()
    print(f"dashboard: serving {server.url} (source: {cfg.source})", flush=True)
    try:
        if cfg.source == "zenoh":
            return _run_zenoh(cfg, state, server, stop)
        return _run_ros(cfg, state, server, ros_args, stop)
    finally:
        server.stop()


__all__ = ["main", "parse_args"]

if __name__ == "__main__":
    sys.exit(main())
