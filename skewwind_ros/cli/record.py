"""Record topics (names and/or regex, discovered from the graph) into a rosbag2 MCAP bag (recorder node).

Options under rosbag2's names (``ros2 bag record``, Kilted) beside this project's own: ``-a/--all``
(``--all-topics``), ``--topics``, ``-e/--regex``, ``--exclude-regex``, ``--exclude-topics``, ``-o/--output``,
``-d/--max-bag-duration`` and ``-b/--max-bag-size`` (file splitting); ``--overwrite`` is this project's
(rosbag2 refuses an existing output folder). docs/bag.md "Recorder node" lists them side by side.
"""

from __future__ import annotations

import argparse
import re

from skewwind_ros.cli._args import Parser, nonneg_float, nonneg_int, number, positive_float, regex
from skewwind_ros.nodes.recorder import main as node_main

#: never recorded unless asked for by name (as the recorder node's default exclude_regex)
DEFAULT_EXCLUDE = r"^/(rosout|parameter_events)$"


def ros_params(args: argparse.Namespace) -> list[str]:
    """The recorder node's ``-p`` values from parsed options."""
    topics = [*(args.topics or []), *(args.topic_list or [])]
    if args.all and (topics or args.regex):
        raise ValueError("--all records every topic: give it without topic names or --regex")
    split_mb = float(args.split_size_mb)
    if args.max_bag_size:
        split_mb = args.max_bag_size / 1e6
    split_s = float(args.max_bag_duration if args.max_bag_duration else args.split_duration_s)
    excl = [DEFAULT_EXCLUDE]
    if args.exclude_regex:
        excl.append(args.exclude_regex)
    excl += [f"^{re.escape(t)}$" for t in args.exclude_topics or []]
    p = [f"compression:={args.compression}", f"chunk_interval_s:={float(args.chunk_interval_s)}",
         f"split_size_mb:={split_mb}", f"split_duration_s:={split_s}",
         f"max_duration_s:={float(args.max_duration_s)}", f"seed:={int(args.seed)}",
         f"exclude_regex:={'|'.join(excl)}", f"overwrite:={'true' if args.overwrite else 'false'}"]
    if args.output:
        p.append(f"output:={args.output}")
    if topics:
        p.append("topics:=[" + ",".join(f"'{t}'" for t in topics) + "]")
    if args.regex:
        p.append(f"regex:={args.regex}")
    if args.bridge_id:
        p.append(f"bridge_id:={args.bridge_id}")
    if args.config_file:
        p.append(f"config_file:={args.config_file}")
    if args.use_sim_time:
        p.append("use_sim_time:=true")
    return p


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="skewwind record", description=__doc__.split("\n", 1)[0])
    ap.add_argument("topics", nargs="*", help="exact topic names (none and no --regex: every topic)")
    ap.add_argument("--topics", dest="topic_list", nargs="+", metavar="TOPIC",
                    help="exact topic names (rosbag2's --topics; same as the positional names)")
    ap.add_argument("-a", "--all", "--all-topics", dest="all", action="store_true",
                    help="every topic (rosbag2's -a/--all; also what no names and no regex mean)")
    ap.add_argument("-e", "--regex", type=regex, help="also record topics matching this regex")
    ap.add_argument("--exclude-regex", type=regex,
                    help="never record topics matching this regex (on top of /rosout, /parameter_events)")
    ap.add_argument("--exclude-topics", nargs="+", metavar="TOPIC", help="never record these topics")
    ap.add_argument("-o", "--output", help="bag folder to create (default skewwind_<UTC time>)")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the bag in a non-empty output folder (not a rosbag2 option)")
    ap.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    ap.add_argument("--chunk-interval-s", type=positive_float, default=1.0, help="crash-loss bound [s]")
    ap.add_argument("--split-size-mb", type=nonneg_float, default=0.0)
    ap.add_argument("-b", "--max-bag-size", type=nonneg_int, default=0,
                    help="split files at this size [bytes] (rosbag2's name; 0: never)")
    ap.add_argument("--split-duration-s", type=nonneg_float, default=0.0)
    ap.add_argument("-d", "--max-bag-duration", type=nonneg_float, default=0.0,
                    help="split files after this much log time [s] (rosbag2's name; 0: never)")
    ap.add_argument("--max-duration-s", type=nonneg_float, default=0.0, help="stop after this wall time [s]")
    ap.add_argument("--seed", type=number(int, ge=-1), default=-1,
                    help="provenance: seed of the recorded run")
    ap.add_argument("--bridge-id", default="", help="provenance: bridge model id")
    ap.add_argument("--config-file", default="", help="provenance: configuration file (hashed)")
    ap.add_argument("--use-sim-time", action="store_true", help="log times from /clock")
    args = ap.parse_args(argv)
    p = ros_params(args)
    return node_main(["--ros-args", *sum((["-p", x] for x in p), [])])
