"""ROS 2 parameter files (``node: {ros__parameters: {...}}``), read without ROS.

The same file is handed to rclpy (``--ros-args --params-file``) and read here
by the DDS backend and the offline simulator, so both see the same values.
Nested maps become dotted names, ``/**`` applies to every node, and a node
may be named bare (``drillstring_plant``) or fully qualified
(``/drillstring/drillstring_plant``); more specific entries win.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from drillstring_sim.errors import ConfigError

ParamDoc = dict[str, dict[str, Any]]


def _flatten(prefix: str, value: Mapping, out: dict[str, Any], where: str) -> None:
    for k, v in value.items():
        if not isinstance(k, str) or not k:
            raise ConfigError(f"{where}: parameter name {k!r} must be a non-empty string")
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, Mapping):
            _flatten(name, v, out, where)
        else:
            out[name] = v


def _reject_nan(where: str, name: str, value: Any) -> None:
    items = value if isinstance(value, list) else [value]
    for v in items:
        if isinstance(v, float) and math.isnan(v):
            raise ConfigError(f"{where}: {name} = {value!r}: NaN is not a valid value")


def parse_params(text: str, where: str = "<string>") -> ParamDoc:
    """Parse parameter-file text into ``{node_key: {dotted_name: value}}``."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: not valid YAML: {e}") from None
    if doc is None:
        return {}
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: top level must be a map of node names")
    out: ParamDoc = {}
    for node, body in doc.items():
        if not isinstance(node, str):
            raise ConfigError(f"{where}: node name {node!r} must be a string")
        if not isinstance(body, Mapping) or set(body) != {"ros__parameters"}:
            raise ConfigError(
                f"{where}: node {node!r} must hold exactly one key 'ros__parameters' "
                "(ROS 2 parameter-file layout)"
            )
        params = body["ros__parameters"]
        if params is None:
            params = {}
        if not isinstance(params, Mapping):
            raise ConfigError(f"{where}: {node}.ros__parameters must be a map")
        flat: dict[str, Any] = {}
        _flatten("", params, flat, f"{where}: {node}")
        for name, value in flat.items():
            _reject_nan(f"{where}: {node}", name, value)
        out[node] = flat
    return out


def load_params(path: str | Path) -> ParamDoc:
    """Read a parameter file; a missing or unreadable file is a :class:`ConfigError`."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(f"parameter file {str(p)!r}: {e.strerror or e}") from None
    return parse_params(text, str(p))


def node_params(doc: ParamDoc, node_name: str, namespace: str = "/") -> dict[str, Any]:
    """Parameters that apply to one node: ``/**`` first, then bare, then fully qualified."""
    ns = namespace.rstrip("/")
    fq = f"{ns}/{node_name}" if ns else f"/{node_name}"
    merged: dict[str, Any] = {}
    for key in ("/**", node_name, fq.lstrip("/"), fq):
        merged.update(doc.get(key, {}))
    return merged
