"""All four twin nodes in one process and one (single-threaded) executor: the composed ROS mode.

    python -m skewwind_ros.nodes.composed --ros-args -p mode:=lockstep -p config:=config/twin.yaml

Global ``-p name:=value`` arguments reach every node (mode, config, seed, aero_mode); node-specific ones use
``-p <node>:<name>:=value``. The topics are the same as with separate processes; the three internal
streams (element wind, element forces, structure motion) are handed from node to node in-process
(:mod:`skewwind_ros.nodes.intra`) and reach the middleware only when something outside subscribes. For the
ROS-free in-process twin use ``skewwind run --composed``.
"""

from __future__ import annotations

import sys

from skewwind_ros.nodes.aero_forces import AeroForcesNode
from skewwind_ros.nodes.anemometer import AnemometerNode
from skewwind_ros.nodes.flutter_monitor import FlutterMonitorNode
from skewwind_ros.nodes.intra import COMPOSED_TOPICS
from skewwind_ros.nodes.runtime import run_nodes
from skewwind_ros.nodes.structure import StructureNode


def main(argv: list[str] | None = None) -> int:
    return run_nodes([lambda stop: StructureNode(stop), lambda stop: AeroForcesNode(stop),
                      lambda stop: FlutterMonitorNode(stop), lambda stop: AnemometerNode(stop)], argv,
                     intra_topics=COMPOSED_TOPICS)


if __name__ == "__main__":
    sys.exit(main())
