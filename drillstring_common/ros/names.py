"""ROS 2 names: validation, expansion under a node namespace, and the ROS -> DDS topic mapping.

The rules are those of rcl/rmw (``rcl_validate_topic_name``, ``rmw_validate_full_topic_name``,
``rmw_validate_namespace``, ``rmw_validate_node_name``, ``rcl_expand_topic_name``), see
http://design.ros2.org/articles/topic_and_service_names.html. Every failure raises
:class:`~drillstring_common.errors.ParameterError` naming the bad name and the rule it broke.

Examples
--------
>>> resolve_topic_name("joint_states", namespace="/drillstring", node_name="plant")
'/drillstring/joint_states'
>>> resolve_topic_name("~/status", namespace="/drillstring", node_name="plant")
'/drillstring/plant/status'
>>> dds_topic_name("/drillstring/joint_states")
'rt/drillstring/joint_states'
"""

from __future__ import annotations

import re

from drillstring_common.errors import ParameterError

#: rmw: 255 minus 8 characters reserved for DDS prefixes such as ``rt``.
TOPIC_MAX_LENGTH = 255 - 8
#: rmw: a namespace leaves room for the shortest topic below it (``/X``).
NAMESPACE_MAX_LENGTH = TOPIC_MAX_LENGTH - 2
#: rmw: an arbitrary but fixed limit.
NODE_NAME_MAX_LENGTH = 255
#: Prefix rmw puts before the absolute ROS name of a topic on DDS.
DDS_TOPIC_PREFIX = "rt"
#: Prefixes (and suffixes) of a service's request and reply topics on DDS.
DDS_REQUEST_PREFIX, DDS_REPLY_PREFIX = "rq", "rr"

_ALNUM_UNDERSCORE = re.compile(r"[A-Za-z0-9_]*")
_FULL_TOPIC_CHARS = re.compile(r"[A-Za-z0-9_/]*")
_TOPIC_CHARS = re.compile(r"[A-Za-z0-9_/~{}]*")
_SUBSTITUTION = re.compile(r"\{([^{}]*)\}")


def _fail(kind: str, name: str, rule: str) -> ParameterError:
    return ParameterError(f"{kind} {name!r} is invalid: {rule}")


def _first_bad_char(name: str, allowed: re.Pattern[str]) -> int | None:
    match = allowed.match(name)
    end = match.end() if match else 0
    return end if end < len(name) else None


def validate_node_name(name: str) -> str:
    """Check a node name (``plant``, ``pd_controller``) and return it.

    Rules: not empty; only ``[A-Za-z0-9_]``; must not start with a digit; at most 255 chars.

    Raises
    ------
    ParameterError
        Naming the node name and the rule it broke.
    """
    if not isinstance(name, str):
        raise ParameterError(f"node name {name!r} must be a str")
    if not name:
        raise _fail("node name", name, "must not be empty")
    bad = _first_bad_char(name, _ALNUM_UNDERSCORE)
    if bad is not None:
        raise _fail(
            "node name", name, f"character {name[bad]!r} at index {bad}: only alphanumerics and '_'"
        )
    if name[0].isdigit():
        raise _fail("node name", name, "must not start with a number")
    if len(name) > NODE_NAME_MAX_LENGTH:
        raise _fail("node name", name, f"longer than {NODE_NAME_MAX_LENGTH} characters")
    return name


def _check_absolute(kind: str, name: str, *, allow_root: bool, max_length: int) -> None:
    if not name:
        raise _fail(kind, name, "must not be empty")
    if name[0] != "/":
        raise _fail(kind, name, "must be absolute, i.e. start with '/'")
    if name == "/" and allow_root:
        return
    if name[-1] == "/":
        raise _fail(kind, name, "must not end with '/'")
    bad = _first_bad_char(name, _FULL_TOPIC_CHARS)
    if bad is not None:
        raise _fail(
            kind, name, f"character {name[bad]!r} at index {bad}: only alphanumerics, '_' and '/'"
        )
    if "//" in name:
        raise _fail(kind, name, "must not contain repeated '/'")
    for token in name[1:].split("/"):
        if token[0].isdigit():
            raise _fail(kind, name, f"token {token!r} starts with a number")
    if len(name) > max_length:
        raise _fail(kind, name, f"longer than {max_length} characters")


