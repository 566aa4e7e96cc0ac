"""Declared node parameters with units, ranges and validation on set.

Every parameter is declared through :func:`declare` with a description that states its unit, a numeric range
(enforced by rcl itself) or a set of allowed strings (enforced by the callback this module installs), and
optionally ``read_only`` for values that only take effect at start-up. A rejected ``set_parameters`` returns
``successful=False`` with a reason naming the parameter, the value and the rule.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node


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
    from rclpy.parameter import Parameter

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
