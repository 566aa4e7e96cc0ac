"""package.xml declares every ROS package the code needs at run time: each ROS import of the package and of
launch/, and the package of each message type in the topic contract (imported by name, e.g. tf2_msgs)."""

from __future__ import annotations

import ast
import importlib.metadata as md
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

from skewwind_ros import contract

ROOT = Path(__file__).resolve().parents[1]


def _declared() -> set[str]:
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for tag in ("exec_depend", "depend") for e in root.iter(tag) if e.text}


def _pip_requirements() -> set[str]:
    """Distribution names (normalised) of the pip requirements that are not ROS packages."""
    out = set()
    for f in ("runtime.txt", "test.txt"):
        for line in (ROOT / "requirements" / f).read_text().splitlines():
            line = line.split("#", 1)[0].strip()
            if line:
                out.add(re.split(r"[<>=!~\[; ]", line, maxsplit=1)[0].lower().replace("_", "-"))
    return out


def _imports() -> dict[str, str]:
    """Top-level module -> the first file importing it (absolute imports of skewwind_ros/ and launch/)."""
    out: dict[str, str] = {}
    files = [*sorted((ROOT / "skewwind_ros").rglob("*.py")), *sorted((ROOT / "launch").glob("*.py"))]
    for f in files:
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for n in names:
                out.setdefault(n.split(".")[0], str(f.relative_to(ROOT)))
    return out


def _ros_packages() -> dict[str, str]:
    """The imported modules that are neither the standard library, this package, nor a pip requirement
    (a module of an uninstalled package, such as launch here, counts as ROS: nothing else provides it)."""
    pip = _pip_requirements()
    dists = md.packages_distributions()
    out = {}
    for mod, where in _imports().items():
        if mod in sys.stdlib_module_names or mod in ("skewwind_ros", "__future__"):
            continue
        if {d.lower().replace("_", "-") for d in dists.get(mod, [])} & pip:
            continue
        out[mod] = where
    return out


def test_every_ros_import_is_a_run_dependency_in_package_xml():
    declared = _declared()
    ros = _ros_packages()
    assert {"rclpy", "launch", "launch_ros"} <= set(ros)  # the check sees them (launch/twin.launch.py)
    missing = {m: w for m, w in ros.items() if m not in declared}
    assert not missing, f"imported but not an exec_depend/depend of package.xml: {missing}"


def test_every_contract_message_package_is_a_run_dependency():
    declared = _declared()
    pkgs = {t.type_name.split("/")[0] for t in contract.TOPICS}
    assert "tf2_msgs" in pkgs
    assert sorted(pkgs - declared) == []
