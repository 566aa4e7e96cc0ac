"""Test helper process: publish N numbered Imu messages on each of the given topics (message k carries k in
linear_acceleration.x), once every topic of WAIT has a subscriber; then wait until all were acknowledged.

usage: python bag_topics_pub.py N TOPIC[,TOPIC...] WAIT[,WAIT...]
"""

import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from skewwind_ros import msgs

n_msgs, topics, wait = int(sys.argv[1]), sys.argv[2].split(","), set(sys.argv[3].split(","))
rclpy.init()
node = Node("bag_topics_pub")
q = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
pubs = {t: node.create_publisher(msgs.Imu, t, q) for t in topics}
t0 = time.time()
while any(pubs[t].get_subscription_count() == 0 for t in wait):
    rclpy.spin_once(node, timeout_sec=0.01)
    if time.time() - t0 > 60:
        sys.exit(3)
for k in range(n_msgs):
    for p in pubs.values():
        p.publish(msgs.imu_from_accel([k, 0, 0], k, "s"))
for t in wait:
    pubs[t].wait_for_all_acked(Duration(seconds=20))
print(f"done {n_msgs}", flush=True)
node.destroy_node()
rclpy.shutdown()
