"""ROS 2 command-line arguments (``--ros-args ... [--]``) with rcl's rules, for every backend.

Recognised inside ``--ros-args`` blocks (several may appear; ``--`` ends one), as rcl does:

=================================  ==========================================================
``-p/--param [node:]NAME:=VALUE``  a parameter, typed as rcl types YAML (see
                                   :mod:`drillstring_common.ros.params_file`); without ``node:``
                                   for every node (``/**``), with it for the node ``/node``
``--params-file FILE``             a ROS 2 parameter file, merged in order
``-r/--remap [node:]FROM:=TO``     ``__ns:=/ABS``, ``__node:=NAME`` (``__name``), or a topic /
                                   service name (relative, absolute, ``~/...``; ``rostopic://``
                                   and ``rosservice://`` restrict a rule to one kind)
``--log-level [LOGGER:=]LEVEL``    debug, info, warn, error, fatal, unset
``--log-file-name NAME``           the log file's name prefix
``--log-config-file FILE``         refused, as Jazzy's default logging backend (spdlog) does
``--enable|--disable-stdout-logs``, ``-rosout-logs``, ``-external-lib-logs``
``-e/--enclave PATH``              the security enclave (participant ``enclave=PATH;``)
=================================  ==========================================================

Anything else inside a block is an error naming it (rclpy: ``UnknownROSArgsError``).
``--params-file FILE`` outside ``--ros-args`` is taken too (``drillstring-plant --params-file
config/paper.yaml``). Everything outside the blocks is left for the node's own parser.

Examples
--------
>>> ra = parse_ros_args(["--rate", "2", "--ros-args", "-p", "vd:=5.5", "-r", "__ns:=/rig2"])
>>> ra.rest, ra.namespace("/drillstring", "plant"), ra.overrides.values_for("/rig2/plant")
(['--rate', '2'], '/rig2', {'vd': 5.5})
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from drillstring_common.errors import ConfigError
from drillstring_common.ros import names
from drillstring_common.ros.params_file import (
    ALL_NODES,
    Override,
    ParamOverrides,
    load_params,
    parse_value,
)

#: rcutils severities by name (case-insensitive), with the numbers Python's logging uses too.
LOG_LEVELS = {"unset": 0, "debug": 10, "info": 20, "warn": 30, "warning": 30, "error": 40,
              "fatal": 50}
_LOG_SWITCHES = ("stdout-logs", "rosout-logs", "external-lib-logs")
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

RemapKind = Literal["topic", "service", "name", "node", "namespace"]


@dataclass(frozen=True)
class Remap:
    """One ``-r`` rule.

    Attributes
    ----------
    node : str or None
        Only for the node of this (original) name; None = every node.
    kind : {"name", "topic", "service", "node", "namespace"}
        ``name`` applies to topics and services alike.
    source, target : str
        As written (names are expanded against each node when applied).
    """

    node: str | None
    kind: RemapKind
    source: str
    target: str


@dataclass
class RosArgs:
    """Parsed ROS arguments of one process.

    Attributes
    ----------
    rest : list of str
        Arguments outside the ``--ros-args`` blocks (for the node's own parser).
    ros : list of str
        The ROS arguments as given (``--ros-args ...``), to hand to rclpy unchanged.
    overrides : ParamOverrides
        Every ``-p`` and ``--params-file`` in command-line order (rcl's one store).
    remaps : list of Remap
        In command-line order (the first matching rule wins).
    log_levels : dict of str to int
        ``""`` is the default level; other keys are logger names.
    log_file_name : str or None
    stdout_logs, rosout_logs, external_lib_logs : bool
        The ``--enable-*`` / ``--disable-*`` switches (all on by default, as rcl).
    enclave : str or None
    """

    rest: list[str] = field(default_factory=list)
    ros: list[str] = field(default_factory=list)
    overrides: ParamOverrides = field(default_factory=ParamOverrides)
    remaps: list[Remap] = field(default_factory=list)
    log_levels: dict[str, int] = field(default_factory=dict)
    log_file_name: str | None = None
    stdout_logs: bool = True
    rosout_logs: bool = True
    external_lib_logs: bool = True
    enclave: str | None = None

    def _first(self, kind: RemapKind, node_name: str) -> str | None:
        for rule in self.remaps:
            if rule.kind == kind and rule.node in (None, node_name):
                return rule.target
        return None

    def node_name(self, default: str) -> str:
        """The node's name after ``__node:=`` remaps (``default`` when none applies)."""
        return self._first("node", default) or default

    def namespace(self, default: str, node_name: str) -> str:
        """The node's namespace after ``__ns:=`` remaps; ``node_name`` is the original name."""
        return self._first("namespace", node_name) or names.normalize_namespace(default)

    def remap_name(self, name: str, node_name: str, namespace: str,
                   kind: Literal["topic", "service"] = "topic") -> str:
        """The absolute name a node uses for ``name`` after the first matching remap rule.

        Both sides of a rule are expanded against the node (as ``rcl_remap_topic_name``);
        a name no rule matches comes back expanded.
        """
        expanded = names.resolve_topic_name(name, namespace, node_name)
        for rule in self.remaps:
            if rule.kind not in ("name", kind) or rule.node not in (None, node_name):
                continue
            if names.resolve_topic_name(rule.source, namespace, node_name) == expanded:
                return names.resolve_topic_name(rule.target, namespace, node_name)
        return expanded


def _split(arg: str, flag: str) -> tuple[str | None, str, str]:
    """``[node:]name:=value`` -> (node, name, value)."""
    if ":=" not in arg:
        raise ConfigError(f"--ros-args {flag} {arg!r}: expected [NODE:]NAME:=VALUE")
    head, value = arg.split(":=", 1)
    node = None
    if ":" in head and not head.startswith(("rostopic://", "rosservice://")):
        node, head = head.split(":", 1)
        if not _TOKEN.fullmatch(node):
            raise ConfigError(
                f"--ros-args {flag} {arg!r}: the node prefix {node!r} must be a plain node name "
                "(rcl takes no namespace or wildcard there)")
    if not head:
        raise ConfigError(f"--ros-args {flag} {arg!r}: the name is empty")
    return node, head, value


def _remap(arg: str) -> Remap:
    node, source, target = _split(arg, "-r")
    where = f"--ros-args -r {arg!r}"
    try:
        if source == "__ns":
            if not target.startswith("/"):
                raise ConfigError(f"{where}: the namespace must be absolute (start with '/'), "
                                  "as rcl requires")
            return Remap(node, "namespace", source, names.validate_namespace(target))
        if source in ("__node", "__name"):
            return Remap(node, "node", source, names.validate_node_name(target))
        kind: RemapKind = "name"
        for prefix, k in (("rostopic://", "topic"), ("rosservice://", "service")):
            if source.startswith(prefix):
                source, kind = source[len(prefix):], k  # type: ignore[assignment]
        names.validate_topic_name(source)
        names.validate_topic_name(target)
        return Remap(node, kind, source, target)
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"{where}: {e}") from None


def _param(arg: str, out: RosArgs) -> None:
    node, name, text = _split(arg, "-p")
    out.overrides.set(node or ALL_NODES, name, Override(parse_value(text, f"-p {arg}"),
                                                        f"-p {arg}"))


def _log_level(arg: str, out: RosArgs) -> None:
    logger, _, level = arg.rpartition(":=")
    if level.lower() not in LOG_LEVELS:
        raise ConfigError(f"--ros-args --log-level {arg!r}: the level must be one of "
                          f"{', '.join(k for k in LOG_LEVELS if k != 'warning')}")
    out.log_levels[logger] = LOG_LEVELS[level.lower()]


def _enclave(arg: str) -> str:
    try:
        return names.validate_namespace(arg)  # rcl: an enclave name follows the namespace rules
    except ValueError as e:
        raise ConfigError(f"--ros-args --enclave {arg!r}: {e}") from None


_WITH_VALUE = ("-p", "--param", "--params-file", "-r", "--remap", "--log-level",
               "--log-file-name", "--log-config-file", "-e", "--enclave")


def parse_ros_args(argv: Sequence[str]) -> RosArgs:
    """Split ``argv`` into the node's own arguments and its ROS arguments (rcl's rules).

    Raises
    ------
    ConfigError
        An unknown ROS argument, a flag without its value, a malformed rule, an invalid name,
        a relative ``__ns``, a missing or malformed parameter file; the message names it.
    """
    out = RosArgs()
    args = list(argv)
    i, in_ros, unknown = 0, False, []
    while i < len(args):
        a = args[i]
        if a == "--ros-args":
            in_ros = True
            out.ros.append(a)
            i += 1
            continue
        if not in_ros and a != "--params-file":
            out.rest.append(a)
            i += 1
            continue
        if in_ros and a == "--":
            in_ros = False
            out.ros.append(a)
            i += 1
            continue
        switch = a.removeprefix("--enable-").removeprefix("--disable-")
        if a.startswith(("--enable-", "--disable-")) and switch in _LOG_SWITCHES:
            setattr(out, switch.replace("-", "_"), a.startswith("--enable-"))
            out.ros.append(a)
            i += 1
            continue
        if a not in _WITH_VALUE:
            unknown.append(a)
            i += 1
            continue
        if i + 1 >= len(args):
            raise ConfigError(f"--ros-args {a}: missing its value")
        v = args[i + 1]
        if not in_ros:  # a bare --params-file: for rclpy, inside a block of its own
            out.ros += ["--ros-args", a, v, "--"]
        else:
            out.ros += [a, v]
        i += 2
        if a == "--params-file":
            out.overrides.merge(load_params(v))
        elif a in ("-p", "--param"):
            _param(v, out)
        elif a in ("-r", "--remap"):
            out.remaps.append(_remap(v))
        elif a == "--log-level":
            _log_level(v, out)
        elif a == "--log-file-name":
            out.log_file_name = v
        elif a == "--log-config-file":
            raise ConfigError(f"--ros-args --log-config-file {v!r}: not supported (Jazzy's "
                              "default logging backend, spdlog, takes no configuration file)")
        else:
            out.enclave = _enclave(v)
    if unknown:
        raise ConfigError(f"unknown ROS argument(s) {' '.join(map(repr, unknown))}; known: "
                          "-p/--param, --params-file, -r/--remap, --log-level, --log-file-name, "
                          "--enable-/--disable-{stdout,rosout,external-lib}-logs, -e/--enclave")
    return out
