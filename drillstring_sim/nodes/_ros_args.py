"""The subset of ROS 2 ``--ros-args`` the rig's nodes understand, on both backends.

Recognised between ``--ros-args`` and an optional ``--`` (several ``--ros-args`` blocks
may appear)::

    --params-file FILE          ROS 2 parameter YAML (``node: {ros__parameters: ...}``)
    -p NAME:=VALUE              one parameter (``--param`` too); VALUE is read as YAML
    -r __ns:=/NAMESPACE         node namespace (``--remap`` too)
    -r __node:=NAME             node name

``--params-file FILE`` is also accepted outside ``--ros-args`` (``drillstring-plant
--params-file config/paper.yaml``). Parameter sources are applied in the order given, so a later ``-p`` or params file wins
over an earlier one, as ``rcl`` does. Everything outside the ``--ros-args`` blocks is left
for the node's own argparse parser.

Examples
--------
>>> ra = parse_ros_args(["--rate", "2", "--ros-args", "-p", "vd:=5.5", "-r", "__ns:=/rig2"])
>>> ra.rest, ra.namespace, ra.sources
(['--rate', '2'], '/rig2', [('param', 'vd', 5.5)])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import yaml

from drillstring_sim.errors import ConfigError
from drillstring_sim.params_file import load_params, node_params
from drillstring_sim.ros import names

#: Parameters every ROS node has; the rig's nodes take them from the same sources.
GENERIC_PARAMETERS = frozenset({"use_sim_time"})


@dataclass
class RosArgs:
    """Parsed ``--ros-args``.

    Attributes
    ----------
    rest : list of str
        Arguments outside the ``--ros-args`` blocks (for the node's own parser).
    namespace : str or None
        ``-r __ns:=...`` (absolute, validated), last one wins.
    node_name : str or None
        ``-r __node:=...`` (validated), last one wins.
    sources : list of tuple
        ``("file", path, None)`` and ``("param", name, value)`` in command-line order.
    """

    rest: list[str] = field(default_factory=list)
    namespace: str | None = None
    node_name: str | None = None
    sources: list[tuple[str, str, Any]] = field(default_factory=list)

    def parameters(self, node_name: str, namespace: str) -> dict[str, Any]:
        """Flat parameters for one node: each source in order, later wins.

        Raises
        ------
        ConfigError
            If a params file is missing or malformed (the message names the file).
        """
        out: dict[str, Any] = {}
        for kind, key, value in self.sources:
            if kind == "file":
                out.update(node_params(load_params(key), node_name, namespace))
            else:
                out[key] = value
        return out


def _value(text: str, where: str) -> Any:
    """A ``-p`` value parsed as YAML, as rcl does (``5`` int, ``5.0`` float, ``true`` bool)."""
    try:
        return yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError as e:
        raise ConfigError(f"{where}: value {text!r} is not valid YAML ({e})") from None


def _split(arg: str, flag: str) -> tuple[str, str]:
    if ":=" not in arg:
        raise ConfigError(f"--ros-args {flag} {arg!r}: expected NAME:=VALUE")
    name, value = arg.split(":=", 1)
    if not name:
        raise ConfigError(f"--ros-args {flag} {arg!r}: the name is empty")
    return name, value


def parse_ros_args(argv: Sequence[str]) -> RosArgs:
    """Split ``argv`` into the node's own arguments and the ``--ros-args`` subset.

    Raises
    ------
    ConfigError
        An unsupported ``--ros-args`` flag, a flag without its value, a malformed
        ``NAME:=VALUE``, an invalid namespace or node name, or an unsupported remap.
    """
    out = RosArgs()
    args = list(argv)
    i = 0
    in_ros = False
    while i < len(args):
        a = args[i]
        if a == "--ros-args":
            in_ros = True
            i += 1
            continue
        if not in_ros and a != "--params-file":  # a bare --params-file is taken too
            out.rest.append(a)
            i += 1
            continue
        if a == "--":
            in_ros = False
            i += 1
            continue
        if a not in ("--params-file", "-p", "--param", "-r", "--remap"):
            raise ConfigError(
                f"--ros-args {a!r} is not supported; supported: --params-file FILE, "
                "-p NAME:=VALUE, -r __ns:=/NS, -r __node:=NAME"
            )
        if i + 1 >= len(args):
            raise ConfigError(f"--ros-args {a}: missing its value")
        v = args[i + 1]
        i += 2
        if a == "--params-file":
            out.sources.append(("file", v, None))
        elif a in ("-p", "--param"):
            name, text = _split(v, a)
            out.sources.append(("param", name, _value(text, f"-p {name}")))
        else:
            name, text = _split(v, a)
            try:
                if name == "__ns":
                    out.namespace = names.normalize_namespace(text)
                elif name == "__node":
                    out.node_name = names.validate_node_name(text)
                else:
                    raise ConfigError(
                        f"--ros-args -r {v!r}: only __ns:= and __node:= remaps are supported"
                    )
            except ValueError as e:
                raise ConfigError(f"--ros-args -r {v!r}: {e}") from None
    return out


def split_generic(params: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(node-specific, generic)`` parameters; generic ones are :data:`GENERIC_PARAMETERS`."""
    own = {k: v for k, v in params.items() if k not in GENERIC_PARAMETERS}
    generic = {k: v for k, v in params.items() if k in GENERIC_PARAMETERS}
    if "use_sim_time" in generic and not isinstance(generic["use_sim_time"], bool):
        raise ConfigError(f"use_sim_time = {generic['use_sim_time']!r}: must be true or false")
    return own, generic


def node_identity(
    argv: Sequence[str], node_name: str, namespace: str | None = None
) -> tuple[list[str], str, str | None]:
    """For nodes without parameters of their own (recorder, replay): take ``--ros-args``.

    Returns the remaining arguments, the node name (``-r __node:=``) and the namespace
    (``-r __ns:=``, None when not remapped). ``-p`` and ``--params-file`` entries may name
    only the generic parameters (``use_sim_time``); anything else is an error naming it.

    Raises
    ------
    ConfigError
    """
    ra = parse_ros_args(argv)
    name = ra.node_name or node_name
    own, _generic = split_generic(ra.parameters(name, ra.namespace or namespace or "/"))
    if own:
        raise ConfigError(
            f"{name} has no parameter(s) {', '.join(sorted(own))}; it takes only "
            f"{', '.join(sorted(GENERIC_PARAMETERS))}"
        )
    return ra.rest, name, ra.namespace
