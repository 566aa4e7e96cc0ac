"""Run the performance benchmarks (all areas, or those named) and print measured ratios.

Options other than ``--quick`` go to the benchmark of the one area named (``skewwind bench bag
--lockstep-only --runs 3``, ``skewwind bench twin --issue``)."""

from __future__ import annotations

import importlib
import pkgutil

import skewwind_ros.bench as _bench_pkg
from skewwind_ros.cli._args import Parser


def _areas() -> list[str]:
    return sorted(i.name for i in pkgutil.iter_modules(_bench_pkg.__path__) if not i.name.startswith("_"))


def main(argv: list[str] | None = None) -> int:
    areas = _areas()
    ap = Parser(prog="skewwind bench", description=__doc__)
    ap.add_argument("areas", nargs="*", help=f"areas to run (default all: {', '.join(areas)})")
    ap.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    args, extra = ap.parse_known_args(argv)
    unknown = sorted(set(args.areas) - set(areas))
    if unknown:
        ap.error(f"unknown benchmark area(s) {unknown}; choose from {areas}")
    if extra and len(args.areas) != 1:
        ap.error(f"options {extra} go to one area's benchmark: name exactly one area (e.g. "
                 f"skewwind bench twin {' '.join(extra)})")
    rc = 0
    for area in args.areas or areas:
        print(f"\n=== skewwind bench {area} ===", flush=True)
        mod = importlib.import_module(f"skewwind_ros.bench.{area}")
        rc |= int(mod.main((["--quick"] if args.quick else []) + extra) or 0)
    return rc
