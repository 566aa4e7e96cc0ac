"""User errors of a process's command line, without importing ROS: the ``--params-file`` check before rcl
reads the file (the dashboard and zenoh_bridge processes call it before rclpy loads; the twin nodes through
:mod:`skewwind_ros.nodes.runtime`) and the one-line form of an error (nodes and the ``skewwind`` CLI)."""

from __future__ import annotations

from collections.abc import Sequence
import os

from skewwind_ros.configkit import ConfigError, load_yaml

__all__ = ["check_params_files", "one_line"]


def one_line(exc: BaseException) -> str:
    """The exception's message on one line (an OSError as ``<file>: <reason>``)."""
    if isinstance(exc, OSError) and exc.filename and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return " ".join(str(exc).split()) or type(exc).__name__


def check_params_files(args: Sequence[str]) -> None:
    """Refuse a ``--params-file`` that is missing, unreadable or not YAML before rcl reads it (rcl would end
    in a traceback): FileNotFoundError / PermissionError / ConfigError, one line naming the file."""
    args = list(args)
    for i, a in enumerate(args):
        if a != "--params-file":
            continue
        if i + 1 >= len(args) or args[i + 1].startswith("-"):
            raise ConfigError("--params-file", why="needs a file name after it")
        path = args[i + 1]
        if not os.path.exists(path):
            raise FileNotFoundError(2, "no such parameter file (--params-file)", path)
        if os.path.isdir(path):
            raise IsADirectoryError(21, "is a folder, not a parameter file (--params-file)", path)
        with open(path, "rb"):  # PermissionError names the file
            pass
        load_yaml(path, what="params file")
