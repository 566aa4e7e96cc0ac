"""A child process of a test whose merged output is read line by line in a thread: the test waits on what the
process says (never on a sleep: under load a node takes seconds to start) and the pipe never fills.

Imported by name (``from proc_helpers import LineProc``) from any test folder: test/ is on ``sys.path``
through test/conftest.py. A uniquely named module, not a conftest, so that the folders' conftest modules
(test/bag, test/dashboard, test/twin) cannot shadow it when several folders are collected together.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
import re
import signal
import subprocess
import threading
import time
from typing import Any


class LineProc:
    """``cmd`` started with ``env``, stdout and stderr merged; ``lines`` grows as the process prints."""

    def __init__(self, cmd: Sequence[str], env: dict[str, str] | None):
        self.proc = subprocess.Popen(list(map(str, cmd)), env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        self._cv = threading.Condition()
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._cv:
                self.lines.append(line)
                self._cv.notify_all()

    def wait_for(self, pred: Callable[[list[str]], Any], what: str, timeout: float = 120.0) -> Any:
        """Until ``pred(lines)`` is true (``timeout`` [s] only bounds a hang; an exit fails at once); returns
        its value."""
        end = time.monotonic() + timeout
        with self._cv:
            while not (v := pred(self.lines)):
                left = end - time.monotonic()
                assert left > 0 and self.proc.poll() is None, f"no {what}:\n" + "".join(self.lines)
                self._cv.wait(min(left, 0.5))
        return v

    def wait_line(self, pattern: str, timeout: float = 120.0, count: int = 1) -> None:
        """Until ``count`` lines match the regular expression ``pattern``."""
        rx = re.compile(pattern)
        self.wait_for(lambda ls: sum(1 for ln in ls if rx.search(ln)) >= count, repr(pattern), timeout)

    def finish(self, sigint: bool = True, timeout: float = 60.0) -> str:
        """SIGINT (unless ``sigint`` is false or it has exited), wait up to ``timeout`` [s] (then kill);
        returns the whole output. Safe to call again."""
        if sigint and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            self._t.join(timeout=10)
            self.proc.stdout.close()
        return "".join(self.lines)
