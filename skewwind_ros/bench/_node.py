"""An rclpy node of the caller's own, in a context of its own: the benchmarks' measuring node and the tests'
collector node (test/twin/twin_ros_helpers.ros_node) are this one harness."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from skewwind_ros.nodes.rosenv import apply_ros_environment


@contextmanager
def bench_node(env: dict, name: str = "bench") -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """Node ``name`` and its executor in a context of their own, with ``env``'s ROS environment (domain,
    discovery: ``rosenv.DISCOVERY_VARS``) applied while it lives; everything torn down on exit, the previous
    environment restored."""
    restore_env = apply_ros_environment(env)
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(name, context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        yield node, ex
    finally:
        ex.remove_node(node)
        node.destroy_node()
        ex.shutdown()
        rclpy.shutdown(context=ctx)
        restore_env()
