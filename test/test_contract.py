"""The topic contract (skewwind_ros.contract): the same topics and types as docs/topics.md, names spelled only
there, importable without ROS, and a QoS profile for every topic."""

from __future__ import annotations

import ast
from pathlib import Path
import re
import subprocess
import sys

import pytest

from skewwind_ros import contract

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "topics.md"
#: a table row of docs/topics.md naming a topic: | `/name` | pkg/Name [(latched)] | ...
_ROW = re.compile(r"^\| `(/[^`]+)` \| ([a-z][a-z0-9_]*/[A-Za-z0-9]+)( \(latched\))? \|")


def _documented() -> dict[str, tuple[str, bool]]:
    rows: dict[str, tuple[str, bool]] = {}
    for line in DOC.read_text().splitlines():
        if not line.startswith("| `/"):
            continue
        m = _ROW.match(line)
        assert m, f"docs/topics.md: a topic row without a 'pkg/Type' second column: {line[:100]}"
        name, type_short, latched = m.group(1), m.group(2), bool(m.group(3))
        assert name not in rows, f"docs/topics.md lists {name} twice"
        rows[name] = (type_short, latched)
    return rows


def _short(type_name: str) -> str:
    pkg, msg, name = type_name.split("/")
    assert msg == "msg", type_name
    return f"{pkg}/{name}"


def test_every_contract_topic_is_documented_with_its_type_and_vice_versa():
    docs = _documented()
    ours = {t.name: (_short(t.type_name), t.latched) for t in contract.TOPICS}
    assert sorted(set(ours) - set(docs)) == [], "in skewwind_ros.contract but not in docs/topics.md"
    assert sorted(set(docs) - set(ours)) == [], "in docs/topics.md but not in skewwind_ros.contract"
    for name, (type_short, latched) in ours.items():
        assert docs[name][0] == type_short, f"{name}: docs say {docs[name][0]}, the contract {type_short}"
        assert docs[name][1] == latched, f"{name}: docs and contract disagree on '(latched)'"


def test_the_documented_table_layouts_are_the_contracts():
    text = DOC.read_text()
    for name, layout in contract.TABLES.items():
        assert contract.topic_spec(name).type_name == "sensor_msgs/msg/PointCloud2"
        row = next(ln for ln in text.splitlines() if ln.startswith(f"| `{name}` |"))
        for f in layout.fields:
            assert re.search(rf"\b{f}\b", row), f"{name}: field {f!r} not in the docs row"
        assert f"| `{layout.frame}` |" in row, f"{name}: frame {layout.frame!r} not in the docs row"


def test_names_are_unique_and_patterns_build_per_sensor_topics():
    names = [t.name for t in contract.TOPICS]
    assert len(names) == len(set(names))
    assert all(t.qos in contract.QOS_ROLES for t in contract.TOPICS)
    assert contract.sensor_topic("accelerometer", "A1", predicted=True) == \
        contract.PREDICTED_ACCELEROMETER_TOPIC.replace("<id>", "A1")
    assert contract.sensor_topic("gnss", "<id>") == contract.GNSS_TOPIC
    for kind in contract.SENSOR_KINDS:
        assert contract.topic_spec(contract.sensor_topic(kind, "<id>")).qos == "sensor"
    with pytest.raises(ValueError, match="predicted per-sensor topic for sensor kind 'anemometer'"):
        contract.sensor_topic("anemometer", "W1", predicted=True)
    with pytest.raises(ValueError, match="not a topic of the contract"):
        contract.topic_spec(contract.NAMESPACE + "nope")


def _code_strings(path: Path):
    """(line, text) of every string constant in a module's code (f-string parts included, docstrings not)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            yield node.lineno, node.value


def test_topic_names_are_spelled_only_in_the_contract():
    """No other module (package or tests) writes a topic name in its code (docstrings may name topics)."""
    pat = re.compile(r"^\^?/skewwind/|^/diagnostics$|^/clock$")  # a name or name pattern, not prose
    offenders = []
    for folder in ("skewwind_ros", "test", "launch"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path == ROOT / "skewwind_ros" / "contract.py":
                continue
            for line, text in _code_strings(path):
                if pat.search(text):
                    offenders.append(f"{path.relative_to(ROOT)}:{line}: {text!r}")
    assert not offenders, "topic names outside skewwind_ros.contract:\n" + "\n".join(offenders)


def test_contract_imports_without_ros():
    code = (
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in {'rclpy', 'std_msgs', 'geometry_msgs', 'sensor_msgs',\n"
        "                                  'diagnostic_msgs', 'rosgraph_msgs', 'builtin_interfaces'}:\n"
        "            raise ImportError('blocked ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import skewwind_ros.contract, skewwind_ros.dashboard.topics, skewwind_ros.dashboard.config\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_every_topic_has_a_qos_profile_in_both_modes():
    qos = pytest.importorskip("skewwind_ros.msgs.qos")
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    for t in contract.TOPICS:
        for mode in ("live", "lockstep"):
            p = qos.profile(t, mode)
            latched = p.durability == DurabilityPolicy.TRANSIENT_LOCAL
            assert latched == t.latched, t.name
            if mode == "lockstep" and t.qos in ("sensor", "stream"):
                assert p.history == HistoryPolicy.KEEP_ALL and p.reliability == ReliabilityPolicy.RELIABLE
    with pytest.raises(ValueError, match="unknown QoS role"):
        qos.profile(contract.Topic("/x", "std_msgs/msg/String", "fast"), "live")
