"""The supervisor with real processes: prefixed logs, restart after kill -9, clean and forced shutdown."""

from __future__ import annotations

import io
import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

import pytest

from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict, load_config

TICKER = (
    "import os, sys, time\n"
    "print('hello from', sys.argv[1], 'restarts', os.environ.get('SKEWWIND_RESTARTS'), flush=True)\n"
    "while True:\n"
    "    time.sleep(0.05)\n"
)
STUBBORN = (
    "import signal, time\n"
    "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
    "print('ignoring SIGTERM', flush=True)\n"
    "while True:\n"
    "    time.sleep(0.05)\n"
)


def _spec(nodes, **kw):
    return config_from_dict({"nodes": nodes, **kw}, Path.cwd())


def _wait(cond, timeout=10.0):
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        if cond():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.timeout(60)
def test_logs_restart_and_clean_shutdown(tmp_path):
    out = io.StringIO()
    cfg = _spec([{"name": "a", "cmd": ["python", "-c", TICKER, "a"]},
                 {"name": "b", "cmd": ["python", "-c", TICKER, "b"]}],
                restart={"max_restarts": 2, "backoff_s": 0.1}, log_dir=str(tmp_path / "logs"))
    sup = Supervisor(cfg, echo=out)
    sup.start()
    try:
        assert _wait(lambda: "[a] hello from a restarts 0" in out.getvalue()
                     and "[b] hello from b restarts 0" in out.getvalue())
        pid = sup.pid("a")
        os.kill(pid, signal.SIGKILL)
        assert _wait(lambda: (sup.poll() or True) and "[a] hello from a restarts 1" in out.getvalue())
        assert sup.pid("a") != pid
        assert any("a crashed (exit -9)" in e for e in sup.events)
    finally:
        codes = sup.stop()
    assert set(codes) == {"a", "b"}
    for p in sup.procs.values():
        assert p.popen.poll() is not None
    log = (tmp_path / "logs" / "a.log").read_text()
    assert "restarts 0" in log and "restarts 1" in log


@pytest.mark.timeout(60)
def test_process_ignoring_sigterm_is_killed():
    cfg = _spec([{"name": "s", "cmd": ["python", "-c", STUBBORN]}], stop_timeout_s=1.0)
    out = io.StringIO()
    sup = Supervisor(cfg, echo=out)
    sup.start()
    assert _wait(lambda: "ignoring SIGTERM" in out.getvalue())
    t = time.monotonic()
    codes = sup.stop()
    assert codes["s"] == -signal.SIGKILL
    assert time.monotonic() - t < 5.0
    assert any("SIGKILL" in e for e in sup.events)


@pytest.mark.timeout(60)
def test_required_node_exit_stops_everything():
    cfg = _spec([{"name": "done", "cmd": ["python", "-c", "print('bye')"], "required": True},
                 {"name": "t", "cmd": ["python", "-c", TICKER, "t"]}])
    sup = Supervisor(cfg, echo=io.StringIO())
    th = threading.Thread(target=sup.run, kwargs={"period_s": 0.05})
    th.start()
    th.join(timeout=20)
    assert not th.is_alive()
    assert sup.procs["t"].popen.poll() is not None


@pytest.mark.timeout(60)
def test_configuration_error_is_not_restarted_and_stops_everything():
    """Exit code 2 = the node refused its configuration: no crash loop, everything stops, exit 2."""
    bad = "import sys; print('configuration error: parameter x', file=sys.stderr); sys.exit(2)"
    cfg = _spec([{"name": "bad", "cmd": ["python", "-c", bad]},
                 {"name": "t", "cmd": ["python", "-c", TICKER, "t"]}],
                restart={"max_restarts": 5, "backoff_s": 0.05})
    sup = Supervisor(cfg, echo=io.StringIO())
    rc = []
    th = threading.Thread(target=lambda: rc.append(sup.run(period_s=0.05)))
    th.start()
    th.join(timeout=30)
    assert not th.is_alive()
    assert rc == [2]
    assert sup.procs["bad"].restarts == 0
    assert sup.config_errors == ["bad"]
    assert any("refused its configuration" in e for e in sup.events)
    assert sup.procs["t"].popen.poll() is not None


@pytest.mark.timeout(60)
def test_cli_sigterm_shuts_down_cleanly(tmp_path):
    y = tmp_path / "l.yaml"
    y.write_text(f"nodes:\n  - name: x\n    cmd: [python, -c, {TICKER!r}, x]\n")
    p = subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "supervise", str(y)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        t = time.monotonic()
        while time.monotonic() - t < 20:
            lines.append(p.stdout.readline())
            if "[x] hello from x" in lines[-1]:
                break
        p.send_signal(signal.SIGTERM)
        rest, _ = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0
    assert "signal SIGTERM: shutting down" in rest and "exit codes {'x'" in rest


