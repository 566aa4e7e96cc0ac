"""Quiet exit when the reader of stdout left early (``skewwind info BAG | head``, ``recorder --help | head``).

ROS-free, shared by the ``skewwind`` command (``cli/main.py``) and the node processes' ``--help``
(``nodes/runtime.py``). The recipe of the Python docs ("Note on SIGPIPE", library/signal): catch
:class:`BrokenPipeError` at the entry point, flush inside the ``try`` so buffered output fails there, and
point stdout at ``/dev/null`` so the interpreter's flush at exit cannot raise again ("Exception ignored ...
BrokenPipeError"). SIGPIPE keeps Python's disposition (ignored): its default would also kill a process whose
socket connection drops. The exit code is :data:`CLOSED_STDOUT_EXIT` (141 = 128 + SIGPIPE, what the shell
reports for a tool the signal ended, e.g. ``yes | head``), with nothing on stderr.

Public names: :data:`CLOSED_STDOUT_EXIT`, :func:`stdout_closed`, :func:`silence_stdout`, :func:`print_out`.
"""

from __future__ import annotations

import os
import select
import sys

__all__ = ["CLOSED_STDOUT_EXIT", "print_out", "silence_stdout", "stdout_closed"]

#: exit code after the reader of stdout left: 128 + SIGPIPE (13)
CLOSED_STDOUT_EXIT = 141


def stdout_closed() -> bool:
    """True if stdout is a pipe (or socket) whose reader has gone (poll: POLLERR or POLLHUP).

    A :class:`BrokenPipeError` from any other pipe (a child process, a socket) is a real failure, and this
    tells the two apart. False when stdout has no file descriptor (replaced, e.g. under pytest's capture).
    """
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        return False
    poller = select.poll()
    poller.register(fd, 0)  # POLLERR, POLLHUP and POLLNVAL are always reported
    return any(ev & (select.POLLERR | select.POLLHUP) for _fd, ev in poller.poll(0))


def silence_stdout() -> int:
    """Point stdout's file descriptor at ``/dev/null`` (what is still buffered goes there at exit); returns
    :data:`CLOSED_STDOUT_EXIT`."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return CLOSED_STDOUT_EXIT


def print_out(text: str) -> int:
    """Print ``text`` to stdout and flush: 0, or :data:`CLOSED_STDOUT_EXIT` quietly if its reader left."""
    try:
        print(text)
        sys.stdout.flush()
    except BrokenPipeError:
        if not stdout_closed():
            raise
        return silence_stdout()
    return 0
