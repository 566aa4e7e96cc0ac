"""A reader of stdout that leaves early (``skewwind info BAG | head``, ``recorder --help | head``): the
command exits quietly (141 = 128 + SIGPIPE, nothing on stderr), no traceback, no "failed" line; a
BrokenPipeError from any other pipe is still a failure."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
import types

import pytest

from skewwind_ros.cli import main as cli_main
from skewwind_ros.nodes.stdout_pipe import CLOSED_STDOUT_EXIT, stdout_closed

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "bags" / "sample"


def _env(tmp_path: Path) -> dict[str, str]:
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "ROS_LOG_DIR": str(tmp_path / "ros_log"), "PYTHONPATH": path}  # this checkout


def _closed_stdout(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    """Run ``python -m args`` with stdout a pipe whose read end is closed before it starts (the reader
    gone before the first write: deterministic, unlike racing ``head``)."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run([sys.executable, "-m", *args], stdout=w, stderr=subprocess.PIPE, text=True,
                              timeout=120, cwd=tmp_path, env=_env(tmp_path))
    finally:
        os.close(w)


def _assert_quiet(p: subprocess.CompletedProcess) -> None:
    for bad in ("Traceback", "failed", "BrokenPipe", "Exception ignored", "Errno 32"):
        assert bad not in p.stderr, p.stderr
    assert p.returncode == CLOSED_STDOUT_EXIT, (p.returncode, p.stderr)


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["info", str(SAMPLE)],
                                  ["info", "--topic-name", str(SAMPLE)]], ids=lambda a: " ".join(a[:2]))
def test_skewwind_with_closed_stdout_exits_quietly(args, tmp_path):
    if "info" in args:
        pytest.importorskip("rosbags")
    _assert_quiet(_closed_stdout(["skewwind_ros.cli.main", *args], tmp_path))


@pytest.mark.parametrize("node", ["anemometer", "recorder", "replay"])  # run_nodes, and their own mains
def test_node_help_with_closed_stdout_exits_quietly(node, tmp_path):
    pytest.importorskip("rclpy")
    _assert_quiet(_closed_stdout([f"skewwind_ros.nodes.{node}", "--help"], tmp_path))


def test_reader_that_reads_one_line_then_closes(tmp_path):
    """`skewwind --help | head -1`: the first line arrives; whether the rest hits the closed pipe or was
    already in its buffer, stderr stays clean (0 if it all fitted, 141 if not)."""
    p = subprocess.Popen([sys.executable, "-m", "skewwind_ros.cli.main", "--help"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=_env(tmp_path))
    first = p.stdout.readline()
    p.stdout.close()
    err = p.stderr.read()
    p.stderr.close()
    assert p.wait(timeout=120) in (0, CLOSED_STDOUT_EXIT)
    assert first.startswith("usage: skewwind")
    assert "Traceback" not in err and "failed" not in err and "BrokenPipe" not in err, err


def test_broken_pipe_elsewhere_is_still_a_failure(monkeypatch, capsys):
    """A subcommand whose own pipe (a child, a socket) breaks while stdout is fine: the usual one line."""
    def boom(argv):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setitem(sys.modules, "fake_sub", types.SimpleNamespace(main=boom))
    monkeypatch.setattr(cli_main, "_subcommands", lambda: {"fake": "fake_sub"})
    assert cli_main.main(["fake"]) == 1
    assert "skewwind fake: failed: BrokenPipeError" in capsys.readouterr().err
    assert not stdout_closed()  # pytest's captured stdout: no file descriptor to be closed


def test_stdout_closed_tells_a_gone_reader_from_a_live_one(tmp_path):
    code = "from skewwind_ros.nodes.stdout_pipe import stdout_closed; import sys; " \
           "sys.stderr.write(str(stdout_closed()))"
    live = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                          cwd=ROOT, env=_env(tmp_path))
    assert live.stderr == "False"
    r, w = os.pipe()
    os.close(r)
    try:
        gone = subprocess.run([sys.executable, "-c", code], stdout=w, stderr=subprocess.PIPE, text=True,
                              timeout=60, cwd=ROOT, env=_env(tmp_path))
    finally:
        os.close(w)
    assert gone.stderr == "True"
