"""Test helper process: set a boolean parameter of a running node (what ``ros2 param set`` does).

usage: python bag_param_set.py NODE NAME true|false
"""

import sys

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

target, name, value = sys.argv[1], sys.argv[2], sys.argv[3] == "true"
rclpy.init()
node = Node("bag_param_set")
client = AsyncParameterClient(node, target)
if not client.wait_for_services(timeout_sec=60.0):
    sys.exit(3)
future = client.set_parameters([Parameter(name, Parameter.Type.BOOL, value)])
rclpy.spin_until_future_complete(node, future, timeout_sec=60.0)
res = future.result()
ok = res is not None and all(r.successful for r in res.results)
print("set" if ok else f"refused {res}", flush=True)
node.destroy_node()
rclpy.shutdown()
sys.exit(0 if ok else 4)
