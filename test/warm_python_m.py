"""``python -m MODULE ARGS`` run many times for the price of one interpreter start and one import.

A command-line test that runs the same entry point with many argument lists pays the interpreter start and
the imports of ``MODULE`` each time (about 1.5 s CPU for a node module: numpy, scipy, the twin).
``WarmModule`` starts one server process that imports ``MODULE`` once (so every module it imports is
loaded), then forks a child per ``run``; the child drops ``MODULE`` itself from ``sys.modules`` and runs it
as ``python -m`` does (``runpy._run_module_as_main``), with the request's argv, environment and working
directory, its stdin /dev/null and its stdout/stderr to files, and ends as any interpreter does
(SystemExit, atexit, the exit status). Whatever the import printed (it runs once, in the server) is put
before each run's output, so a test that asserts "one line on stderr" still sees an import-time warning
(the module's own import-time output then shows twice: stricter, never hiding one).
The server's own ROS_LOG_DIR is ``log_dir``: a test that asserts rcl was never initialised checks it too.

Imported by name (``from warm_python_m import WarmModule``); test/ is on ``sys.path`` (test/conftest.py).
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
import select
import signal
import subprocess
import sys


class WarmModule:
    """One warm server for ``python -m module``; ``run(args, env)`` -> ``subprocess.CompletedProcess``."""

    def __init__(self, module: str, workdir: Path, env: dict[str, str] | None = None, timeout: float = 300.0):
        self.module = module
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.log_dir = self.workdir / "ros_log"
        self._n = 0
        self._pid: int | None = None
        req_r, self._req = os.pipe()
        self._rep, rep_w = os.pipe()
        senv = {**(os.environ if env is None else env), "ROS_LOG_DIR": str(self.log_dir)}
        with open(self.workdir / "warm.out", "w") as out, open(self.workdir / "warm.err", "w") as err:
            self._proc = subprocess.Popen([sys.executable, __file__, module, str(req_r), str(rep_w)],
                                          stdin=subprocess.DEVNULL, stdout=out, stderr=err, env=senv,
                                          pass_fds=(req_r, rep_w))
        os.close(req_r)
        os.close(rep_w)
        self._buf = b""
        ready = self._reply(timeout)
        assert ready.get("ready"), f"{module} did not import: {self._warm('err')}"

    def _warm(self, which: str) -> str:
        return (self.workdir / f"warm.{which}").read_text()

    def _reply(self, timeout: float) -> dict:
        while b"\n" not in self._buf:
            r, _, _ = select.select([self._rep], [], [], timeout)
            chunk = os.read(self._rep, 4096) if r else b""
            if not r:
                raise subprocess.TimeoutExpired(self.module, timeout)
            if not chunk:
                raise EOFError(f"the {self.module} server ended: {self._warm('err')}")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return json.loads(line)

    def run(self, args: list[str], env: dict[str, str], timeout: float = 120.0,
            cwd: Path | None = None) -> subprocess.CompletedProcess:
        """``python -m module *args`` with ``env`` (the whole environment) in ``cwd``; raises
        ``subprocess.TimeoutExpired`` (after killing the child) past ``timeout`` [s]."""
        self._n += 1
        out, err = self.workdir / f"run{self._n}.out", self.workdir / f"run{self._n}.err"
        req = {"args": list(map(str, args)), "env": dict(env), "cwd": str(cwd or os.getcwd()),
               "stdout": str(out), "stderr": str(err)}
        os.write(self._req, (json.dumps(req) + "\n").encode())
        self._pid = pid = self._reply(30.0)["pid"]
        try:
            status = self._reply(timeout)["status"]
        except subprocess.TimeoutExpired:
            os.kill(pid, signal.SIGKILL)
            self._reply(30.0)
            self._pid = None
            raise
        self._pid = None  # (left set if anything else interrupts the wait: close() kills the child)
        return subprocess.CompletedProcess([sys.executable, "-m", self.module, *req["args"]], status,
                                           self._warm("out") + out.read_text(),
                                           self._warm("err") + err.read_text())

    def close(self) -> None:
        if self._pid is not None:  # a run interrupted (a test's timeout): its child must not outlive us
            with contextlib.suppress(ProcessLookupError):
                os.kill(self._pid, signal.SIGKILL)
        os.close(self._req)  # the server ends at EOF
        try:
            self._proc.wait(timeout=30)
        finally:
            if self._proc.poll() is None:
                self._proc.kill()
                self._proc.wait()
            os.close(self._rep)


class WarmModules:
    """``get(module)``: one ``WarmModule`` per module, started on first use under ``workdir``; ``close()``
    ends them all (a module-scoped fixture's teardown)."""

    def __init__(self, workdir: Path):
        self.workdir = Path(workdir)
        self._servers: dict[str, WarmModule] = {}

    def get(self, module: str) -> WarmModule:
        if module not in self._servers:
            self._servers[module] = WarmModule(module, self.workdir / module)
        return self._servers[module]

    def close(self) -> None:
        for s in self._servers.values():
            s.close()


def _serve(module: str, req_fd: int, rep_fd: int) -> dict:
    """The server loop: returns the request in the forked child, never in the server (it exits)."""
    import importlib

    importlib.import_module(module)
    sys.stdout.flush()
    sys.stderr.flush()
    reqs = os.fdopen(req_fd, "r")

    def reply(obj: dict) -> None:
        os.write(rep_fd, (json.dumps(obj) + "\n").encode())

    reply({"ready": True})
    for line in reqs:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            reqs.close()
            os.close(rep_fd)
            return req
        reply({"pid": pid})
        _, status = os.waitpid(pid, 0)
        reply({"status": os.waitstatus_to_exitcode(status)})
    sys.exit(0)


if __name__ == "__main__":
    _module = sys.argv[1]
    _req = _serve(_module, int(sys.argv[2]), int(sys.argv[3]))
    # the child: from here on exactly ``python -m _module *args`` in a fresh process
    for _fd, _path, _mode in ((0, os.devnull, os.O_RDONLY), (1, _req["stdout"], os.O_WRONLY | os.O_CREAT),
                              (2, _req["stderr"], os.O_WRONLY | os.O_CREAT)):
        _f = os.open(_path, _mode, 0o644)
        os.dup2(_f, _fd)
        os.close(_f)
    os.environ.clear()
    os.environ.update(_req["env"])
    os.chdir(_req["cwd"])
    sys.path[0] = os.getcwd()  # -m puts the working directory first (this script's folder was there)
    sys.modules.pop(_module, None)  # -m runs the module as __main__, never as an already imported module
    sys.argv = [_module, *_req["args"]]  # argv[0] becomes the module's file, as with -m
    import runpy

    runpy._run_module_as_main(_module)
