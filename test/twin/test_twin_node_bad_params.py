"""A node started with an out-of-range parameter override exits 2 naming it (no traceback, no crash loop)."""

from __future__ import annotations

import subprocess
import sys

import pytest


@pytest.mark.ros
@pytest.mark.timeout(60)
@pytest.mark.parametrize(("node", "override", "name"), [
    ("anemometer", "window:=0", "window"),
    ("anemometer", "source:=teleport", "source"),
])
def test_bad_parameter_override_exits_2_naming_it(ros_env, node, override, name):
    proc = subprocess.run([sys.executable, "-m", f"skewwind_ros.nodes.{node}", "--ros-args", "-p", override],
                          env=ros_env, capture_output=True, text=True, timeout=45)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "configuration error" in proc.stderr
    assert name in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.ros
@pytest.mark.timeout(90)
def test_integer_value_for_a_float_parameter_is_taken_as_float(ros_env):
    """``-p duration_s:=1`` (an INTEGER to rcl) for a DOUBLE parameter: accepted as 1.0, the node runs."""
    proc = subprocess.run([sys.executable, "-m", "skewwind_ros.nodes.anemometer", "--ros-args",
                           "-p", "mode:=live", "-p", "duration_s:=1", "-p", "exit_when_done:=true",
                           "-p", "late_timeout_s:=3"],
                          env=ros_env, capture_output=True, text=True, timeout=80)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "configuration error" not in proc.stderr
