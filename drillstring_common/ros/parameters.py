"""ROS 2 node parameters as data and rules, without a transport: declared, described, set.

A node declares its parameters once (:class:`ParameterSpec`: name, default, description with
the unit, range, read-only); a :class:`ParameterTable` holds the values and answers the six
``rcl_interfaces`` parameter services with rclpy's semantics (the reasons are rclpy's words):

- ``list``: names (and their dotted prefixes) under the given prefixes to a depth;
- ``get`` / ``describe`` / ``get_types``: an undeclared name makes the whole answer empty;
- ``set``: one result per parameter, each set atomically on its own; ``set_atomically``: all
  or none. A value must have the declared type (no dynamic typing: 5 for a double is refused),
  stay in its range, and not touch a read-only parameter; then the node's ``on_set`` hook may
  still refuse it with a reason (e.g. the values would build an invalid controller).

Accepted changes are reported to the ``on_change`` hook (the node applies them) and as a
:class:`ParameterEvent` for ``/parameter_events``. The DDS backend serves the table over the
ROS service mapping (:mod:`drillstring_common.ros.parameter_services`); the rclpy backend declares
the same specs as real rclpy parameters.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from drillstring_common.errors import ConfigError, ParameterError

# rcl_interfaces/msg/ParameterType
NOT_SET, BOOL, INTEGER, DOUBLE, STRING = 0, 1, 2, 3, 4
BYTE_ARRAY, BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = 5, 6, 7, 8, 9
TYPE_NAMES = {NOT_SET: "not set", BOOL: "bool", INTEGER: "integer", DOUBLE: "double",
              STRING: "string", BYTE_ARRAY: "byte array", BOOL_ARRAY: "bool array",
              INTEGER_ARRAY: "integer array", DOUBLE_ARRAY: "double array",
              STRING_ARRAY: "string array"}
#: rclpy's ``Node.PARAM_REL_TOL``: range ends and steps are compared with this tolerance.
REL_TOL = 1e-6
SEPARATOR = "."

Value = bool | int | float | str | bytes | list


def type_of(value: Any) -> int:
    """The ParameterType of a Python value (``rclpy.Parameter.Type.from_parameter_value``).

    Raises
    ------
    ParameterError
        For a value no ROS parameter can hold (a dict, a mixed list, ...).
    """
    if value is None:
        return NOT_SET
    if isinstance(value, bool):
        return BOOL
    if isinstance(value, int):
        return INTEGER
    if isinstance(value, float):
        return DOUBLE
    if isinstance(value, str):
        return STRING
    if isinstance(value, (bytes, bytearray)):
        return BYTE_ARRAY
    if isinstance(value, (list, tuple)):
        for t, kind in ((bool, BOOL_ARRAY), (int, INTEGER_ARRAY), (float, DOUBLE_ARRAY),
                        (str, STRING_ARRAY)):
            if all(type(v) is t for v in value):
                return kind
    raise ParameterError(f"{value!r}: not a ROS parameter value (bool, int, float, str, or a "
                         "list of one of them)")


@dataclass(frozen=True)
class ParameterSpec:
    """A declared parameter: what ``ros2 param describe`` shows.

    Attributes
    ----------
    name : str
        Dotted name, e.g. ``pd.k1``.
    default : bool, int, float, str or list
        Value before overrides; its type is the parameter's type.
    description : str
        What it is, with its unit.
    read_only : bool
        Fixed after start-up (e.g. the chain of the plant).
    range : (float, float, float) or None
        ``(from, to, step)`` of a double or integer parameter (step 0 = any value).
    constraints : str
        ``additional_constraints`` text, e.g. ``"> 0"``.
    """

    name: str
    default: Value
    description: str = ""
    read_only: bool = False
    range: tuple[float, float, float] | None = None
    constraints: str = ""

    def __post_init__(self) -> None:
        if not self.name or self.name.startswith(SEPARATOR) or self.name.endswith(SEPARATOR):
            raise ParameterError(f"parameter name {self.name!r}: must be a non-empty dotted name")
        t = type_of(self.default)
        if t == NOT_SET:
            raise ParameterError(f"parameter {self.name}: a default value is required")
        if isinstance(self.default, tuple):
            object.__setattr__(self, "default", list(self.default))
        if self.range is not None and t not in (DOUBLE, INTEGER):
            raise ParameterError(f"parameter {self.name}: a range needs a double or integer")

    @property
    def type(self) -> int:
        return type_of(self.default)


#: Every ROS node declares it (rclpy does so on its own; the DDS backend adds it).
USE_SIM_TIME = ParameterSpec("use_sim_time", False,
                             "take time from /clock (the node's clock follows sim time)")


@dataclass(frozen=True)
class ParameterEvent:
    """What ``/parameter_events`` reports for one accepted change (values by name)."""

    node: str
    new: tuple[tuple[str, Value], ...] = ()
    changed: tuple[tuple[str, Value], ...] = ()


@dataclass(frozen=True)
class SetResult:
    """``rcl_interfaces/SetParametersResult``."""

    successful: bool
    reason: str = ""


OnSet = Callable[[dict[str, Value]], str | None]
OnChange = Callable[[dict[str, Value]], None]


def _type_word(t: int) -> str:
    # rclpy's reason names the enum members: 'Type.DOUBLE'
    return f"Type.{next(k for k, v in _ENUM.items() if v == t)}"


_ENUM = {"NOT_SET": NOT_SET, "BOOL": BOOL, "INTEGER": INTEGER, "DOUBLE": DOUBLE,
         "STRING": STRING, "BYTE_ARRAY": BYTE_ARRAY, "BOOL_ARRAY": BOOL_ARRAY,
         "INTEGER_ARRAY": INTEGER_ARRAY, "DOUBLE_ARRAY": DOUBLE_ARRAY,
         "STRING_ARRAY": STRING_ARRAY}


def _in_range(spec: ParameterSpec, value: float) -> str | None:
    lo, hi, step = spec.range  # type: ignore[misc]
    lo, hi = min(lo, hi), max(lo, hi)
    if spec.type == DOUBLE:
        if math.isclose(value, lo, rel_tol=REL_TOL) or math.isclose(value, hi, rel_tol=REL_TOL):
            return None
        if not lo < value < hi:
            return f"Parameter {spec.name} out of range Min: {lo}, Max: {hi}, value: {value}"
        if step and not math.isclose(lo + round((value - lo) / step) * step, value,
                                     rel_tol=REL_TOL):
            return (f"The parameter value for {spec.name} is not close enough to a valid step. "
                    f"Min: {lo}, max: {hi}, value: {value}, step: {step}")
        return None
    if value in (lo, hi):
        return None
    if not lo < value < hi:
        return f"Parameter {spec.name} out of range. Min: {lo}, Max: {hi}, value: {value}"
    if step and (value - lo) % step:
        return (f"The parameter value for {spec.name} is not a valid step. "
                f"Min: {lo}, max: {hi}, value: {value}, step: {step}")
    return None


def check_value(spec: ParameterSpec, value: Value) -> str | None:
    """Why ``value`` cannot be ``spec``'s value (its type, its range), or None if it can."""
    try:
        t = type_of(value)
    except ParameterError as e:
        return f"parameter {spec.name}: {e}"
    if t == NOT_SET:
        return "Static parameter cannot be undeclared"
    if t != spec.type:
        return f"Wrong parameter type, expected '{_type_word(spec.type)}' got '{_type_word(t)}'"
    if spec.range is not None:
        return _in_range(spec, value)  # type: ignore[arg-type]
    return None


