"""The ``skewwind`` command: one entry point, one subcommand per job.

Each subcommand lives in its own module ``skewwind_ros.cli.<name>`` exposing ``main(argv) -> int`` and a
one-line module docstring (shown in ``skewwind --help``). Subcommands are discovered, not hard-coded, so a
module that is not there is simply not offered. Only the chosen subcommand is imported: ``--help`` reads the
docstrings from the files with :mod:`ast` (importing every subcommand cost 0.7 s).

Errors: a user error (a bad argument, a refused configuration, a missing file) is one line on stderr and
exit 2; any other failure one line and exit 1. A traceback only with ``--debug`` (``skewwind --debug
<command>``, also accepted after the command, before a ``--``) or the environment variable
``SKEWWIND_DEBUG=1``. A reader of stdout that leaves early (``skewwind info BAG | head``) ends it quietly
with exit 141 (:mod:`skewwind_ros.nodes.stdout_pipe`).
"""

from __future__ import annotations

import ast
import importlib
import os
from pathlib import Path
import pkgutil
import sys

from skewwind_ros import __version__
import skewwind_ros.cli as _cli_pkg
from skewwind_ros.cli._args import debug_enabled, one_line
from skewwind_ros.nodes.stdout_pipe import silence_stdout, stdout_closed

#: module name -> subcommand name, where they differ (``import`` is a Python keyword).
_ALIASES = {"import_data": "import"}
_SKIP = {"main"}


def _subcommands() -> dict[str, str]:
    found = {}
    for info in pkgutil.iter_modules(_cli_pkg.__path__):
        if info.name in _SKIP or info.name.startswith("_"):
            continue
        found[_ALIASES.get(info.name, info.name)] = f"skewwind_ros.cli.{info.name}"
    return dict(sorted(found.items()))


def _summary(module: str) -> str:
    """First line of ``module``'s docstring, read from its file without importing it."""
    leaf = module.rsplit(".", 1)[1]
    path = Path(_cli_pkg.__file__).parent / f"{leaf}.py"
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"), str(path))) or ""
    return (doc.strip().splitlines() or [""])[0]


def _usage(subs: dict[str, str]) -> str:
    lines = ["usage: skewwind <command> [options]", "", "commands:"]
    for name, mod in subs.items():
        try:
            doc = _summary(mod)
        except Exception as exc:  # a broken module must not hide the others
            doc = f"(unavailable: {exc})"
        lines.append(f"  {name:<12} {doc}")
    lines.append("")
    lines.append("'skewwind <command> --help' describes each command.")
    return "\n".join(lines)


#: exceptions that mean "the user's input is wrong" (exit 2); ConfigError is a ValueError
USER_ERRORS = (ValueError, FileNotFoundError, FileExistsError, NotADirectoryError, IsADirectoryError,
               PermissionError)


def _take_debug(argv: list[str]) -> tuple[list[str], bool]:
    """Remove ``--debug`` (before any ``--``); True if it was there or SKEWWIND_DEBUG is set."""
    end = argv.index("--") if "--" in argv else len(argv)
    flag = "--debug" in argv[:end]
    head = [a for a in argv[:end] if a != "--debug"]
    if flag:
        os.environ["SKEWWIND_DEBUG"] = "1"  # the subcommand's own handlers (and its child processes) see it
    return head + argv[end:], debug_enabled()


def main(argv: list[str] | None = None) -> int:
    """``skewwind <command> ...``: the subcommand's exit code (2: a user error, one line on stderr)."""
    try:
        code = _main(argv)
        sys.stdout.flush()  # buffered output meets a closed pipe here, inside the try, not at exit
        return code
    except BrokenPipeError:  # `skewwind info BAG | head`: the reader left; quiet (nodes/stdout_pipe.py)
        if not stdout_closed():
            raise
        return silence_stdout()


def _main(argv: list[str] | None) -> int:
    argv, debug = _take_debug(list(sys.argv[1:] if argv is None else argv))
    subs = _subcommands()
    if not argv or argv[0] in {"-h", "--help", "help"}:
        print(_usage(subs))
        return 0
    name, rest = argv[0], argv[1:]
    if name in {"--version", "version"}:
        print(__version__)
        return 0
    if name not in subs:
        print(f"skewwind: unknown command {name!r}\n\n{_usage(subs)}", file=sys.stderr)
        return 2
    module = importlib.import_module(subs[name])
    if debug:
        return int(module.main(rest) or 0)
    try:
        return int(module.main(rest) or 0)
    except KeyboardInterrupt:
        print(f"skewwind {name}: interrupted", file=sys.stderr)
        return 130
    except USER_ERRORS as exc:
        print(f"skewwind {name}: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - one line, not a traceback; --debug shows it
        if isinstance(exc, BrokenPipeError) and stdout_closed():
            raise  # the reader of stdout left, not a failure: main() exits quietly
        print(f"skewwind {name}: failed: {type(exc).__name__}: {one_line(exc)} (--debug shows the "
              "traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
