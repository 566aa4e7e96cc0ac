"""Summarise a bag (rosbag2's 'ros2 bag info'): duration, size, topics, rates, QoS, provenance, loss."""

from __future__ import annotations

from skewwind_ros.bag.info import bag_info
from skewwind_ros.cli._args import Parser


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="skewwind info", description=__doc__)
    ap.add_argument("bag", help="bag folder (metadata.yaml + *.mcap) or a single .mcap file")
    ap.add_argument("-v", "--verbose", action="store_true",
                    help="also the offered QoS of every topic's publishers")
    ap.add_argument("-t", "--topic-name", action="store_true",
                    help="only the topic names, one per line (rosbag2's -t)")
    args = ap.parse_args(argv)
    info = bag_info(args.bag)  # FileNotFoundError / ValueError: one line, exit 2 (cli.main)
    if args.topic_name:
        print("\n".join(t.name for t in info.topics))
    else:
        print(info.text(verbose=args.verbose))
    return 0
