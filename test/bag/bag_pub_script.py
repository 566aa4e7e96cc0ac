"""Test helper process: publish N numbered Imu + Vector3Stamped messages (and the latched description).

usage: python bag_pub_script.py N RATE_HZ [PREFIX]   (RATE_HZ 0 = as fast as possible; N 0 = until killed)
Message k carries k in linear_acceleration.x / vector.x and stamp k ns. Waits for subscribers first.
"""

import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from skewwind_ros import msgs
from skewwind_ros.contract import DESCRIPTION_TOPIC
from skewwind_ros.nodes.dds_profile import apply_loopback_profile

n_msgs, rate = int(sys.argv[1]), float(sys.argv[2])
prefix = sys.argv[3] if len(sys.argv) > 3 else "/test"
apply_loopback_profile()  # as every node of the project: writers wait 5 s for a busy reader (dds_profile.py)
rclpy.init()
node = Node("bag_test_pub")
q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
lat = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
pa = node.create_publisher(msgs.Imu, f"{prefix}/acc", q)
pb = node.create_publisher(msgs.Vector3Stamped, f"{prefix}/wind", q)
if prefix == "/test":  # the latched static description of the contract (one publisher only)
    pd = node.create_publisher(msgs.String, DESCRIPTION_TOPIC, lat)
    pd.publish(msgs.json_string({"bridge_id": "test_bridge", "sensors": []}))
t0 = time.time()
while pa.get_subscription_count() == 0 or pb.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.01)
    if time.time() - t0 > 20:
        sys.exit(3)
print("matched", flush=True)
t0 = time.perf_counter()
k = 0
while n_msgs == 0 or k < n_msgs:
    pa.publish(msgs.imu_from_accel([k, 0, 0], k, "s"))
    pb.publish(msgs.vector3_stamped([k, 0, 0], k, "enu"))
    k += 1
    if rate > 0:
        dt = k / rate - (time.perf_counter() - t0)
        if dt > 0:
            time.sleep(dt)
el = time.perf_counter() - t0
print(f"done {k} {2 * k / el:.0f} msg/s", flush=True)
time.sleep(1.0)
node.destroy_node()
rclpy.shutdown()
