"""Every node command of setup.py's NODES: ``--help`` prints its parameters and exits 0 without starting ROS;
a missing, unreadable or malformed ``--params-file`` is one line and exit 2 (no rcl traceback)."""

from __future__ import annotations

import ast
import os
from pathlib import Path
import re
import subprocess

import pytest
from warm_python_m import WarmModules

pytest.importorskip("rclpy")

from skewwind_ros.nodes.parameters import node_defaults  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _nodes() -> list[str]:
    tree = ast.parse((ROOT / "setup.py").read_text())
    for n in ast.walk(tree):
        if isinstance(n, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "NODES" for t in n.targets):
            return list(ast.literal_eval(n.value))
    raise AssertionError("no NODES in setup.py")


NODES = _nodes()
#: node commands with their own argument parser (no ROS parameters; argparse's --help)
OWN_PARSER = {"dashboard", "zenoh_bridge"}
#: the node kinds the composed mode runs (its parameter files)
COMPOSED = ("structure", "aero_forces", "flutter_monitor", "anemometer")


@pytest.fixture(scope="module")
def warm(tmp_path_factory):
    """``warm(node)``: the node module imported once for this file's runs (test/warm_python_m.py: each run a
    fresh ``python -m`` process forked after the imports, 4 runs of each node module for one import)."""
    servers = WarmModules(tmp_path_factory.mktemp("warm"))
    yield lambda node: servers.get(f"skewwind_ros.nodes.{node}")
    servers.close()


def _run(warm, node: str, *args: str, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "ROS_LOG_DIR": str(tmp_path / "ros_log"), "PYTHONUNBUFFERED": "1"}
    return warm(node).run(list(args), env=env, timeout=120)


def _doc_params(section: str) -> set[str]:
    """Parameter names in the first column of the table under ``## <section>`` of docs/bag.md."""
    text = (ROOT / "docs" / "bag.md").read_text().split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    names = set()
    for line in text.splitlines():
        if line.startswith("| `"):
            names |= set(re.findall(r"`([a-z_]+)`", line.split("|")[1]))
    return names


def _expected(node: str) -> set[str]:
    """Independent truth: the twin nodes' parameter files; the recorder's and replay's docs tables."""
    if node == "composed":
        return set().union(*(node_defaults(k) for k in COMPOSED))
    if node == "recorder":
        return _doc_params("Recorder node")
    if node == "replay":
        return _doc_params("Replay node")
    return set(node_defaults(node))


@pytest.mark.timeout(300)
@pytest.mark.parametrize("node", NODES)
def test_node_help_prints_parameters_without_starting_ros(node, tmp_path, warm):
    res = _run(warm, node, "--help", tmp_path=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.startswith("usage:"), res.stdout[:300]
    assert "READY" not in res.stdout and "[INFO]" not in res.stdout + res.stderr  # no node was started
    # rcl never initialised (it would log there), neither by the import nor by the run
    assert not (tmp_path / "ros_log").exists() and not warm(node).log_dir.exists()
    if node in OWN_PARSER:
        return
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^  ([a-z_0-9]+) +(\S.*)$", res.stdout, re.M)}
    missing = sorted(_expected(node) - set(rows))
    assert not missing, f"{node} --help lacks {missing}"
    assert all("default" in v for v in rows.values())


def test_help_states_type_unit_range_and_default(warm):
    res = warm("anemometer").run(["--help"], env=dict(os.environ), timeout=120)
    lines = res.stdout.splitlines()
    k = next(i for i, ln in enumerate(lines) if re.match(r"^  mode +string", ln))
    assert "default 'lockstep'" in lines[k] and "lockstep|live" in lines[k] and "read-only" in lines[k]
    assert lines[k + 1].strip() == "clock mode"
    d = next(ln for ln in lines if re.match(r"^  diagnostics_period_s ", ln))
    assert "double [s]" in d and "default 1.0" in d and "[0.05, 60]" in d


@pytest.mark.timeout(300)
@pytest.mark.parametrize("node", NODES)  # the own-parser nodes too: they check before rclpy loads
def test_bad_params_file_is_one_line_and_exit_2(node, tmp_path, warm):
    bad = tmp_path / "bad.yaml"
    bad.write_text("a: [\n")
    for path, why in ((tmp_path / "missing.yaml", "no such parameter file"), (tmp_path, "is a folder"),
                      (bad, "not valid YAML")):
        res = _run(warm, node, "--ros-args", "--params-file", str(path), tmp_path=tmp_path)
        assert res.returncode == 2, (path, res.stderr[-1500:])
        err = res.stderr.strip().splitlines()
        assert len(err) == 1 and why in err[0] and str(path) in err[0], res.stderr[-1500:]
        assert "Traceback" not in res.stderr
