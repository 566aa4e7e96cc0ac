"""Package-level checks: the layering rule and the ament_python layout."""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ET

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "skewwind_ros"
#: The internal layers (README "Design", /ARCHITECTURE): a module may import its own package, a package of the
#: same rank, or a lower rank. The adapters are one layer with an order inside it: msgs < bag, dashboard <
#: nodes (the nodes use bag (recorder, replay) and the dashboard's state; bag and dashboard use msgs); the
#: entry points likewise: bench < cli (``skewwind bench`` runs bench/). ``skewwind_ros`` itself (the version)
#: and the plain foundation modules (the configuration kit, the topic contract: standard library, numpy,
#: PyYAML) are below everything.
LAYER_RANK = {
    "configkit": -1, "contract": -1,
    "theory": 0,
    "wind": 1, "structure": 1, "flutter": 1, "identification": 1, "estimation": 1,
    "twin": 2, "studies": 2,  # studies run TD cases with the in-process twin
    "msgs": 3, "bag": 4, "dashboard": 4, "nodes": 5,
    "bench": 6, "cli": 7,
}
#: Below the msgs line: no ROS package and no middleware (numpy, scipy, PyYAML only).
ROS_FREE = [name for name, rank in LAYER_RANK.items() if rank <= 2]
#: Not ROS packages, but middleware that belongs above the msgs line as well.
MIDDLEWARE = {"rosbags", "mcap", "mcap_ros2", "zenoh"}
_ROS_EXACT = {"rclpy", "rcl", "rcutils", "rcl_interfaces", "builtin_interfaces", "ament_index_python",
              "launch", "launch_ros", "launch_testing", "launch_testing_ros", "rosbag2_py", "message_filters",
              "rosidl_runtime_py", "ros2cli", "rpyutils", "rmw", "tf2_py", "tf2_ros", "tf_transformations",
              "osrf_pycommon", "domain_coordinator", "type_description_interfaces"}
_ROS_PREFIXES = ("rcl", "rmw", "rosidl", "ament_", "launch_", "ros2", "rosbag2", "tf2", "rosgraph")
_ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces", "_actions")

#: Known upward arrows still to be removed (commented, one line each: what removes it); the test fails for any
#: arrow not listed AND for a listed one that is gone (remove it then). Empty since issue 13.
PENDING_LAYER: set[tuple[str, str]] = set()
#: Known import cycles (as paths, the last module importing the first); their edges are ignored by the cycle
#: check, which fails as well once a listed edge is gone (remove the entry then). Empty since issue 13.
PENDING_CYCLES: list[tuple[str, ...]] = []


def is_ros(top: str) -> bool:
    """Whether the top-level module name ``top`` belongs to ROS 2 (or the middleware kept above msgs)."""
    return (top in _ROS_EXACT or top in MIDDLEWARE or top.startswith(_ROS_PREFIXES)
            or top.endswith(_ROS_SUFFIXES))


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


MODULES = _modules()


