"""Argument parsing of the ``skewwind`` subcommands: a parser whose errors are one line, and range-checked
argument types (a user error is one line on stderr and exit 2; see :mod:`skewwind_ros.cli.main`)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
import math
import os
import re
import sys

from skewwind_ros.configkit import ArgumentParser, ConfigError
from skewwind_ros.nodes.params_files import one_line

__all__ = ["Parser", "number", "positive_float", "nonneg_float", "finite_float", "positive_int",
           "nonneg_int", "probability", "debug_enabled", "one_line", "exit_code", "report"]


Parser = ArgumentParser  # one-line usage errors, exit 2 (the configkit's, so node commands share it)


def number(kind: type = float, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
           le: float | None = None, unit: str = "") -> Callable[[str], float | int]:
    """An argparse ``type``: ``kind`` (float: finite) within the given bounds, else a one-line error."""
    what = "an integer" if kind is int else "a number"
    u = f" {unit}" if unit else ""

    def convert(text: str):
        try:
            x = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if kind is float and not math.isfinite(x):
            raise argparse.ArgumentTypeError(f"{text!r}: must be finite")
        for bound, ok, op in ((gt, lambda a, b: a > b, ">"), (ge, lambda a, b: a >= b, ">="),
                              (lt, lambda a, b: a < b, "<"), (le, lambda a, b: a <= b, "<=")):
            if bound is not None and not ok(x, bound):
                raise argparse.ArgumentTypeError(f"{text}: must be {op} {bound:g}{u}")
        return x

    convert.__name__ = kind.__name__
    return convert


positive_float = number(float, gt=0)
nonneg_float = number(float, ge=0)
finite_float = number(float)
positive_int = number(int, ge=1)
nonneg_int = number(int, ge=0)
probability = number(float, ge=0, le=1)


def regex(text: str) -> str:
    """argparse type: a regular expression (``re`` syntax, as rosbag2's ``--regex``), refused if it does
    not compile."""
    try:
        re.compile(text)
    except re.error as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a regular expression ({exc})") from None
    return text


def debug_enabled() -> bool:
    """``skewwind --debug`` (which sets it) or ``SKEWWIND_DEBUG=1``: show tracebacks."""
    return os.environ.get("SKEWWIND_DEBUG", "").strip().lower() not in ("", "0", "false", "no")


def exit_code(exc: BaseException) -> int:
    """2 for what the user gave (a missing or existing path, a refused configuration), 1 for what the data
    did (a bag nothing can be read from, a failed analysis)."""
    user = (FileNotFoundError, FileExistsError, NotADirectoryError, IsADirectoryError, PermissionError,
            ConfigError)
    return 2 if isinstance(exc, user) else 1


def report(prog: str, exc: BaseException, code: int = 2) -> int:
    """Inside an ``except`` block: re-raise with ``--debug``, else print ``<prog>: <message>`` (one line)
    and return ``code``."""
    if debug_enabled():
        raise exc
    print(f"{prog}: {one_line(exc)}", file=sys.stderr)
    return code
