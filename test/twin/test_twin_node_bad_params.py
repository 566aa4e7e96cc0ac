"""A node started with an out-of-range parameter override exits 2 naming it (no traceback, no crash loop)."""

from __future__ import annotations

import pytest
from warm_python_m import WarmModules


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    """``node(kind, args, env, timeout)``: ``python -m skewwind_ros.nodes.<kind> args``, each node module
    imported once for this file's runs (test/warm_python_m.py: a fresh process forked after the imports)."""
    servers = WarmModules(tmp_path_factory.mktemp("warm"))
    yield lambda kind, args, env, timeout: servers.get(f"skewwind_ros.nodes.{kind}").run(args, env, timeout)
    servers.close()


@pytest.mark.ros
@pytest.mark.timeout(60)
@pytest.mark.parametrize(("kind", "override", "name"), [
    ("anemometer", "window:=0", "window"),
    ("anemometer", "source:=teleport", "source"),
])
def test_bad_parameter_override_exits_2_naming_it(ros_env, node, kind, override, name):
    proc = node(kind, ["--ros-args", "-p", override], ros_env, 45)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "configuration error" in proc.stderr
    assert name in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.ros
@pytest.mark.timeout(90)
def test_integer_value_for_a_float_parameter_is_taken_as_float(ros_env, node):
    """``-p duration_s:=1`` (an INTEGER to rcl) for a DOUBLE parameter: accepted as 1.0, the node runs."""
    proc = node("anemometer", ["--ros-args", "-p", "mode:=live", "-p", "duration_s:=1", "-p",
                               "exit_when_done:=true", "-p", "late_timeout_s:=3"], ros_env, 80)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "configuration error" not in proc.stderr


@pytest.mark.ros
@pytest.mark.timeout(60)
@pytest.mark.parametrize(("kind", "args", "expect"), [
    ("anemometer", ["-p", "modee:=live"], "anemometer: modee = 'live': unknown parameter (-p or params file) "
     "(did you mean 'mode'?)"),
    ("structure", ["-p", "nodes_decimaton:=2"], "(did you mean 'nodes_decimation'?)"),
    ("flutter_monitor", ["--params-file", "PARAMS"], "warn_margn = 1.3: unknown parameter"),
    ("anemometer", ["--params-file", "OTHER"], "q.yaml: anemometr: names no node of this process "
     "(did you mean 'anemometer'?)"),
])
def test_misspelt_override_or_params_file_key_is_refused_with_a_did_you_mean(ros_env, tmp_path, node, kind,
                                                                            args, expect):
    params = tmp_path / "p.yaml"
    params.write_text("flutter_monitor:\n  ros__parameters:\n    warn_margn: 1.3\n")
    other = tmp_path / "q.yaml"
    other.write_text("/**:\n  ros__parameters:\n    seed: 3\nanemometr:\n  ros__parameters:\n    window: 2\n")
    args = [{"PARAMS": str(params), "OTHER": str(other)}.get(a, a) for a in args]
    proc = node(kind, ["--ros-args", *args], ros_env, 45)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = [ln for ln in proc.stderr.splitlines() if "configuration error" in ln]
    assert len(lines) == 1 and expect in lines[0], proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr


def test_node_parameter_files_are_the_only_defaults():
    """Every key of config/nodes/*.yaml is a parameter its node declares through ``param`` (so a stale key
    would be refused at start-up), and no twin node keeps a literal default in code."""
    import ast
    from pathlib import Path
    import re

    from skewwind_ros.nodes.parameters import node_defaults

    root = Path(__file__).resolve().parents[2]
    src = {n: (root / "skewwind_ros" / "nodes" / f"{n}.py").read_text()
           for n in ("anemometer", "aero_forces", "structure", "flutter_monitor", "twin_node")}
    from skewwind_ros.nodes.twin_node import _GATE_PARAMS

    def gates(text):  # TwinNode.gate_limits("field", ...) declares gate_* parameters by table
        return {_GATE_PARAMS[f][0] for call in re.findall(r"gate_limits\(([^)]*)\)", text)
                for f in re.findall(r'"(\w+)"', call)}

    from skewwind_ros.nodes.flutter_monitor import _MEASURED_PARAMS

    def tables(n):  # the flutter monitor declares its measured_* parameters from a table
        return {k for k, _d, _o in _MEASURED_PARAMS} if n == "flutter_monitor" else set()

    common = set(re.findall(r'param\(self, "(\w+)"', src["twin_node"]))
    assert common == set(node_defaults("aero_forces")) - {"gap_timeout_s"} - gates(src["aero_forces"])
    for n in ("anemometer", "aero_forces", "structure", "flutter_monitor"):
        declared = set(re.findall(r'param\(self, "(\w+)"', src[n])) | common | gates(src[n]) | tables(n)
        assert set(node_defaults(n)) == declared, n
        tree = ast.parse(src[n])
        literal = [c.args[1].value for c in ast.walk(tree) if isinstance(c, ast.Call)
                   and getattr(c.func, "id", "") == "declare" and len(c.args) > 2
                   and isinstance(c.args[2], ast.Constant)]
        assert not literal, f"{n} declares {literal} with a default in code"
    assert node_defaults("anemometer")["expected_nodes"] == ["aero_forces", "structure", "flutter_monitor"]


@pytest.mark.ros
@pytest.mark.timeout(90)
def test_a_params_file_shared_by_several_nodes_is_accepted(ros_env, tmp_path, node):
    """One file with sections for other nodes (as ROS users share them) does not trip the typo check."""
    shared = tmp_path / "shared.yaml"
    shared.write_text("structure:\n  ros__parameters:\n    nodes_decimation: 2\n"
                      "anemometer:\n  ros__parameters:\n    late_timeout_s: 3.0\n")
    proc = node("anemometer", ["--ros-args", "--params-file", str(shared), "-p", "mode:=live", "-p",
                               "duration_s:=1", "-p", "exit_when_done:=true"], ros_env, 80)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "configuration error" not in proc.stderr
