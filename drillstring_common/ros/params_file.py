"""ROS 2 parameter overrides with rcl's rules: parameter files, ``-p`` values, node matching.

What a Jazzy node does with ``--params-file`` and ``-p`` (``rcl_yaml_param_parser`` and
rclpy's ``_populate_node_parameters_from_rcl_params``), so the DDS backend and the offline tools
read the same file into the same values as rclpy:

- **One ordered store** (:class:`ParamOverrides`) of node key -> parameters, filled in
  command-line order; a node key keeps the place where it first appeared, a later value of the
  same parameter under the same key overwrites it. ``-p name:=v`` goes under ``/**``,
  ``-p node:name:=v`` under ``node``.
- **Node keys** are nested maps joined by ``/`` down to ``ros__parameters``
  (``drillstring: {drillstring_plant: {ros__parameters: ...}}`` is ``drillstring/drillstring_plant``).
  A key matches a node when, with a leading ``/`` added, it matches the node's fully qualified
  name, ``/*`` standing for one namespace token and ``/**`` for any number (so a bare
  ``drillstring_plant`` matches only ``/drillstring_plant``, in the root namespace). A node
  takes the parameters of every matching key, in the store's order, later ones winning.
- **Values** are typed as rcl types a YAML scalar (:func:`rcl_value`): quoted -> string; else
  the bools ``y Y yes Yes YES true True TRUE on On ON`` (and the ``n``/``no``/``false``/``off``
  spellings), then ``strtol`` (base 0: ``0x10``, ``010`` octal), then ``strtod`` (``3e4``,
  ``.5``, ``inf``, ``.nan``), else a string. A sequence must hold one type. Nested maps under
  ``ros__parameters`` become dotted names.

Every failure is a :class:`~drillstring_common.errors.ConfigError` naming the file (or ``-p``),
the line and the rule.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from drillstring_common.errors import ConfigError
from drillstring_common.ros import names

PARAMS_KEY = "ros__parameters"
#: The node key of ``-p name:=value`` (every node).
ALL_NODES = "/**"

_TRUE = frozenset(["Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"])
_FALSE = frozenset(["N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"])
_SPACE = " \t\n\v\f\r"
_INT = re.compile(r"([+-]?)(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)")
_DEC_FLOAT = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_HEX_FLOAT = re.compile(r"[+-]?0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)([pP][+-]?[0-9]+)?")
_INF_NAN = re.compile(r"[+-]?(inf(inity)?|nan(\([0-9A-Za-z_]*\))?)", re.IGNORECASE)
_YAML_INF_NAN = frozenset([".nan", ".NaN", ".NAN", ".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF", "-.inf", "-.Inf", "-.INF"])
_INT64 = 2**63
_DBL_MIN = 2.2250738585072014e-308  # smallest normal double: glibc's strtod sets ERANGE below


def _strtol(text: str) -> int | None:
    """C ``strtol(text, &end, 0)`` when it reads all of ``text`` without ``ERANGE``, else None."""
    m = _INT.fullmatch(text.lstrip(_SPACE))
    if m is None:
        return None
    sign, body = m.groups()
    if body[:2] in ("0x", "0X"):
        v = int(body, 16)
    elif body[0] == "0":
        v = int(body, 8)
    else:
        v = int(body)
    v = -v if sign == "-" else v
    return v if -_INT64 <= v < _INT64 else None


def _strtod(text: str) -> float | None:
    """C ``strtod(text, &end)`` when it reads all of ``text`` without ``ERANGE``, else None."""
    s = text.lstrip(_SPACE)
    if _INF_NAN.fullmatch(s):
        return float(s.split("(")[0])
    if m := _HEX_FLOAT.fullmatch(s):
        mantissa = m.group(1)
        v = float.fromhex(f"{'-' if s[0] == '-' else ''}0x{mantissa}{m.group(2) or 'p0'}")
    elif m := _DEC_FLOAT.fullmatch(s):
        mantissa = m.group(1)
        v = float(s)
    else:
        return None
    nonzero = any(c not in "0." for c in mantissa)
    if math.isinf(v) or (nonzero and abs(v) < _DBL_MIN):
        return None  # overflow or underflow: strtod sets ERANGE, rcl keeps the text
    return v


def rcl_value(text: str, quoted: bool = False) -> bool | int | float | str:
    """The typed value rcl gives one YAML scalar (``get_value`` of rcl_yaml_param_parser).

    Parameters
    ----------
    text : str
        The scalar as written (without its quotes).
    quoted : bool
        Whether it was single- or double-quoted in YAML: then it is always a string.

    Examples
    --------
    >>> [rcl_value(t) for t in ("3e4", "5", "0x10", "010", "on", "TrUe", ".inf", "1e400")]
    [30000.0, 5, 16, 8, True, 'TrUe', inf, '1e400']
    >>> rcl_value("5", quoted=True)
    '5'
    """
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    as_int = _strtol(text)
    if as_int is not None:
        return as_int
    if text in _YAML_INF_NAN:
        return float(text.replace(".", "").lower())
    as_float = _strtod(text)
    return text if as_float is None else as_float


@dataclass(frozen=True)
class Override:
    """One parameter value from a file or ``-p``.

    Attributes
    ----------
    value : bool, int, float, str or list of one of them
    where : str
        Its source for messages: ``"config/paper.yaml:12"`` or ``"-p wob:=3e4"``.
    """

    value: Any
    where: str


class ParamOverrides:
    """rcl's parameter-override store: node key -> parameter name -> :class:`Override`,
    both in the order they first appeared."""

    def __init__(self) -> None:
        self._nodes: dict[str, dict[str, Override]] = {}

    def set(self, node_key: str, name: str, override: Override) -> None:
        """Add or overwrite one parameter under ``node_key``."""
        self._nodes.setdefault(node_key, {})[name] = override

    def merge(self, other: ParamOverrides) -> None:
        """Apply ``other`` after this one (a later ``--params-file``)."""
        for key, params in other._nodes.items():
            for name, override in params.items():
                self.set(key, name, override)

    @property
    def node_keys(self) -> tuple[str, ...]:
        return tuple(self._nodes)

    def entries(self, node_key: str) -> dict[str, Override]:
        return dict(self._nodes.get(node_key, {}))

    def matching(self, fqn: str) -> dict[str, tuple[str, Override]]:
        """The overrides that apply to the node ``fqn``, each with the node key it came from
        (the last matching key in the store's order wins, as in rclpy)."""
        out: dict[str, tuple[str, Override]] = {}
        for key, params in self._nodes.items():
            if node_key_matches(key, fqn):
                out.update((name, (key, o)) for name, o in params.items())
        return out

    def for_node(self, fqn: str) -> dict[str, Override]:
        """The overrides that apply to the node ``fqn`` (e.g. ``/drillstring/drillstring_plant``)."""
        return {name: o for name, (_key, o) in self.matching(fqn).items()}

    def values_for(self, fqn: str) -> dict[str, Any]:
        """:meth:`for_node` without the sources."""
        return {name: o.value for name, o in self.for_node(fqn).items()}

    def __bool__(self) -> bool:
        return bool(self._nodes)

    def __repr__(self) -> str:
        return f"ParamOverrides({ {k: {n: o.value for n, o in v.items()} for k, v in self._nodes.items()} })"


_TOKEN = "[A-Za-z0-9_]+"


def node_key_matches(node_key: str, fqn: str) -> bool:
    """Whether a parameter-file node key applies to the node ``fqn``, as rclpy decides it.

    >>> [node_key_matches(k, "/drillstring/drillstring_plant") for k in
    ...  ("drillstring_plant", "/**/drillstring_plant", "/drillstring/*", "/**", "/*")]
    [False, True, True, True, False]
    """
    key = node_key if node_key.startswith("/") else "/" + node_key
    # rclpy replaces "/*" by a one-token group and leaves the rest as regex: the "*" left over
    # from "/**" repeats the group (any number of tokens). A checked key holds nothing but
    # name characters, "/" and "*", so nothing else is special.
    pattern = key.replace("/*", f"(/{_TOKEN})")
    return re.fullmatch(pattern, fqn) is not None


def _check_node_key(key: str, where: str) -> None:
    """rcl's check of a node key: ``/**``, or [namespace/]node where a namespace token or the
    node may be a ``*`` / ``**`` wildcard and everything else follows the ROS name rules."""
    if key == ALL_NODES:
        return
    ns, _, node = key.rpartition("/")
    try:
        if ns:
            tokens = [t for t in ns.split("/") if t not in ("*", "**")] if ns != "/" else []
            if "" in tokens[1:] or (tokens[:1] == [""] and not ns.startswith("/")):
                raise ConfigError(f"node key {key!r}: empty namespace token")
            plain = "/" + "/".join(t for t in tokens if t)
            if plain != "/":
                names.validate_namespace(plain)
        if node not in ("*", "**"):
            names.validate_node_name(node)
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"{where}: node key {key!r}: {e}") from None


