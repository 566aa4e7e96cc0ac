"""Start the twin's nodes as separate processes from one YAML; prefixed logs, restarts, clean shutdown.

The process machinery of ``skewwind supervise`` (the CLI is ``skewwind_ros.cli.supervise``), also used by
``skewwind run`` and the twin bench.

YAML schema (see launch/twin.supervise.yaml)::

    name: skewwind_twin            # optional, for the log folder
    log_dir: ~/.skewwind/logs      # optional; one <node>.log per node
    restart: {max_restarts: 10, backoff_s: 0.5}
    env: {RMW_IMPLEMENTATION: rmw_fastrtps_cpp}       # optional, added to every node
    nodes:
      - name: structure            # unique; used as the log prefix
        node: structure            # a skewwind_ros node module (python -m skewwind_ros.nodes.<node>) or
        # cmd: [python, -m, pkg.mod]   an explicit command instead
        params: config/nodes/structure.yaml   # optional; relative paths: to the YAML's folder, then cwd
        args: [-p, mode:=lockstep]            # optional extra ROS arguments
        respawn: true                         # restart on a crash (default true)
        required: false                       # if it exits on its own (code 0), stop everything
        cpus: [1]                             # optional CPU affinity of the process (Linux)

A crashed node (non-zero exit or signal, e.g. kill -9) is restarted after ``backoff_s`` with the
environment variable ``SKEWWIND_RESTARTS`` set to its restart count (the node flags the gap in /diagnostics).
``cpus`` pins a process (all its threads) to those CPUs. It pays in the non-linear (per-step feedback) mode:
``aero_forces`` and ``structure`` hand every step back and forth and never compute at the same time, so on
one CPU each wake-up stays on that CPU (no cross-CPU wake-up, which on a virtual machine is an interrupt
through the hypervisor): 10 % more steps per second measured here (BENCHMARKS.md ``## twin``). In the
linear mode they work on different blocks at once: leave them unpinned.

A node that exits with code 2 before it reported ready refused its configuration (a bad parameter, named in
its log): restarting it would only repeat the refusal, so it is not restarted and the supervisor stops
everything and exits with 2. Ready means the node process printed :data:`READY_LINE` (``nodes.runtime``
does once its nodes are built, i.e. the configuration was accepted); an exit 2 after that is a crash like any
other and restarted with back-off.
Ctrl-C / SIGTERM / SIGHUP (terminal closed): every node gets SIGTERM, then SIGKILL after ``stop_timeout_s``
(default 5 s). If the supervisor itself dies without that chance (kill -9), each node gets SIGTERM from the
kernel (Linux parent-death signal), so no node is left running on its own.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Any, TextIO

from skewwind_ros.configkit import check_keys, load_yaml
from skewwind_ros.nodes.dds_profile import loopback_overrides

#: exit code of a node that refused its configuration (``nodes.runtime.run_nodes``): never restarted
CONFIG_ERROR = 2
#: a node process prints this line (and its node names) once its configuration is accepted
READY_LINE = "[skewwind] nodes ready (configuration accepted)"
#: glibc malloc settings of every node process (unless the environment sets GLIBC_TUNABLES): blocks up to
#: 16 MiB from the heap and freed memory kept up to 64 MiB, so the ~1 MB buffers of every block table
#: (packing, middleware serialisation, deserialisation) reuse memory instead of a fresh mmap each; glibc's
#: 128 kB default maps and unmaps each one, and on this virtual machine the page faults of that cost more
#: than the copies (serialising a 100 x 200 x 6 table 1.4 -> 0.24 ms CPU, deserialising 1.8 -> 0.26 ms;
#: BENCHMARKS.md ``## twin``). Memory only: no result changes
NODE_MALLOC_TUNABLES = "glibc.malloc.mmap_threshold=16777216:glibc.malloc.trim_threshold=67108864"


def usable_cpus() -> list[int]:
    """CPUs this process may run on ([] where the platform cannot tell or pin)."""
    return sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []


def feedback_pair_cpus() -> dict:
    """Node-spec entry pinning the non-linear feedback pair (aero_forces, structure) to one CPU (the last
    usable one; see the module doc on ``cpus``); {} on a single CPU or where pinning is unavailable."""
    cpus = usable_cpus()
    return {"cpus": [cpus[-1]]} if len(cpus) > 1 else {}


@dataclass
class NodeSpec:
    """One supervised process."""

    name: str
    cmd: list[str]
    respawn: bool = True
    required: bool = False
    cpus: tuple[int, ...] = ()


@dataclass
class SuperviseConfig:
    """Validated supervisor YAML."""

    name: str
    nodes: list[NodeSpec]
    env: dict[str, str] = field(default_factory=dict)
    max_restarts: int = 10
    backoff_s: float = 0.5
    stop_timeout_s: float = 5.0
    log_dir: Path | None = None


def _resolve(path: str, base: Path) -> str:
    p = Path(os.path.expanduser(path))
    if p.is_absolute():
        return str(p)
    for cand in (base / p, Path.cwd() / p):
        if cand.exists():
            return str(cand.resolve())
    raise ValueError(f"params file {path!r} not found next to the YAML ({base}) nor in {Path.cwd()}")


def load_config(path: str | Path, extra_args: list[str] | None = None) -> SuperviseConfig:
    """Read and validate a supervisor YAML; errors name the file, key and value."""
    path = Path(path)
    raw = load_yaml(path, what="supervisor YAML")  # the configkit's bounded loader
    return config_from_dict(raw, path.parent.resolve(), str(path), extra_args)


def config_from_dict(raw: Any, base: Path, where: str = "<dict>",
                     extra_args: list[str] | None = None) -> SuperviseConfig:
    """Validate a supervisor mapping (see module docstring)."""
    if not isinstance(raw, dict) or not isinstance(raw.get("nodes"), list) or not raw["nodes"]:
        raise ValueError(f"{where}: key 'nodes' must be a non-empty list")
    check_keys(raw, ("name", "nodes", "env", "restart", "log_dir", "stop_timeout_s"), where)
    nodes, seen = [], set()
    for k, n in enumerate(raw["nodes"]):
        if not isinstance(n, dict) or not isinstance(n.get("name"), str) or not n["name"]:
            raise ValueError(f"{where}: nodes[{k}].name must be a non-empty string, got {n!r}")
        name = n["name"]
        if name in seen:
            raise ValueError(f"{where}: nodes[{k}].name {name!r} is duplicated")
        seen.add(name)
        check_keys(n, ("name", "node", "cmd", "params", "args", "respawn", "required", "cpus"), where,
                   f"nodes[{k}]")
        if ("node" in n) == ("cmd" in n):
            raise ValueError(f"{where}: nodes[{k}] ({name}): give exactly one of 'node' or 'cmd'")
        if "node" in n:
            cmd = [sys.executable, "-m", f"skewwind_ros.nodes.{n['node']}"]
        else:
            if not isinstance(n["cmd"], list) or not all(isinstance(c, str) for c in n["cmd"]):
                raise ValueError(f"{where}: nodes[{k}].cmd must be a list of strings, got {n['cmd']!r}")
            cmd = [sys.executable if c == "python" else c for c in n["cmd"]]
        ros = ["--ros-args", "-r", f"__node:={name}"] if "node" in n else []
        if n.get("params"):
            ros += ["--params-file", _resolve(str(n["params"]), base)]
        args = n.get("args", []) or []
        if not isinstance(args, list):
            raise ValueError(f"{where}: nodes[{k}].args must be a list, got {args!r}")
        ros += [str(a) for a in args] + list(extra_args or [])
        if ros and ros[0] != "--ros-args":
            ros = ["--ros-args", *ros]
        cpus = n.get("cpus") or []
        if not isinstance(cpus, list) or not all(type(c) is int for c in cpus):
            raise ValueError(f"{where}: nodes[{k}] ({name}).cpus must be a list of CPU numbers, got {cpus!r}")
        have = usable_cpus() if cpus else []
        if cpus and (not have or set(cpus) - set(have)):
            raise ValueError(f"{where}: nodes[{k}] ({name}).cpus {cpus}: not available here (this process "
                             f"may use CPUs {have})")
        nodes.append(NodeSpec(name, cmd + ros, bool(n.get("respawn", True)), bool(n.get("required", False)),
                              tuple(cpus)))
    rs = raw.get("restart", {}) or {}
    env = {str(k): str(v) for k, v in (raw.get("env") or {}).items()}
    try:
        max_r, back = int(rs.get("max_restarts", 10)), float(rs.get("backoff_s", 0.5))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: restart: {rs!r}: {exc}") from exc
    if max_r < 0 or back < 0:
        raise ValueError(f"{where}: restart values must be >= 0, got {rs!r}")
    log_dir = Path(os.path.expanduser(raw["log_dir"])) if raw.get("log_dir") else None
    return SuperviseConfig(str(raw.get("name", "skewwind")), nodes, env, max_r, back,
                           float(raw.get("stop_timeout_s", 5.0)), log_dir)


class _Proc:
    def __init__(self, spec: NodeSpec):
        self.spec = spec
        self.popen: subprocess.Popen | None = None
        self.restarts = 0
        self.started_at = 0.0
        self.threads: list[threading.Thread] = []
        self.finished = False
        self.ready = False  # the current process printed READY_LINE


def _die_with_parent():
    """A ``preexec_fn`` asking the kernel to send the child SIGTERM when the supervisor dies (Linux
    ``PR_SET_PDEATHSIG``; None elsewhere). The kernel ties it to the thread that started the child: start and
    restart nodes from a thread that lives as long as they should (the supervisor's loop does)."""
    if not sys.platform.startswith("linux"):
        return None

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    PR_SET_PDEATHSIG = 1

    def _set() -> None:
        prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM))

    return _set