def validate_namespace(namespace: str) -> str:
    """Check an absolute node namespace (``/``, ``/drillstring``, ``/rig1/sim``) and return it.

    Rules: starts with ``/``; no trailing ``/`` (except the root ``/``); only
    ``[A-Za-z0-9_/]``; no ``//``; no token starting with a digit; at most 245 chars.

    Raises
    ------
    ParameterError
        Naming the namespace and the rule it broke.
    """
    if not isinstance(namespace, str):
        raise ParameterError(f"namespace {namespace!r} must be a str")
    _check_absolute("namespace", namespace, allow_root=True, max_length=NAMESPACE_MAX_LENGTH)
    return namespace


def normalize_namespace(namespace: str | None) -> str:
    """Namespace as rcl stores it: ``None``/``""`` -> ``/``, ``rig1`` -> ``/rig1``; then validated.

    Raises
    ------
    ParameterError
        If the (normalized) namespace is invalid.
    """
    if namespace is None or namespace == "":
        return "/"
    if not isinstance(namespace, str):
        raise ParameterError(f"namespace {namespace!r} must be a str")
    if not namespace.startswith("/"):
        namespace = "/" + namespace
    return validate_namespace(namespace)


def validate_full_topic_name(name: str) -> str:
    """Check an absolute, expanded topic name (``/drillstring/joint_states``) and return it.

    Rules: starts with ``/``; does not end with ``/``; only ``[A-Za-z0-9_/]``; no ``//``;
    no token starting with a digit; at most 247 chars.

    Raises
    ------
    ParameterError
        Naming the topic and the rule it broke.
    """
    if not isinstance(name, str):
        raise ParameterError(f"topic name {name!r} must be a str")
    _check_absolute("topic name", name, allow_root=False, max_length=TOPIC_MAX_LENGTH)
    return name


def validate_topic_name(name: str) -> str:
    """Check a topic name as a user writes it (relative, absolute or ``~``-private).

    Rules: not empty; only ``[A-Za-z0-9_/~{}]``; does not end with ``/``; ``~`` only as
    the first character and then followed by ``/`` (or alone); balanced ``{}``
    substitutions containing only ``[A-Za-z0-9_]``; no ``//``; no token starting with a digit.

    Raises
    ------
    ParameterError
        Naming the topic and the rule it broke.
    """
    if not isinstance(name, str):
        raise ParameterError(f"topic name {name!r} must be a str")
    if not name:
        raise _fail("topic name", name, "must not be empty")
    bad = _first_bad_char(name, _TOPIC_CHARS)
    if bad is not None:
        raise _fail(
            "topic name",
            name,
            f"character {name[bad]!r} at index {bad}: only alphanumerics, '_', '/', '~', '{{', '}}'",
        )
    if name.endswith("/"):
        raise _fail("topic name", name, "must not end with '/'")
    if "~" in name[1:]:
        raise _fail("topic name", name, "'~' is only allowed as the first character")
    if name.startswith("~") and len(name) > 1 and name[1] != "/":
        raise _fail("topic name", name, "'~' must be followed by '/'")
    depth = 0
    for ch in name:
        depth += {"{": 1, "}": -1}.get(ch, 0)
        if depth not in (0, 1):
            raise _fail("topic name", name, "unbalanced or nested '{}' substitution")
    if depth:
        raise _fail("topic name", name, "unbalanced '{}' substitution")
    for content in _SUBSTITUTION.findall(name):
        if not content or _first_bad_char(content, _ALNUM_UNDERSCORE) is not None:
            raise _fail(
                "topic name", name, f"substitution {{{content}}} must be alphanumerics and '_'"
            )
    if "//" in name:
        raise _fail("topic name", name, "must not contain repeated '/'")
    for token in name.lstrip("~/").split("/"):
        if token and token[0].isdigit():
            raise _fail("topic name", name, f"token {token!r} starts with a number")
    return name