def _check_no_aliases(text: str, where: str) -> None:
    try:
        for event in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(event, yaml.AliasEvent):
                line = event.start_mark.line + 1
                raise ConfigError(f"{where}:{line}: YAML aliases are not supported (rcl refuses them)")
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML: {e}") from None


def _scalar(node: yaml.Node, where: str) -> Any:
    line = node.start_mark.line + 1
    if node.style not in ("'", '"') and node.value == "":
        raise ConfigError(f"{where}:{line}: no value (rcl needs one; quote '' for an empty string)")
    return rcl_value(node.value, quoted=node.style in ("'", '"'))


_TYPE_WORD = {bool: "bool", int: "integer", float: "double", str: "string"}


def _sequence(node: yaml.SequenceNode, where: str) -> list[Any]:
    line = node.start_mark.line + 1
    values = []
    for item in node.value:
        if not isinstance(item, yaml.ScalarNode):
            raise ConfigError(f"{where}:{line}: a parameter list holds scalars only")
        values.append(_scalar(item, where))
    if not values:
        raise ConfigError(f"{where}:{line}: an empty list has no element type (rcl reads no value)")
    kinds = {type(v) for v in values}
    if len(kinds) > 1:
        words = ", ".join(sorted(_TYPE_WORD[k] for k in kinds))
        raise ConfigError(f"{where}:{line}: a parameter list must hold one type, got {words}")
    return values


