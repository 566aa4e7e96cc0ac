"""Helpers of the twin's process tests: a small twin config, a supervisor of real node processes, and an
in-test rclpy collector node (always shut down and every process killed, even on failure)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
import threading
import time

import yaml

from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict

ROOT = Path(__file__).resolve().parents[2]


def small_config(tmp_path, **twin) -> Path:
    """A twin YAML for tests: default bridge and storm, 20 modes, short stream hop."""
    base = yaml.safe_load((ROOT / "config" / "twin.yaml").read_text())
    base["twin"].update({"duration_s": 10.0, "spinup_s": 0.0, "n_modes": 20, "stream_hop_s": 30.0})
    base["twin"].update(twin)
    p = tmp_path / "twin_test.yaml"
    p.write_text(yaml.safe_dump(base))
    return p


@contextlib.contextmanager
def supervised(nodes: list[dict], env: dict, tmp_path):
    """Start ``nodes`` (supervisor node dicts) with ``env``; yields (supervisor, log buffer); stops all."""
    cfg = config_from_dict({"nodes": nodes, "restart": {"max_restarts": 3, "backoff_s": 0.2},
                            "log_dir": str(tmp_path / "logs")}, ROOT)
    buf = io.StringIO()
    sup = Supervisor(cfg, env=env, echo=buf)
    stop = threading.Event()

    def watch():
        while not stop.is_set():
            sup.poll()
            stop.wait(0.1)

    sup.start()
    th = threading.Thread(target=watch, daemon=True)
    th.start()
    try:
        yield sup, buf
    finally:
        stop.set()
        th.join(timeout=5)
        sup.stop()


def ros_node(env: dict, name: str = "collector"):
    """An rclpy context + node in this process on the test's ROS domain (``env``'s, loopback discovery):
    the benchmarks' harness (``skewwind_ros.bench._node.bench_node``), a context manager of (node,
    executor)."""
    # lazy: rclpy only where a test has it (the importers skip without it)
    from skewwind_ros.bench._node import bench_node

    return bench_node(env, name)


def spin_until(ex, cond, timeout: float, step: float = 0.02) -> bool:
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        ex.spin_once(timeout_sec=step)
        if cond():
            return True
    return False


def node_args(cfg_path: Path, mode: str = "lockstep", **params) -> list[str]:
    out = ["-p", f"mode:={mode}", "-p", f"config:={cfg_path}"]
    for k, v in params.items():
        out += ["-p", f"{k}:={v}"]
    return out
