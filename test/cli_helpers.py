"""``skewwind ARGS`` run inside the test process: ``cli_in_process(args, capsys)``.

For tests of what a command computes and prints, not of its process boundary (exit codes of a real process,
signals, what a fresh interpreter imports: those tests start ``python -m skewwind_ros.cli.main``). The same
``main(argv)`` the ``skewwind`` entry point calls, its stdout and stderr read through pytest's ``capsys``;
it saves the ~1.2 CPU s of imports a child process pays before it starts the command.

Imported by name (``from cli_helpers import cli_in_process``): test/ is on ``sys.path`` (test/conftest.py).
"""

from __future__ import annotations

from collections.abc import Sequence
import os
import subprocess
from typing import Any


def cli_in_process(args: Sequence[Any], capsys) -> subprocess.CompletedProcess:
    """``skewwind *args`` by :func:`skewwind_ros.cli.main.main`; a ``CompletedProcess`` (returncode, stdout,
    stderr) as ``subprocess.run(..., capture_output=True, text=True)`` of the command gives."""
    from skewwind_ros.cli.main import main  # lazy: the CLI imports rclpy-backed bag readers

    argv = [str(a) for a in args]
    capsys.readouterr()  # what the test printed before is not the command's
    debug = os.environ.get("SKEWWIND_DEBUG")
    try:
        code = main(argv)
    finally:  # --debug sets it for the command's own child processes: not for the rest of the session
        if debug is None:
            os.environ.pop("SKEWWIND_DEBUG", None)
        else:
            os.environ["SKEWWIND_DEBUG"] = debug
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(["skewwind", *argv], code, out, err)