def _parameters(node: yaml.Node, prefix: str, where: str) -> Iterator[tuple[str, Override]]:
    if not isinstance(node, yaml.MappingNode):
        line = node.start_mark.line + 1
        raise ConfigError(f"{where}:{line}: {PARAMS_KEY} must hold a map of parameters")
    for key, value in node.value:
        if not isinstance(key, yaml.ScalarNode) or not key.value:
            raise ConfigError(f"{where}:{key.start_mark.line + 1}: a parameter name must be "
                              "a non-empty scalar")
        name = f"{prefix}.{key.value}" if prefix else key.value
        line = value.start_mark.line + 1
        if isinstance(value, yaml.MappingNode):
            yield from _parameters(value, name, where)
        elif isinstance(value, yaml.SequenceNode):
            yield name, Override(_sequence(value, where), f"{where}:{line}")
        else:
            yield name, Override(_scalar(value, where), f"{where}:{line}")


def _nodes(node: yaml.Node, parts: list[str], where: str, out: ParamOverrides) -> None:
    if not isinstance(node, yaml.MappingNode):
        line = node.start_mark.line + 1
        raise ConfigError(f"{where}:{line}: expected a map of node names down to {PARAMS_KEY} "
                          "(ROS 2 parameter-file layout)")
    for key, value in node.value:
        line = key.start_mark.line + 1
        if not isinstance(key, yaml.ScalarNode) or not key.value:
            raise ConfigError(f"{where}:{line}: a node name must be a non-empty scalar")
        if key.value.startswith(PARAMS_KEY):
            if not parts:
                raise ConfigError(f"{where}:{line}: no node name before {PARAMS_KEY}")
            node_key = "/".join(parts)
            _check_node_key(node_key, f"{where}:{line}")
            out._nodes.setdefault(node_key, {})
            for name, override in _parameters(value, "", where):
                out.set(node_key, name, override)
        else:
            _nodes(value, [*parts, key.value], where, out)


def parse_params(text: str, where: str = "<string>") -> ParamOverrides:
    """Parse parameter-file text with rcl's rules (see the module docstring).

    Raises
    ------
    ConfigError
        Not YAML, not the ROS 2 layout, aliases, empty values or mixed-type lists.
    """
    _check_no_aliases(text, where)
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML: {e}") from None
    out = ParamOverrides()
    if root is not None:
        _nodes(root, [], where, out)
    return out


def load_params(path: str | Path) -> ParamOverrides:
    """Read a parameter file; a missing or unreadable file is a :class:`ConfigError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"parameter file {str(p)!r}: {e.strerror or e}") from None
    return parse_params(text, str(p))


def parse_value(text: str, where: str) -> Any:
    """The value of a ``-p name:=VALUE``: one YAML scalar or a flow list, typed as rcl does.

    Raises
    ------
    ConfigError
        Empty, not YAML, a map, or a list of mixed types.
    """
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader) if text.strip() else None
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: value {text!r} is not valid YAML ({e})") from None
    if node is None:
        raise ConfigError(f"{where}: the value is empty (rcl needs one; quote '' for an empty "
                          "string)")
    if isinstance(node, yaml.SequenceNode):
        return _sequence(node, where)
    if isinstance(node, yaml.MappingNode):
        raise ConfigError(f"{where}: a value cannot be a map")
    return _scalar(node, where)