@pytest.mark.parametrize(("yaml_text", "match"), [
    ("nodes: []\n", "non-empty list"),
    ("nodes:\n  - {name: a}\n", "exactly one of 'node' or 'cmd'"),
    ("nodes:\n  - {name: a, cmd: [x]}\n  - {name: a, cmd: [y]}\n", "duplicated"),
    ("nodes:\n  - {name: a, node: structure, params: nowhere.yaml}\n", "nowhere.yaml"),
    ("nodes:\n  - {name: a, cmd: [x], colour: red}\n", r"nodes\[0\]\.colour = 'red': unknown key"),
])
def test_bad_launch_files_are_named(tmp_path, yaml_text, match):
    y = tmp_path / "bad.yaml"
    y.write_text(yaml_text)
    with pytest.raises(ValueError, match=match):
        load_config(y)


def test_shipped_launch_file_is_valid():
    root = Path(__file__).resolve().parents[2]
    cfg = load_config(root / "launch" / "twin.supervise.yaml")
    assert [n.name for n in cfg.nodes] == ["structure", "aero_forces", "flutter_monitor", "anemometer"]
    for n in cfg.nodes:
        assert "--params-file" in n.cmd


@pytest.mark.timeout(60)
def test_cpu_affinity_is_applied_and_validated():
    cpu = sorted(os.sched_getaffinity(0))[-1]
    cfg = _spec([{"name": "p", "cmd": ["python", "-c", TICKER, "p"], "cpus": [cpu]}])
    out = io.StringIO()
    sup = Supervisor(cfg, echo=out)
    sup.start()
    try:
        assert _wait(lambda: "hello from p" in out.getvalue())
        assert os.sched_getaffinity(sup.pid("p")) == {cpu}
    finally:
        sup.stop()
    with pytest.raises(ValueError, match="not available here"):
        _spec([{"name": "p", "cmd": ["python", "-c", "1"], "cpus": [4096]}])
    with pytest.raises(ValueError, match="list of CPU numbers"):
        _spec([{"name": "p", "cmd": ["python", "-c", "1"], "cpus": "0"}])


@pytest.mark.timeout(60)
def test_nodes_do_not_outlive_a_killed_supervisor(tmp_path):
    """kill -9 of the supervisor's process: its nodes get SIGTERM from the kernel (no orphan left)."""
    pidfile = tmp_path / "pid"
    code = (
        "import io, sys, time\n"
        "from pathlib import Path\n"
        "from skewwind_ros.nodes.supervisor import Supervisor, config_from_dict\n"
        f"cfg = config_from_dict({{'nodes': [{{'name': 't', 'cmd': ['python', '-c', {TICKER!r}, 't']}}]}}, "
        "Path.cwd())\n"
        "sup = Supervisor(cfg, echo=io.StringIO())\n"
        "sup.start()\n"
        f"Path({str(pidfile)!r}).write_text(str(sup.pid('t')))\n"
        "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code])
    try:
        assert _wait(lambda: pidfile.exists() and pidfile.read_text().strip() != "", 20.0)
        child = int(pidfile.read_text())
        os.kill(child, 0)                      # the node runs
        parent.kill()
        parent.wait(timeout=10)

        def gone():
            try:
                os.kill(child, 0)
            except ProcessLookupError:
                return True
            # a zombie re-parented to init also counts as ended
            return Path(f"/proc/{child}/stat").read_text().split(")")[-1].split()[0] == "Z"

        assert _wait(gone, 10.0), "the node outlived its supervisor"
    finally:
        if parent.poll() is None:
            parent.kill()


@pytest.mark.timeout(60)
def test_node_processes_get_the_malloc_tunables_unless_the_environment_sets_them():
    """Every node process runs with NODE_MALLOC_TUNABLES (large tables reuse heap memory); a GLIBC_TUNABLES
    of the user's own is left as it is."""
    from skewwind_ros.nodes.supervisor import NODE_MALLOC_TUNABLES

    show = ("import os, time; print('tunables', os.environ.get('GLIBC_TUNABLES'), flush=True); "
            "time.sleep(30)")
    for env, want in (({}, NODE_MALLOC_TUNABLES), ({"GLIBC_TUNABLES": "glibc.malloc.arena_max=2"},
                                                   "glibc.malloc.arena_max=2")):
        out = io.StringIO()
        sup = Supervisor(_spec([{"name": "p", "cmd": [sys.executable, "-c", show]}]),
                         env={"PATH": os.environ["PATH"], **env}, echo=out)
        sup.start()
        try:
            assert _wait(lambda out=out: "tunables" in out.getvalue())
            assert f"tunables {want}" in out.getvalue()
        finally:
            sup.stop()