def fully_qualified_node_name(namespace: str, node_name: str) -> str:
    """``/drillstring`` + ``plant`` -> ``/drillstring/plant``; ``/`` + ``plant`` -> ``/plant``."""
    namespace = validate_namespace(namespace)
    node_name = validate_node_name(node_name)
    return ("" if namespace == "/" else namespace) + "/" + node_name


def resolve_topic_name(name: str, namespace: str = "/", node_name: str | None = None) -> str:
    """Expand a topic name to its absolute form, as ``rcl_expand_topic_name`` does.

    Parameters
    ----------
    name : str
        Absolute (``/clock``), relative (``joint_states``) or private (``~/status``).
        ``{node}``, ``{ns}`` and ``{namespace}`` substitutions are expanded.
    namespace : str
        The node's absolute namespace.
    node_name : str, optional
        The node's name; needed for ``~`` and ``{node}``.

    Returns
    -------
    str
        The absolute, validated topic name.

    Raises
    ------
    ParameterError
        If any input is invalid, a substitution is unknown, or ``~``/``{node}`` is used
        without a node name.
    """
    validate_topic_name(name)
    namespace = validate_namespace(namespace)
    if node_name is not None:
        validate_node_name(node_name)

    def need_node(what: str) -> str:
        if node_name is None:
            raise ParameterError(f"topic name {name!r}: {what} needs a node name to expand")
        return node_name

    def substitute(match: re.Match[str]) -> str:
        key = match.group(1)
        if key == "node":
            return need_node("{node}")
        if key in ("ns", "namespace"):
            return namespace
        raise ParameterError(
            f"topic name {name!r}: unknown substitution {{{key}}} (known: node, ns, namespace)"
        )

    if name.startswith("~"):
        name = fully_qualified_node_name(namespace, need_node("'~'")) + name[1:]
    name = _SUBSTITUTION.sub(substitute, name)
    if not name.startswith("/"):
        name = ("" if namespace == "/" else namespace) + "/" + name
    # a substitution may have produced '//' (e.g. '{ns}/x' in the root namespace)
    name = re.sub("/+", "/", name)
    return validate_full_topic_name(name)


def dds_topic_name(ros_topic: str) -> str:
    """DDS topic for an absolute ROS topic: ``/drillstring/wob`` -> ``rt/drillstring/wob``.

    Raises
    ------
    ParameterError
        If ``ros_topic`` is not a valid absolute topic name (resolve relative names first).
    """
    return DDS_TOPIC_PREFIX + validate_full_topic_name(ros_topic)


def dds_service_topics(ros_service: str) -> tuple[str, str]:
    """Request and reply DDS topics of an absolute service name (the rmw mapping).

    >>> dds_service_topics("/ns/node/get_parameters")
    ('rq/ns/node/get_parametersRequest', 'rr/ns/node/get_parametersReply')

    Raises
    ------
    ParameterError
        If ``ros_service`` is not a valid absolute name.
    """
    name = validate_full_topic_name(ros_service)
    return f"{DDS_REQUEST_PREFIX}{name}Request", f"{DDS_REPLY_PREFIX}{name}Reply"


def ros_topic_name(dds_topic: str) -> str:
    """Inverse of :func:`dds_topic_name`: ``rt/drillstring/wob`` -> ``/drillstring/wob``.

    Raises
    ------
    ParameterError
        If ``dds_topic`` is not ``rt`` followed by a valid absolute topic name.
    """
    if not dds_topic.startswith(DDS_TOPIC_PREFIX + "/"):
        raise ParameterError(
            f"DDS topic {dds_topic!r} is not a ROS topic: must start with {DDS_TOPIC_PREFIX + '/'!r}"
        )
    return validate_full_topic_name(dds_topic[len(DDS_TOPIC_PREFIX) :])
