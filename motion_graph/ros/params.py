"""Declaring and validating ROS parameters from one table of :class:`ParamSpec`.

Every parameter gets a ``ParameterDescriptor`` (description, range, choices) and is
validated by :func:`validate` from an ``add_on_set_parameters_callback``, both at
declaration (values from the command line or a launch file) and on every later change.

Numbers: a ``double`` parameter also accepts an integer (``rate:=50`` from a launch file
is an integer to YAML), so its descriptor allows dynamic typing and the range is checked
here; read it with :func:`get_float`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

Kind = Literal["double", "int", "bool", "string", "string_array", "double_array"]
ParamValue = bool | int | float | str | list[str] | list[float]


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter.

    Attributes:
        name: Parameter name.
        default: Default value.
        description: What it does, with its unit.
        kind: Value type.
        min: Smallest accepted number (numbers only).
        max: Largest accepted number (numbers only).
        choices: Accepted strings (strings only; empty: any).
        check: Extra validation: returns an error text, or None when the value is fine.
        read_only: Settable only at start-up (command line, launch file).
        any_scalar: Strings only: also accept an integer (an id like ``1`` that YAML reads
            as a number); read it with :func:`get_str`.
    """

    name: str
    default: ParamValue
    description: str
    kind: Kind = "double"
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] = ()
    check: Callable[[object], str | None] | None = None
    read_only: bool = False
    any_scalar: bool = False

    def constraints(self) -> str:
        """The accepted values as text (for the descriptor and error messages)."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.min is not None or self.max is not None:
            lo = "-inf" if self.min is None else f"{self.min:g}"
            hi = "inf" if self.max is None else f"{self.max:g}"
            return f"in [{lo}, {hi}]"
        return ""

    def descriptor(self) -> ParameterDescriptor:
        """The ROS descriptor of this parameter."""
        d = ParameterDescriptor(
            description=self.description,
            additional_constraints=self.constraints(),
            read_only=self.read_only,
            dynamic_typing=self.kind == "double" or self.any_scalar,
        )
        if self.kind == "double" and self.min is not None and self.max is not None:
            d.floating_point_range = [
                FloatingPointRange(from_value=float(self.min), to_value=float(self.max), step=0.0)
            ]
        if self.kind == "int" and self.min is not None and self.max is not None:
            d.integer_range = [
                IntegerRange(from_value=int(self.min), to_value=int(self.max), step=0)
            ]
        return d

    def error(self, value: object) -> str | None:
        """Why ``value`` is not accepted, or None when it is."""
        k = self.kind
        if k in ("double", "int"):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                return f"{self.name} must be a number, got {value!r}"
            if k == "int" and not isinstance(value, int):
                return f"{self.name} must be an integer, got {value!r}"
            x = float(value)
            if not math.isfinite(x):
                return f"{self.name} must be finite, got {value!r}"
            if (self.min is not None and x < self.min) or (self.max is not None and x > self.max):
                return f"{self.name} = {value!r} is not {self.constraints()}"
        elif k == "bool":
            if not isinstance(value, bool):
                return f"{self.name} must be true or false, got {value!r}"
        elif k == "string":
            if self.any_scalar and isinstance(value, int) and not isinstance(value, bool):
                value = str(value)
            if not isinstance(value, str):
                return f"{self.name} must be a string, got {value!r}"
            if self.choices and value not in self.choices:
                return f"{self.name} = {value!r} is not {self.constraints()}"
        elif k in ("string_array", "double_array") and not isinstance(value, (list, tuple)):
            return f"{self.name} must be a list, got {value!r}"
        if self.check is not None:
            return self.check(value)
        return None


def declare(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Register :func:`validate` as a set-parameters callback, then declare every parameter.

    Raises:
        rclpy.exceptions.InvalidParameterValueException: A value given at start-up is
            rejected (the message says why).
    """
    table = {s.name: s for s in specs}
    node.add_on_set_parameters_callback(lambda params: validate(table, params))
    for s in table.values():
        if s.kind == "string_array" and not s.default:
            node.declare_parameter(s.name, Parameter.Type.STRING_ARRAY, s.descriptor())
        else:
            node.declare_parameter(s.name, s.default, s.descriptor())


def validate(table: dict[str, ParamSpec], params: Sequence[Parameter[Any]]) -> SetParametersResult:
    """Accept the change only if every parameter of ``table`` in ``params`` is valid."""
    for p in params:
        spec = table.get(p.name)
        if spec is None:
            continue
        if p.type_ == Parameter.Type.NOT_SET:
            if spec.kind in ("string_array", "double_array") and not spec.default:
                continue  # declared by type with no value: an empty list (get_list)
            return SetParametersResult(successful=False, reason=f"{p.name} cannot be unset")
        err = spec.error(p.value)
        if err is not None:
            return SetParametersResult(successful=False, reason=err)
    return SetParametersResult(successful=True)


def get_float(node: Node, name: str) -> float:
    """A number parameter as a float."""
    return float(node.get_parameter(name).value)


def get_int(node: Node, name: str) -> int:
    """An integer parameter."""
    return int(node.get_parameter(name).value)


def get_str(node: Node, name: str) -> str:
    """A string parameter (a dynamically typed id is converted to text)."""
    return str(node.get_parameter(name).value)


def get_bool(node: Node, name: str) -> bool:
    """A boolean parameter."""
    return bool(node.get_parameter(name).value)


def get_list(node: Node, name: str) -> list[object]:
    """An array parameter as a list (empty when not set)."""
    try:
        v = node.get_parameter(name).value
    except ParameterUninitializedException:  # declared by type, no value yet
        return []
    return [] if v is None else list(v)


def get_floats(node: Node, name: str) -> list[float]:
    """A ``double_array`` parameter as a list of floats (empty when not set)."""
    v = node.get_parameter(name).value
    return [] if v is None else [float(x) for x in v]
