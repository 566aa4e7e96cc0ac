"""The ROS discovery environment of this process (``ROS_DOMAIN_ID``, ``ROS_AUTOMATIC_DISCOVERY_RANGE``),
set for an in-process rclpy context and restored afterwards (benchmarks and tests that talk to node
processes on their own domain)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
import os

#: the variables that decide which nodes an rclpy context discovers
DISCOVERY_VARS = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")


def apply_ros_environment(env: Mapping[str, str]) -> Callable[[], None]:
    """Copy :data:`DISCOVERY_VARS` from ``env`` into ``os.environ`` (those ``env`` has); returns the function
    that restores the previous values (unset ones are removed again)."""
    old = {k: os.environ.get(k) for k in DISCOVERY_VARS}
    os.environ.update({k: str(env[k]) for k in DISCOVERY_VARS if k in env})

    def restore() -> None:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

    return restore