class Supervisor:
    """Run, watch and restart a set of node processes (usable from Python: ``skewwind run`` does).

    Parameters
    ----------
    config : SuperviseConfig
    env : dict, optional
        Base environment (default ``os.environ``); ``config.env`` is added.
    echo : TextIO or None
        Where prefixed log lines go (default stdout; None = only the log files).
    """

    def __init__(self, config: SuperviseConfig, env: dict[str, str] | None = None,
                 echo: TextIO | None = sys.stdout):
        self.cfg = config
        self.config_errors: list[str] = []
        self.env = dict(os.environ if env is None else env)
        self.env.update(config.env)
        self.env.update(loopback_overrides(self.env))  # LOCALHOST: DDS on loopback (nodes/dds_profile.py)
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        # one BLAS thread per node process: OpenBLAS threads on a shared 2-core machine are 10-50x slower
        # for the small matrix products of a twin step
        self.env.setdefault("OPENBLAS_NUM_THREADS", "1")
        self.env.setdefault("OMP_NUM_THREADS", "1")
        self.env.setdefault("GLIBC_TUNABLES", NODE_MALLOC_TUNABLES)
        self.echo = echo
        self.procs = {n.name: _Proc(n) for n in config.nodes}
        self.events: list[str] = []
        self._lock = threading.Lock()
        self._logs: dict[str, TextIO] = {}
        if config.log_dir is not None:
            config.log_dir.mkdir(parents=True, exist_ok=True)

    def _line(self, name: str, text: str) -> None:
        with self._lock:
            if self.echo is not None:
                self.echo.write(f"[{name}] {text}\n")
                self.echo.flush()
            f = self._logs.get(name)
            if f is None and self.cfg.log_dir is not None:
                f = self._logs[name] = open(self.cfg.log_dir / f"{name}.log", "a")  # noqa: SIM115
            if f is not None:
                f.write(text + "\n")
                f.flush()

    def note(self, text: str) -> None:
        """A supervisor event (also kept in ``events``)."""
        self.events.append(text)
        self._line("supervise", text)

    def _pump(self, p: _Proc, stream) -> None:
        for raw in iter(stream.readline, b""):
            line = raw.decode(errors="replace").rstrip()
            if line.startswith(READY_LINE):
                p.ready = True
            self._line(p.spec.name, line)
        stream.close()

    def _start(self, p: _Proc) -> None:
        env = dict(self.env)
        env["SKEWWIND_RESTARTS"] = str(p.restarts)
        p.popen = subprocess.Popen(p.spec.cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, start_new_session=True,
                                   preexec_fn=_die_with_parent())
        if p.spec.cpus:  # before the child's interpreter has started threads (they inherit the mask)
            try:
                os.sched_setaffinity(p.popen.pid, set(p.spec.cpus))
            except OSError as exc:
                self.note(f"{p.spec.name}: CPU affinity {list(p.spec.cpus)} not applied ({exc})")
        p.started_at = time.monotonic()
        p.ready = False
        t = threading.Thread(target=self._pump, args=(p, p.popen.stdout), daemon=True)
        t.start()
        p.threads = [t]

    def start(self) -> None:
        """Start every node."""
        for p in self.procs.values():
            self._start(p)
            self.note(f"started {p.spec.name} (pid {p.popen.pid})")

    def pid(self, name: str) -> int:
        """Current pid of node ``name``."""
        return self.procs[name].popen.pid

    def poll(self) -> bool:
        """Check the processes once; restart crashed ones. False when a required node has finished."""
        keep_going = True
        for p in self.procs.values():
            if p.finished or p.popen is None:
                continue
            rc = p.popen.poll()
            if rc is None:
                continue
            if rc == CONFIG_ERROR:
                for t in p.threads:  # the rest of its output (READY_LINE may still be in the pipe)
                    t.join(timeout=2.0)
            if rc == CONFIG_ERROR and not p.ready:
                p.finished = True
                self.config_errors.append(p.spec.name)
                self.note(f"{p.spec.name} refused its configuration (exit {rc}, reason in its log): not "
                          "restarted; stopping")
                keep_going = False
                continue
            if rc == 0 or not p.spec.respawn:
                p.finished = True
                self.note(f"{p.spec.name} exited with code {rc}")
                if p.spec.required:
                    keep_going = False
                continue
            if p.restarts >= self.cfg.max_restarts:
                p.finished = True
                self.note(f"{p.spec.name} crashed (exit {rc}); restart limit {self.cfg.max_restarts} reached")
                if p.spec.required:
                    keep_going = False
                continue
            p.restarts += 1
            self.note(f"{p.spec.name} crashed (exit {rc}); restarting (#{p.restarts}) "
                      f"in {self.cfg.backoff_s} s")
            time.sleep(self.cfg.backoff_s)
            self._start(p)
            self.note(f"restarted {p.spec.name} (pid {p.popen.pid})")
        return keep_going

    def all_finished(self) -> bool:
        return all(p.finished for p in self.procs.values())

    def stop(self) -> dict[str, int | None]:
        """SIGTERM every process group, SIGKILL after the timeout; returns exit codes."""
        for p in self.procs.values():
            if p.popen is not None and p.popen.poll() is None:
                try:
                    os.killpg(p.popen.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + self.cfg.stop_timeout_s
        codes: dict[str, int | None] = {}
        for name, p in self.procs.items():
            if p.popen is None:
                continue
            try:
                codes[name] = p.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.note(f"{name} did not stop within {self.cfg.stop_timeout_s} s: SIGKILL")
                try:
                    os.killpg(p.popen.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                codes[name] = p.popen.wait()
            for t in p.threads:
                t.join(timeout=1.0)
        for f in self._logs.values():
            f.close()
        self._logs.clear()
        return codes

    def run(self, stop: threading.Event | None = None, period_s: float = 0.1) -> int:
        """Start, watch until ``stop`` is set or a required node finished or everything ended, then stop."""
        stop = stop or threading.Event()
        self.start()
        try:
            while not stop.is_set():
                if not self.poll() or self.all_finished():
                    break
                stop.wait(period_s)
        finally:
            codes = self.stop()
        self.note(f"stopped: exit codes {codes}")
        return CONFIG_ERROR if self.config_errors else 0