class ParameterTable:
    """The parameters of one node (see the module docstring).

    Parameters
    ----------
    node : str
        The node's fully qualified name (for events and messages).
    specs : sequence of ParameterSpec
    overrides : mapping of str to value
        Start-up values (params files, ``-p``) for some of the specs.
    on_set : callable, optional
        ``on_set(new_values) -> reason or None``: the node's own check of a change, with the
        full set of values the change would give; a reason refuses it.
    on_change : callable, optional
        ``on_change(changed_values)``: called after a change was accepted.

    Raises
    ------
    ConfigError
        An override of the wrong type or out of range (start-up errors, named).
    """

    def __init__(self, node: str, specs: Sequence[ParameterSpec],
                 overrides: Mapping[str, Value] | None = None, *,
                 on_set: OnSet | None = None, on_change: OnChange | None = None) -> None:
        self.node = node
        self.specs: dict[str, ParameterSpec] = {}
        for spec in specs:
            if spec.name in self.specs:
                raise ParameterError(f"parameter {spec.name} declared twice")
            self.specs[spec.name] = spec
        self.on_set = on_set
        self.on_change = on_change
        self.values: dict[str, Value] = {s.name: s.default for s in specs}
        for name, value in (overrides or {}).items():
            if name not in self.specs:
                raise ConfigError(f"node {node}: parameter {name} is not declared")
            reason = check_value(self.specs[name], value)
            if reason:
                raise ConfigError(f"node {node}: {reason}")
            self.values[name] = list(value) if isinstance(value, tuple) else value
        self.events: list[ParameterEvent] = []

    # --- queries (the get/list/describe services) -------------------------------------------

    def get(self, names: Iterable[str]) -> list[Value] | None:
        """Values of ``names``; None if any is undeclared (the service answers nothing then)."""
        names = list(names)
        if any(n not in self.specs for n in names):
            return None
        return [self.values[n] for n in names]

    def describe(self, names: Iterable[str]) -> list[ParameterSpec] | None:
        names = list(names)
        if any(n not in self.specs for n in names):
            return None
        return [self.specs[n] for n in names]

    def get_types(self, names: Iterable[str]) -> list[int] | None:
        names = list(names)
        if any(n not in self.specs for n in names):
            return None
        return [self.specs[n].type for n in names]

    def list(self, prefixes: Sequence[str] = (), depth: int = 0) -> tuple[list[str], list[str]]:
        """``(names, prefixes)`` as rclpy's ``list_parameters`` gives them (depth 0 = all)."""
        out_names: list[str] = []
        out_prefixes: list[str] = []

        def shallow(s: str) -> bool:
            return s.count(SEPARATOR) < depth

        recursive = not prefixes and depth == 0
        for name in self.values:
            if not recursive and not (not prefixes and shallow(name)) and not any(
                    name == p or (name.startswith(p + SEPARATOR)
                                  and (depth == 0 or shallow(name[len(p) + 1:])))
                    for p in prefixes):
                continue
            out_names.append(name)
            cut = name.rfind(SEPARATOR)
            if cut != -1 and name[:cut] not in out_prefixes:
                out_prefixes.append(name[:cut])
        return out_names, out_prefixes

    # --- changes (the set services) ---------------------------------------------------------

    def set_atomically(self, changes: Sequence[tuple[str, Value]]) -> SetResult:
        """Set all of ``changes`` or none (``set_parameters_atomically``)."""
        if not changes:
            return SetResult(True)
        undeclared = [n for n, _ in changes if n not in self.specs]
        if undeclared:
            return SetResult(False, "Invalid access to undeclared parameter(s): "
                             + ", ".join(undeclared))
        for name, value in changes:
            spec = self.specs[name]
            if spec.read_only:
                return SetResult(False, f"Trying to set a read-only parameter: {name}.")
            reason = check_value(spec, value)
            if reason:
                return SetResult(False, reason)
        new = dict(self.values)
        new.update((n, list(v) if isinstance(v, tuple) else v) for n, v in changes)
        if self.on_set is not None:
            reason = self.on_set(new)
            if reason:
                return SetResult(False, reason)
        changed = {n: new[n] for n, _ in changes}
        self.values = new
        self.events.append(ParameterEvent(self.node, changed=tuple(changed.items())))
        if self.on_change is not None:
            self.on_change(changed)
        return SetResult(True)

    def set(self, changes: Sequence[tuple[str, Value]]) -> list[SetResult]:
        """One result per change, each set on its own (``set_parameters``)."""
        return [self.set_atomically([c]) for c in changes]

    def initial_event(self) -> ParameterEvent:
        """The event a node publishes when it declares its parameters (all new)."""
        return ParameterEvent(self.node, new=tuple(self.values.items()))

    def drain_events(self) -> list[ParameterEvent]:
        out, self.events = self.events, []
        return out


class LiveConfig:
    """A node's configuration rebuilt from its parameters whenever they change.

    ``build(values)`` makes the configuration from the parameter values (raising a
    :class:`~drillstring_common.errors.DrillStringError` whose message is the reason for values it
    refuses); ``apply(config, changed)`` hands an accepted new configuration to the node's core.
    Pass :meth:`on_set` and :meth:`on_change` to ``Node.declare_parameters`` and :meth:`start`
    the values it returns.
    """

    def __init__(self, build: Callable[[dict[str, Value]], Any],
                 apply: Callable[[Any, dict[str, Value]], None]) -> None:
        self.build, self.apply = build, apply
        self.values: dict[str, Value] = {}

    def start(self, values: Mapping[str, Value]) -> Any:
        """The configuration at start-up (errors propagate: they are start-up errors)."""
        self.values = dict(values)
        return self.build(self.values)

    def on_set(self, values: dict[str, Value]) -> str | None:
        from drillstring_common.errors import DrillStringError

        try:
            self.build(values)
        except DrillStringError as e:
            return str(e)
        return None

    def on_change(self, changed: dict[str, Value]) -> None:
        self.values.update(changed)
        self.apply(self.build(self.values), changed)
