"""Replay a bag (timed, rate, window, loop, filters, remap, /clock, fast or lockstep): the replay node.

Options under rosbag2's names (``ros2 bag play``, Kilted) beside this project's own: ``-r/--rate``,
``-l/--loop``, ``-p/--start-paused`` (resume: ``ros2 param set /replay paused false``), ``-d/--delay``,
``--clock [HZ]`` (opt-in as in rosbag2: no /clock unless asked, 40 Hz when no rate is given),
``--start-offset``, ``--topics``, ``-e/--regex``, ``--exclude-regex``, ``--exclude-topics``, ``-m/--remap``.
docs/bag.md "Replay node" lists them side by side.
"""

from __future__ import annotations

import argparse
import re

from skewwind_ros.cli._args import Parser, nonneg_float, positive_float, regex
from skewwind_ros.nodes.replay import main as node_main

#: rosbag2's --clock without a value [Hz]
CLOCK_DEFAULT_HZ = 40.0


def ros_args(args: argparse.Namespace) -> list[str]:
    """``--ros-args -p ...`` for the replay node from parsed options."""
    clock = args.clock is not None and not args.no_clock
    p = [f"bag:={args.bag}", f"mode:={args.mode}", f"rate:={float(args.rate)}",
         f"start_offset_s:={float(args.start)}", f"end_time_s:={float(args.end)}",
         f"loop:={'true' if args.loop else 'false'}", f"block_s:={float(args.block_s)}",
         f"publish_clock:={'true' if clock else 'false'}",
         f"wait_for_subscribers_s:={float(args.wait_subscribers)}", f"delay_s:={float(args.delay)}",
         f"paused:={'true' if args.start_paused else 'false'}"]
    if clock:  # rosbag2: HZ per wall second; here every rate/HZ s of bag time (at message times)
        p.append(f"clock_period_s:={float(args.rate) / float(args.clock)}")
    if args.topics:
        p.append("topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]")
    if args.regex:
        p.append(f"topics_regex:={args.regex}")
    excl = ([args.exclude_regex] if args.exclude_regex else []) + [
        f"^{re.escape(t)}$" for t in args.exclude_topics or []]
    if excl:
        p.append(f"exclude_regex:={'|'.join(excl)}")
    if args.remap:
        p.append("remap:=[" + ",".join(f"'{r}'" for r in args.remap) + "]")
    if args.report:
        p.append(f"report_file:={args.report}")
    return ["--ros-args", *sum((["-p", x] for x in p), [])]


def main(argv: list[str] | None = None) -> int:
    ap = Parser(prog="skewwind replay", description=__doc__.split("\n", 1)[0])
    ap.add_argument("bag", help="bag folder or .mcap file")
    ap.add_argument("--mode", choices=["timed", "fast", "lockstep"], default="timed")
    ap.add_argument("-r", "--rate", type=positive_float, default=1.0, help="time scale of timed mode")
    ap.add_argument("--start", "--start-offset", dest="start", type=nonneg_float, default=0.0,
                    help="start offset after the first message [s] (rosbag2's --start-offset)")
    ap.add_argument("--end", type=nonneg_float, default=0.0,
                    help="end time after the first message [s] (0: end)")
    ap.add_argument("-l", "--loop", action="store_true", help="replay again and again")
    ap.add_argument("-p", "--start-paused", action="store_true",
                    help="start paused; resume with 'ros2 param set /replay paused false'")
    ap.add_argument("-d", "--delay", type=nonneg_float, default=0.0,
                    help="wait this long before playing (each loop) [s]")
    ap.add_argument("--clock", type=positive_float, nargs="?", const=CLOCK_DEFAULT_HZ, default=None,
                    metavar="HZ", help=f"publish /clock from bag time, about HZ per second (default "
                    f"{CLOCK_DEFAULT_HZ:g} Hz); off unless given, as in rosbag2")
    ap.add_argument("--topics", nargs="*", help="exact topics to replay")
    ap.add_argument("-e", "--regex", type=regex, help="replay topics matching this regex")
    ap.add_argument("--exclude-regex", type=regex, help="never replay topics matching this regex")
    ap.add_argument("--exclude-topics", nargs="+", metavar="TOPIC", help="never replay these topics")
    ap.add_argument("-m", "--remap", nargs="*", help="'/from:=/to' entries")
    ap.add_argument("--block-s", type=positive_float, default=0.5,
                    help="bag time per block (fast, lockstep) [s]")
    ap.add_argument("--no-clock", action="store_true",
                    help="do not publish /clock (the default now, as in rosbag2; kept for old scripts)")
    ap.add_argument("--wait-subscribers", type=nonneg_float, default=0.0,
                    help="wait for subscribers up to [s]")
    ap.add_argument("--report", help="write the loss report (JSON) here")
    args = ap.parse_args(argv)

    return node_main(ros_args(args))