def _imports(name: str, *, function_level: bool = True) -> list[tuple[str, int, bool]]:
    """What module ``name`` imports: (absolute module, line, inside a function?) from its AST.

    ``from a import b`` counts as ``a.b`` when that is a module of the package, else as ``a``; relative
    imports are resolved. ``function_level=False`` keeps only what runs at import time (module and class
    bodies).
    """
    path = MODULES[name]
    pkg_parts = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = []

    def visit(node, in_func: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if inner and not function_level:
                continue
            if isinstance(child, ast.Import):
                out.extend((a.name, child.lineno, inner) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    base = ".".join(pkg_parts[:len(pkg_parts) - child.level + 1] + ([base] if base else []))
                for a in child.names:
                    sub = f"{base}.{a.name}"
                    out.append((sub if sub in MODULES else base, child.lineno, inner))
            visit(child, inner)

    visit(ast.parse(path.read_text(), filename=str(path)), False)
    return out


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "skewwind_ros" else None


def _layer_violations() -> dict[tuple[str, str], str]:
    """(importer, imported) -> description of every import against the layer order or the ROS-free rule."""
    bad = {}
    for name in MODULES:
        src = _layer(name)
        for target, line, in_func in _imports(name):
            path = MODULES[name]
            rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
            where = f"{rel}:{line}{' (in a function)' if in_func else ''}"
            top = target.split(".")[0]
            if top == "skewwind_ros":
                dst = _layer(target)
                if src is None or dst is None or dst == src:
                    continue
                if src not in LAYER_RANK or dst not in LAYER_RANK:
                    bad[(name, target)] = f"{where}: {src!r} or {dst!r} has no place in LAYER_RANK"
                elif LAYER_RANK[dst] > LAYER_RANK[src]:
                    bad[(name, target)] = f"{where}: {src} (rank {LAYER_RANK[src]}) imports {target} " \
                                          f"(rank {LAYER_RANK[dst]})"
            elif src in ROS_FREE and is_ros(top):
                bad[(name, top)] = f"{where}: ROS package {target!r} in the ROS-free layer {src}"
    return bad


def test_is_ros_knows_the_ros_packages():
    for top in ("rclpy", "rosidl_runtime_py", "std_msgs", "diagnostic_msgs", "ament_index_python",
                "rcl_interfaces", "builtin_interfaces", "rosbag2_py", "launch_ros", "std_srvs",
                "lifecycle_msgs", "rmw_zenoh_py", "zenoh", "mcap_ros2"):
        assert is_ros(top), top
    for top in ("numpy", "scipy", "yaml", "math", "skewwind_ros", "matplotlib", "hypothesis"):
        assert not is_ros(top), top


def test_layers_import_only_down_and_physics_no_ros():
    """Every import (module level and inside functions) points to its own layer or below (LAYER_RANK), and
    the ROS-free layers import no ROS package; PENDING_LAYER lists known exceptions (which must still
    exist)."""
    bad = _layer_violations()
    new = {k: v for k, v in bad.items() if k not in PENDING_LAYER}
    assert not new, "imports against the layers:\n" + "\n".join(sorted(new.values()))
    fixed = sorted(PENDING_LAYER - set(bad))
    assert not fixed, f"fixed, remove from PENDING_LAYER: {fixed}"


def test_layer_check_catches_an_upward_and_a_ros_import(monkeypatch, tmp_path):
    """The checker itself: an upward import inside a function and an ament_index_python import are found."""
    fake = tmp_path / "skewwind_ros" / "wind" / "fake.py"
    fake.parent.mkdir(parents=True)
    fake.write_text("def f():\n"
                    "    from skewwind_ros.twin import layout\n"
                    "    import ament_index_python.packages\n")
    monkeypatch.setitem(MODULES, "skewwind_ros.wind.fake", fake)
    bad = _layer_violations()
    assert ("skewwind_ros.wind.fake", "skewwind_ros.twin.layout") in bad
    assert ("skewwind_ros.wind.fake", "ament_index_python") in bad


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (as a path) per strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(set(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    out = []
    for comp in comps:  # a shortest cycle through the component's first module (breadth-first)
        start = min(comp)
        prev = {start: None}
        queue = [start]
        end = None
        while queue and end is None:
            v = queue.pop(0)
            for w in sorted(graph[v] & comp):
                if w == start:
                    end = v
                    break
                if w not in prev:
                    prev[w] = v
                    queue.append(w)
        path = [end]
        while prev[path[-1]] is not None:
            path.append(prev[path[-1]])
        out.append(path[::-1])
    return out


def _import_graph() -> dict[str, set[str]]:
    """Module -> package modules it imports, at module level or inside functions (a function-level import
    hides a cycle from the interpreter, not from the design)."""
    return {name: {t for t, _, _ in _imports(name) if t in MODULES and t != name} for name in MODULES}


def test_no_import_cycles():
    graph = _import_graph()
    pending = {(c[i], c[(i + 1) % len(c)]) for c in PENDING_CYCLES for i in range(len(c))}
    gone = sorted((a, b) for a, b in pending if b not in graph.get(a, set()))
    assert not gone, f"pending cycle broken, remove it from PENDING_CYCLES: {gone}"
    for a, b in pending:
        graph[a] = graph[a] - {b}
    cycles = _cycles(graph)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c + [c[0]]) for c in cycles)


def test_cycle_finder_reports_the_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"e"}}
    assert _cycles(g) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_physics_imports_in_a_python_without_ros():
    """Import every ROS-free subpackage with every ROS package (is_ros) made unimportable."""
    code = (
        "import sys\n"
        f"EXACT, PRE, SUF = {sorted(_ROS_EXACT | MIDDLEWARE)!r}, {_ROS_PREFIXES!r}, {_ROS_SUFFIXES!r}\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        top = name.split('.')[0]\n"
        "        if top in EXACT or top.startswith(PRE) or top.endswith(SUF):\n"
        "            raise ImportError('blocked ' + name)\n"
        "sys.meta_path.insert(0, Block())\n"
        "import skewwind_ros\n"
        + "".join(f"import skewwind_ros.{layer}\n" for layer in ROS_FREE
                  if (PKG / layer).is_dir() or (PKG / f"{layer}.py").is_file())
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_package_xml_and_setup_agree():
    root = ET.parse(ROOT / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "skewwind_ros"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "std_msgs", "geometry_msgs", "sensor_msgs", "diagnostic_msgs", "python3-numpy",
            "python3-scipy", "python3-yaml"} <= deps
    assert root.find("export/build_type").text == "ament_python"
    assert (ROOT / "resource" / "skewwind_ros").exists()
    assert "install_scripts=$base/lib/skewwind_ros" in (ROOT / "setup.cfg").read_text()


def test_skewwind_command_lists_subcommands():
    out = subprocess.run([sys.executable, "-m", "skewwind_ros.cli.main", "--help"], check=True,
                         capture_output=True, text=True, cwd=ROOT).stdout
    assert "usage: skewwind" in out
    assert "bench" in out


def test_colcon_style_install_layout(tmp_path):
    """What colcon's ament_python build does: setup.py install honouring setup.cfg.

    ``ros2 run skewwind_ros <node>`` looks for executables in ``<prefix>/lib/skewwind_ros`` and for the
    package in the ament index; both must be there, with config files under share/.
    """
    import shutil

    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "*.egg-info", "build",
                                                             "test-artifacts", "__pycache__"))
    prefix = tmp_path / "install"
    subprocess.run([sys.executable, "setup.py", "-q", "install", f"--prefix={prefix}",
                    "--single-version-externally-managed", f"--record={tmp_path / 'rec.txt'}"],
                   check=True, cwd=src, capture_output=True)
    scripts = {p.name for p in (prefix / "lib" / "skewwind_ros").iterdir()}
    assert {"skewwind", "anemometer", "aero_forces", "structure", "flutter_monitor", "recorder", "replay",
            "zenoh_bridge", "dashboard", "composed"} <= scripts
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "skewwind_ros").exists()
    assert (prefix / "share" / "skewwind_ros" / "package.xml").exists()
    for folder in ("config",):
        for f in (ROOT / folder).rglob("*"):
            if f.is_file():
                assert (prefix / "share" / "skewwind_ros" / f.relative_to(ROOT)).exists(), f


def test_bag_nodes_start_without_the_twin():
    """The recorder and replay nodes never build a twin: their start-up does not import the twin package
    (numpy's and rclpy's imports only; the twin's scipy.optimize and flutter stage cost ~0.55 CPU s more for
    every recorder and replay process, measured in BENCHMARKS.md ``## test suite``)."""
    code = ("import sys, skewwind_ros.nodes.recorder, skewwind_ros.nodes.replay\n"
            "print(sorted(m for m in sys.modules if m.startswith(('skewwind_ros.twin', 'scipy'))))")
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         cwd=ROOT).stdout
    assert out.strip() == "[]", out
