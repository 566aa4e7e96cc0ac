"""Shared pytest fixtures.

``ros_env``: environment for real node processes, with discovery kept on loopback and a ROS_DOMAIN_ID leased
for the test (``skewwind_ros.nodes.rosenv.lease_domain``: no other test, test run, benchmark or
``skewwind run`` on this machine holds it while the test runs).
"""

from __future__ import annotations

import os

import pytest

# One BLAS thread for the whole session and every process it starts (as the node supervisor, ``skewwind run``
# and the benchmarks do): small products, and on 2 shared cores a second BLAS thread only spins against the
# other processes (measured beside the other test runs at load ~10: estimation core+stream+ssi tests 38 s ->
# 15 s wall, 17.5 -> 7.8 s CPU). Set here, before anything in the session imports numpy; a caller's own
# setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


@pytest.fixture
def ros_env(tmp_path):
    """A copy of ``os.environ`` for starting ROS node processes in isolation.

    Sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a ROS_DOMAIN_ID leased for the duration of the test (in
    1..100, see ``rosenv.FIRST_DOMAIN``), the log directory under the test's tmp_path, and unbuffered Python
    output.
    """
    pytest.importorskip("rclpy")
    from skewwind_ros.nodes.rosenv import lease_domain

    with lease_domain() as lease:
        env = lease.env(os.environ)
        env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
        env["PYTHONUNBUFFERED"] = "1"
        yield env
