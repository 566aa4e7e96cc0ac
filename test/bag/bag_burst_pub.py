"""Test helper process: a fast burst into a recorder, as the twin's lockstep writers send it.

usage: python bag_burst_pub.py N_SAMPLES N_TABLES
Publishes N_SAMPLES numbered Imu messages on /burst/acc and N_TABLES 200 x 12 float64 tables (19 kB each,
a structure/motion block) on /burst/table as fast as possible, reliable keep-all (the lockstep QoS), with
the project's DDS profile (nodes/dds_profile.py). A refused publish (writer history full for the profile's
max_blocking_time) is counted and sent again. Then waits until every sample is acknowledged (a reliable
writer's unacknowledged samples die with it) and prints ``done <acc> <tables> refused <n> acked <bool>``.
"""

import sys

import numpy as np
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.node import Node

from skewwind_ros import msgs
from skewwind_ros.msgs import qos
from skewwind_ros.nodes.dds_profile import apply_loopback_profile

n_samples, n_tables = int(sys.argv[1]), int(sys.argv[2])
apply_loopback_profile()
rclpy.init()
node = Node("bag_burst_pub")
pa = node.create_publisher(msgs.Imu, "/burst/acc", qos.LOCKSTEP)
pt = node.create_publisher(msgs.PointCloud2, "/burst/table", qos.LOCKSTEP)
while pa.get_subscription_count() == 0 or pt.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.01)  # the test's timeout bounds this
print("matched", flush=True)
table = np.random.default_rng(0).normal(size=(1, 200, 12))
fields = tuple(f"f{i}" for i in range(12))
refused = 0


def send(pub, m) -> None:
    global refused
    while True:
        try:
            pub.publish(m)
            return
        except RCLError:
            refused += 1


every = max(1, n_samples // max(n_tables, 1))
k_t = 0
for k in range(n_samples):
    send(pa, msgs.imu_from_accel([k, 0, 0], k + 1, "s"))
    if k % every == 0 and k_t < n_tables:
        send(pt, msgs.table_to_cloud(table, fields, k_t + 1, "bridge"))
        k_t += 1
acked = pa.wait_for_all_acked(Duration(seconds=120)) and pt.wait_for_all_acked(Duration(seconds=120))
print(f"done {n_samples} {k_t} refused {refused} acked {acked}", flush=True)
node.destroy_node()
rclpy.shutdown()
