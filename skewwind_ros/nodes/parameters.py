"""Declared node parameters with units, ranges and validation on set; defaults from config/nodes/*.yaml.

Every parameter is declared through :func:`declare` with a description that states its unit, a numeric range
(enforced by rcl itself) or a set of allowed strings (enforced by the callback this module installs), and
optionally ``read_only`` for values that only take effect at start-up. A rejected ``set_parameters`` returns
``successful=False`` with a reason naming the parameter, the value and the rule.

The twin's nodes take their defaults from one place, the parameter files: ``config/nodes/common.yaml``
(section ``/**``: parameters every twin node has) and ``config/nodes/<node>.yaml`` (section ``<node>``),
found by :func:`skewwind_ros.configkit.share_path`; :func:`param` declares a parameter with its default from
there (:func:`node_defaults`). The same files are what ``--params-file`` passes, so a node started bare and a
node started by the supervisor or the launch file run with the same values.

``<node> --help`` prints the node's parameters (name, type, unit, range or choices, default, description)
read from these declarations in the node's source (:func:`describe`; twin-node defaults from the parameter
files) and exits without starting ROS; a ``--params-file`` that is missing, unreadable or not YAML is refused
in one line before rcl reads it (:func:`skewwind_ros.nodes.params_files.check_params_files`).

An override nobody declared (``-p modee:=live``, a misspelt key in a params file) is refused at start-up by
:func:`refuse_unknown_overrides` with a did-you-mean (the node then exits 2: "refused its configuration").
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
import functools
import inspect
import sys
import textwrap
from types import SimpleNamespace
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from skewwind_ros.configkit import ConfigError, check_keys, did_you_mean, load_yaml, share_path

#: the parameter file of the parameters every twin node has (section ``/**``)
COMMON = "common"


@dataclass
class _Rule:
    choices: tuple[str, ...] | None
    check: Callable[[Any], str | None] | None


def _rules(node: Node) -> dict[str, _Rule]:
    rules = getattr(node, "_skewwind_param_rules", None)
    if rules is None:
        rules = {}
        node._skewwind_param_rules = rules

        def _on_set(params):
            for p in params:
                rule = rules.get(p.name)
                if rule is None:
                    continue
                if rule.choices is not None and p.value not in rule.choices:
                    return SetParametersResult(
                        successful=False,
                        reason=f"parameter {p.name!r}: value {p.value!r} not in {list(rule.choices)}")
                if rule.check is not None:
                    why = rule.check(p.value)
                    if why:
                        return SetParametersResult(successful=False,
                                                   reason=f"parameter {p.name!r}: value {p.value!r}: {why}")
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(_on_set)
    return rules


def _widen_integer_override(node: Node, name: str, default: Any) -> None:
    """A start-up override ``-p duration_s:=120`` (or ``duration_s: 120`` in a params file) of a float
    parameter arrives as an INTEGER, which rcl refuses for a DOUBLE parameter: take it as the float it means
    (integers are exact in a double up to 2^53). Also for lists of floats."""
    ov = getattr(node, "_parameter_overrides", {}).get(name)
    if ov is None or isinstance(default, bool):
        return
    if isinstance(default, float) and ov.type_ == Parameter.Type.INTEGER:
        node._parameter_overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(ov.value))
    elif (isinstance(default, list) and default and all(isinstance(x, float) for x in default)
          and ov.type_ == Parameter.Type.INTEGER_ARRAY):
        node._parameter_overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                                    [float(x) for x in ov.value])


def declare(node: Node, name: str, default: Any, description: str, *, unit: str = "-",
            range: tuple[float, float] | None = None, choices: Sequence[str] | None = None,
            check: Callable[[Any], str | None] | None = None, read_only: bool = False) -> Any:
    """Declare ``name`` on ``node`` and return its (possibly overridden) value.

    Parameters
    ----------
    default : bool, int, float, str or list
        Default value; its type is the parameter type.
    description : str
        What it means; the unit is appended as ``[unit]``.
    range : (lo, hi), optional
        Inclusive range, enforced by rcl for int/float parameters.
    choices : sequence of str, optional
        Allowed string values.
    check : callable, optional
        ``check(value) -> None`` if valid, else a reason string.
    """
    d = ParameterDescriptor(name=name, description=f"{description} [{unit}]", read_only=read_only)
    if range is not None:
        lo, hi = range
        if isinstance(default, bool):
            raise TypeError("range on a bool parameter")
        if isinstance(default, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    if choices is not None:
        d.additional_constraints = f"one of {list(choices)}"
    rules = _rules(node)
    rules[name] = _Rule(tuple(choices) if choices is not None else None, check)
    _widen_integer_override(node, name, default)
    value = node.declare_parameter(name, default, d).value
    if choices is not None and value not in choices:
        raise ValueError(f"{node.get_name()}: parameter {name!r}: value {value!r} not in {list(choices)}")
    if check is not None and (why := check(value)):
        raise ValueError(f"{node.get_name()}: parameter {name!r}: value {value!r}: {why}")
    if range is not None and not (range[0] <= value <= range[1]):
        raise ValueError(f"{node.get_name()}: parameter {name!r}: value {value!r} outside {list(range)}")
    return value


@functools.cache
def _file_section(stem: str, section: str) -> dict:
    path = share_path(f"config/nodes/{stem}.yaml")
    doc = load_yaml(path, what="node parameter file")
    if not isinstance(doc, dict):
        raise ConfigError(path, "", doc, f"must be a mapping {{{section}: {{ros__parameters: ...}}}}")
    check_keys(doc, [section], path)
    body = doc.get(section)
    if not isinstance(body, dict):
        raise ConfigError(path, section, body, "must be a mapping with the key ros__parameters")
    check_keys(body, ["ros__parameters"], path, section)
    params = body.get("ros__parameters") or {}
    if not isinstance(params, dict):
        raise ConfigError(path, f"{section}.ros__parameters", params, "must be a mapping")
    for k, v in params.items():
        if isinstance(v, list) and (not v or len({type(x) for x in v}) != 1):
            raise ConfigError(path, f"{section}.ros__parameters.{k}", v,
                              "a list default must be non-empty and of one type (it sets the parameter type)")
    return {k: (list(v) if isinstance(v, list) else v) for k, v in params.items()}


def node_defaults(node_kind: str) -> dict[str, Any]:
    """The defaults of a twin node: ``config/nodes/common.yaml`` (``/**``) updated by
    ``config/nodes/<node_kind>.yaml`` (``<node_kind>``); a fresh dict (the files are read once)."""
    out = dict(_file_section(COMMON, "/**"))
    out.update(_file_section(node_kind, node_kind))
    return {k: (list(v) if isinstance(v, list) else v) for k, v in out.items()}


def param(node: Node, name: str, description: str, **kw: Any) -> Any:
    """:func:`declare` with the default from the node's parameter files (:func:`node_defaults`, set on the
    node as ``_skewwind_defaults`` by :class:`~skewwind_ros.nodes.twin_node.TwinNode`)."""
    defaults = getattr(node, "_skewwind_defaults", None) or {}
    if name not in defaults:
        kind = getattr(node, "_skewwind_kind", node.get_name())
        raise ConfigError(f"config/nodes/{kind}.yaml", f"{kind}.ros__parameters.{name}",
                          why="missing: every twin node parameter has its default in the parameter files")
    return declare(node, name, defaults[name], description, **kw)


def refuse_unknown_overrides(nodes: Iterable[Node]) -> None:
    """Refuse a start-up override (``-p``, params file) that no node of this process declared.

    Called once every node of the process is built (in the composed mode a global ``-p`` reaches every node:
    a key is unknown only if none of them declared it). Raises a one-line ConfigError with a did-you-mean.
    """
    nodes = list(nodes)
    declared = {k for n in nodes for k in n._parameters}
    for n in nodes:
        for key, ov in getattr(n, "_parameter_overrides", {}).items():
            if key not in declared:
                raise ConfigError(n.get_name(), key, ov.value, f"unknown parameter (-p or params file)"
                                  f"{did_you_mean(key, declared)}")


def params_files(args: Sequence[str]) -> list[str]:
    """The ``--params-file F`` paths of a command line."""
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


def refuse_unmatched_params_files(args: Sequence[str], nodes: Iterable[Node]) -> None:
    """Refuse a params-file section that looks like a misspelt name of a node of this process
    (``anemometr:`` would be ignored by rcl, silently). A section naming another node is fine (one file may
    serve several processes); wildcards (``/**``, ``*``) apply to every node; ``/ns/node`` is ``node``. Read
    with the configkit's bounded loader; one-line ConfigError with the did-you-mean."""
    names = {n.get_name() for n in nodes}
    for path in params_files(args):
        doc = load_yaml(path, what="params file")
        if not isinstance(doc, dict):
            raise ConfigError(path, "", doc, "must be a mapping {<node>: {ros__parameters: ...}}")
        for section, body in doc.items():
            name = str(section).rsplit("/", 1)[-1]
            if "*" in str(section):
                continue
            if name not in names and (hint := did_you_mean(name, names)):
                raise ConfigError(path, str(section), why=f"names no node of this process{hint}")
            if name in names and (not isinstance(body, dict) or "ros__parameters" not in body):
                raise ConfigError(path, str(section), body, "must be a mapping with the key ros__parameters")


# ------------------------------------------------------------------------------------- --help, params files
@dataclass
class ParamDoc:
    """One declared parameter as ``--help`` shows it (read from the declarations, not from a running node)."""

    name: str
    type: str
    unit: str
    limits: str
    default: str
    description: str
    read_only: bool


_DECLARERS = {"param": 2, "declare": 3}  # function -> index of the description argument


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, list):
        return f"{_type_name(v[0]) if v else 'string'}[]"
    return {int: "int", float: "double", str: "string"}.get(type(v), "?")


def _num(x: Any) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _value(expr: ast.expr, env: dict[str, Any], local: dict[str, Any]) -> Any:
    """The value of a declaration's argument, evaluated in its module (``_MISSING`` when it needs a running
    node, e.g. ``self.cfg``)."""
    try:
        return eval(compile(ast.Expression(expr), "<declaration>", "eval"), env, dict(local))  # noqa: S307
    except Exception:  # noqa: BLE001 - depends on the node's state: shown as source text
        return _MISSING


_MISSING = object()


def _callee(call: ast.Call) -> str | None:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _bind(target: ast.expr, value: Any, local: dict[str, Any]) -> None:
    """``name = value`` or ``a, b = value`` into ``local`` (what does not fit is left unbound)."""
    if isinstance(target, ast.Name):
        local[target.id] = value
    elif (isinstance(target, ast.Tuple) and isinstance(value, (tuple, list))
          and len(value) == len(target.elts)):
        for t, v in zip(target.elts, value):
            _bind(t, v, local)


class _Walker:
    """Follows a node's ``__init__`` far enough to read its declarations: plain assignments, ``for`` loops
    and comprehensions over values known at import, both branches of an ``if``, and helper methods of the
    node called on ``self`` (``self.gate_limits("spike_k", ...)``). Each declaration call is collected with
    the local names it may use; whatever needs a running node stays unevaluated."""

    def __init__(self, cls: type, env: dict[str, Any]):
        self.cls, self.env = cls, env
        self.aliases = {"param": "param", "declare": "declare"}
        self.out: list[tuple[ast.Call, dict[str, Any], str]] = []

    def kind(self, call: ast.Call) -> str | None:
        return self.aliases.get(_callee(call) or "")

    def body(self, stmts: Sequence[ast.stmt], local: dict[str, Any], depth: int = 0) -> None:
        for st in stmts:
            if isinstance(st, ast.For):
                rows = _value(st.iter, self.env, local)
                for row in (rows if isinstance(rows, (list, tuple)) else ()):
                    inner = dict(local)
                    _bind(st.target, row, inner)
                    self.body(st.body, inner, depth)
                continue
            if isinstance(st, ast.If):
                self.body(st.body, local, depth)
                self.body(st.orelse, local, depth)
                continue
            if isinstance(st, (ast.With, ast.Try)):
                self.body(st.body, local, depth)
                continue
            self.calls(st, local, depth)
            if isinstance(st, ast.Assign) and len(st.targets) == 1:
                if isinstance(st.value, ast.Attribute) and st.value.attr in _DECLARERS:  # d = declare
                    if isinstance(st.targets[0], ast.Name):
                        self.aliases[st.targets[0].id] = st.value.attr
                    continue
                if not any(isinstance(n, ast.Call) and self.kind(n) for n in ast.walk(st.value)):
                    v = _value(st.value, self.env, local)
                    if v is not _MISSING:
                        _bind(st.targets[0], v, local)

    def calls(self, st: ast.stmt, local: dict[str, Any], depth: int) -> None:
        comp_calls: set[int] = set()
        for c in (n for n in ast.walk(st) if isinstance(n, (ast.DictComp, ast.ListComp, ast.SetComp))):
            g = c.generators[0]
            rows = _value(g.iter, self.env, local)
            if not isinstance(rows, (list, tuple)):  # not over known values (a declaration in its iter)
                continue
            for call in (n for n in ast.walk(c) if isinstance(n, ast.Call) and self.kind(n)):
                comp_calls.add(id(call))
                for row in rows:
                    inner = dict(local)
                    _bind(g.target, row, inner)
                    self.out.append((call, inner, self.kind(call)))
        for call in (n for n in ast.walk(st) if isinstance(n, ast.Call)):
            if id(call) in comp_calls:
                continue
            if self.kind(call):
                self.out.append((call, dict(local), self.kind(call)))
            elif (depth < 2 and isinstance(call.func, ast.Attribute) and isinstance(call.func.value, ast.Name)
                  and call.func.value.id == "self"):
                self.method(call, local, depth)

    def method(self, call: ast.Call, local: dict[str, Any], depth: int) -> None:
        """A helper method of the node that declares parameters (``self.gate_limits(...)``)."""
        fn = getattr(self.cls, call.func.attr, None)
        if not inspect.isfunction(fn) or fn.__module__.startswith("rclpy"):
            return
        args = [_value(a, self.env, local) for a in call.args]  # an unknown argument stays unbound
        try:
            bound = inspect.signature(fn).bind(None, *args)
            tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
        except (TypeError, OSError):
            return
        bound.apply_defaults()
        known = {k: v for k, v in bound.arguments.items()
                 if k != "self" and v is not _MISSING and not (isinstance(v, tuple) and _MISSING in v)}
        sub = _Walker(self.cls, vars(sys.modules[fn.__module__]))
        sub.body(tree.body[0].body, known, depth + 1)
        self.out += sub.out


def _calls(cls: type, local0: dict[str, Any]) -> list[tuple[ast.Call, dict[str, Any], str]]:
    """The parameter declarations of ``cls``'s own ``__init__`` (with the helpers it calls), in order."""
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls.__init__)))
    w = _Walker(cls, vars(sys.modules[cls.__module__]))
    w.body(tree.body[0].body, dict(local0))
    return w.out


def describe(classes: Sequence[type]) -> list[ParamDoc]:
    """Every parameter the nodes of ``classes`` declare (their base classes' first), with type, unit,
    range or choices, default and description, read from the declarations in their source; a twin node's
    defaults from its parameter files (:func:`node_defaults`). No ROS is started."""
    docs: dict[str, ParamDoc] = {}
    for top in classes:
        kind = inspect.signature(top.__init__).parameters.get("name")
        defaults: dict[str, Any] = {}
        me: dict[str, Any] = {}
        if kind is not None and isinstance(kind.default, str):  # a twin node: defaults from its files
            # the recorder and replay nodes import this module and never build a twin
            # lazy: the twin package (scipy.optimize, flutter: ~0.55 CPU s) only for a twin node's --help
            from skewwind_ros.twin import load_twin_config

            try:
                defaults = node_defaults(kind.default)
                me = {"self": SimpleNamespace(cfg=load_twin_config(None))}  # the default configuration
            except (ConfigError, FileNotFoundError):
                defaults = {}
        for cls in reversed([c for c in top.__mro__ if issubclass(c, Node) and c is not Node]):
            if "__init__" not in vars(cls):
                continue
            env = vars(sys.modules[cls.__module__])
            for call, local, which in _calls(cls, me):
                args = [_value(a, env, local) for a in call.args]
                kw: dict[str, Any] = {}
                for k in call.keywords:
                    v = _value(k.value, env, local)
                    if k.arg is None and isinstance(v, Mapping):
                        kw.update(v)
                    elif k.arg is not None:
                        kw[k.arg] = v
                if len(args) < 2 or not isinstance(args[1], str) or args[1] in docs:
                    continue
                name = args[1]
                if which == "param":
                    default = defaults.get(name, _MISSING)
                else:
                    default = args[2] if len(args) > 2 else _MISSING
                desc = args[_DECLARERS[which]] if len(args) > _DECLARERS[which] else ""
                if default is _MISSING and which == "declare" and len(call.args) > 2:
                    shown, typ = f"(from {ast.unparse(call.args[2])})", "?"
                elif default is not _MISSING:
                    shown, typ = repr(default), _type_name(default)
                else:
                    shown, typ = "?", "?"
                rng, ch = kw.get("range"), kw.get("choices")
                limits = (f"[{_num(rng[0])}, {_num(rng[1])}]" if isinstance(rng, (tuple, list)) else
                          "|".join(map(str, ch)) if isinstance(ch, (tuple, list)) else "")
                docs[name] = ParamDoc(name, typ, str(kw.get("unit", "-")), limits, shown,
                                      desc if isinstance(desc, str) else "(computed)",
                                      bool(kw.get("read_only", False)))
    return list(docs.values())


def help_requested(args: Sequence[str]) -> bool:
    """``-h`` or ``--help`` before ``--ros-args`` (a node's own command line)."""
    head = list(args[1:])
    if "--ros-args" in head:
        head = head[:head.index("--ros-args")]
    return "-h" in head or "--help" in head


def help_text(prog: str, classes: Sequence[type], summary: str = "") -> str:
    """The ``--help`` text of node command ``prog``: usage and the parameter table (:func:`describe`)."""
    rows = describe(classes)
    lines = [f"usage: {prog} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE]]", ""]
    if summary:
        lines += [summary, ""]
    lines.append("parameters (set with -p NAME:=VALUE or a --params-file; 'read-only': at start-up only):")
    w = max((len(r.name) for r in rows), default=4)
    for r in rows:
        lim = f" in {r.limits}" if r.limits else ""
        unit = "" if r.unit in ("-", "") else f" [{r.unit}]"
        ro = ", read-only" if r.read_only else ""
        lines.append(f"  {r.name:<{w}}  {r.type}{unit}, default {r.default}{lim}{ro}")
        lines.append(f"  {'':<{w}}  {r.description}")
    return "\n".join(lines)


def node_classes(factories: Sequence[Callable[..., Any]]) -> list[type]:
    """The node classes the factories of :func:`skewwind_ros.nodes.runtime.run_nodes` build
    (``lambda stop: AnemometerNode(stop)``: the names the lambda calls)."""
    out = []
    for f in factories:
        for name in getattr(getattr(f, "__code__", None), "co_names", ()):
            obj = getattr(f, "__globals__", {}).get(name)
            if isinstance(obj, type) and issubclass(obj, Node) and obj not in out:
                out.append(obj)
    return out
