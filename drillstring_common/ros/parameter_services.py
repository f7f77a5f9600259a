"""The six ``rcl_interfaces`` parameter services and ``/parameter_events`` for a node whose
backend has no parameter machinery of its own (the DDS backend; rclpy nodes have rclpy's).

:class:`ParameterServices` serves a :class:`~drillstring_common.ros.parameters.ParameterTable`
under ``<node fqn>/list_parameters``, ``get_parameters``, ``set_parameters``,
``set_parameters_atomically``, ``describe_parameters`` and ``get_parameter_types``, with the
QoS rclpy gives them, and publishes every accepted change on ``/parameter_events``.
:class:`ParameterClient` is the other side: one node setting another's parameters through its
``set_parameters`` service (as ``ros2 param set`` does), on either backend. This module
converts between the table's Python values and the ROS messages; the rules live in the table.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from drillstring_common.errors import ConfigError
from drillstring_common.ros import msgs, names, qos
from drillstring_common.ros import parameters as P
from drillstring_common.ros.ros_args import RosArgs

_FIELDS = {P.BOOL: "bool_value", P.INTEGER: "integer_value", P.DOUBLE: "double_value",
           P.STRING: "string_value", P.BYTE_ARRAY: "byte_array_value",
           P.BOOL_ARRAY: "bool_array_value", P.INTEGER_ARRAY: "integer_array_value",
           P.DOUBLE_ARRAY: "double_array_value", P.STRING_ARRAY: "string_array_value"}


def to_message(value: P.Value) -> Any:
    """``rcl_interfaces/ParameterValue`` of a Python value."""
    t = P.type_of(value)
    if t == P.NOT_SET:
        return msgs.ParameterValue()
    field = _FIELDS[t]
    if t == P.BYTE_ARRAY:
        value = [bytes([b]) for b in value]  # type: ignore[union-attr]
    elif isinstance(value, (list, tuple)):
        value = list(value)
    return msgs.ParameterValue(type=t, **{field: value})


def from_message(pv: Any) -> P.Value | None:
    """The Python value of a ``ParameterValue`` (None for NOT_SET or an unknown type)."""
    field = _FIELDS.get(pv.type)
    if field is None:
        return None
    value = getattr(pv, field)
    if pv.type == P.BYTE_ARRAY:
        return bytes(b[0] if isinstance(b, (bytes, bytearray)) else int(b) for b in value)
    if pv.type == P.DOUBLE_ARRAY:
        return [float(v) for v in value]
    if pv.type in (P.BOOL_ARRAY, P.INTEGER_ARRAY, P.STRING_ARRAY):
        return list(value)
    return value


def descriptor(spec: P.ParameterSpec) -> Any:
    """``rcl_interfaces/ParameterDescriptor`` of a spec (ranges as rclpy reports them)."""
    ranges: dict[str, Any] = {}
    if spec.range is not None:
        lo, hi, step = spec.range
        if spec.type == P.DOUBLE:
            ranges["floating_point_range"] = [msgs.FloatingPointRange(
                from_value=float(lo), to_value=float(hi), step=float(step))]
        else:
            ranges["integer_range"] = [msgs.IntegerRange(
                from_value=int(lo), to_value=int(hi), step=int(step))]
    return msgs.ParameterDescriptor(
        name=spec.name, type=spec.type, description=spec.description,
        additional_constraints=spec.constraints, read_only=spec.read_only,
        dynamic_typing=False, **ranges)


def split_overrides(args: RosArgs, fqn: str, specs: Sequence[P.ParameterSpec]
                    ) -> tuple[dict[str, P.Value], list[str]]:
    """The start-up values of a node's declared parameters, and the names it ignores.

    An override for a name the node does not declare is ignored (and reported) when it came
    from a parameter file's wildcard node key (``/**``, ``/*``: meant for several nodes); from
    a ``-p`` or a file key naming this node exactly it is a typo, and an error. (rclpy ignores
    both silently; refusing a typo is stricter, and the same on both backends.)

    Raises
    ------
    ConfigError
        An undeclared name under an exact key, or a value of the wrong type or range, naming
        where it came from.
    """
    declared = {s.name: s for s in specs}
    values: dict[str, P.Value] = {}
    ignored: list[str] = []
    for name, (key, override) in args.overrides.matching(fqn).items():
        spec = declared.get(name)
        if spec is None:
            if "*" in key and not override.where.startswith("-p "):
                ignored.append(name)
                continue
            raise ConfigError(f"{override.where}: node {fqn} has no parameter {name!r}; "
                              f"valid: {', '.join(sorted(declared))}")
        reason = P.check_value(spec, override.value)
        if reason:
            raise ConfigError(f"{override.where}: {name} = {override.value!r}: {reason}")
        values[name] = override.value
    return values, ignored


def _set_result(r: P.SetResult) -> Any:
    return msgs.SetParametersResult(successful=r.successful, reason=r.reason)


class ParameterServices:
    """Serves ``table`` on ``node`` (a transport node with ``create_service``).

    Parameters
    ----------
    node : Node
    table : ParameterTable
    """

    def __init__(self, node: Any, table: P.ParameterTable) -> None:
        self.node, self.table = node, table
        base = node.fully_qualified_name
        self.events = node.create_publisher("/parameter_events",
                                            "rcl_interfaces/msg/ParameterEvent",
                                            qos.PARAMETER_EVENTS)
        self.services = [
            node.create_service(f"{base}/{name}", f"rcl_interfaces/srv/{srv}", handler)
            for name, srv, handler in (
                ("describe_parameters", "DescribeParameters", self._describe),
                ("get_parameters", "GetParameters", self._get),
                ("get_parameter_types", "GetParameterTypes", self._get_types),
                ("list_parameters", "ListParameters", self._list),
                ("set_parameters", "SetParameters", self._set),
                ("set_parameters_atomically", "SetParametersAtomically", self._set_atomically),
            )
        ]
        self._publish(table.initial_event())

    def _publish(self, event: P.ParameterEvent) -> None:
        def params(items: tuple[tuple[str, P.Value], ...]) -> list[Any]:
            return [msgs.Parameter(name=n, value=to_message(v)) for n, v in items]

        self.events.publish(msgs.ParameterEvent(
            stamp=msgs.stamp_from_ns(self.node.now_ns()), node=event.node,
            new_parameters=params(event.new), changed_parameters=params(event.changed)))

    def _flush_events(self) -> None:
        for event in self.table.drain_events():
            self._publish(event)

    def _describe(self, req: Any) -> Any:
        specs = self.table.describe(req.names) or []
        return msgs.DescribeParameters_Response(descriptors=[descriptor(s) for s in specs])

    def _get(self, req: Any) -> Any:
        values = self.table.get(req.names) or []
        return msgs.GetParameters_Response(values=[to_message(v) for v in values])

    def _get_types(self, req: Any) -> Any:
        return msgs.GetParameterTypes_Response(types=self.table.get_types(req.names) or [])

    def _list(self, req: Any) -> Any:
        names, prefixes = self.table.list(list(req.prefixes), int(req.depth))
        return msgs.ListParameters_Response(
            result=msgs.ListParametersResult(names=names, prefixes=prefixes))

    def _changes(self, req: Any) -> list[tuple[str, P.Value | None]]:
        return [(p.name, from_message(p.value)) for p in req.parameters]

    def _set(self, req: Any) -> Any:
        results = self.table.set(self._changes(req))
        self._flush_events()
        return msgs.SetParameters_Response(results=[_set_result(r) for r in results])

    def _set_atomically(self, req: Any) -> Any:
        result = self.table.set_atomically(self._changes(req))
        self._flush_events()
        return msgs.SetParametersAtomically_Response(result=_set_result(result))



class ParameterClient:
    """Sets parameters of the node ``target`` (its fully qualified name) from ``node``.

    Each :meth:`set` is one ``set_parameters`` request; the target's answer, one
    :class:`~drillstring_common.ros.parameters.SetResult` per parameter (the target's own
    checks: type, range, read-only, its ``on_set``), goes to ``on_result`` in the spinning
    thread. The caller decides how long to wait (:meth:`forget` drops a late answer).

    Parameters
    ----------
    node : Node
        The calling node (any backend).
    target : str
        Fully qualified name of the node whose parameters are set, e.g.
        ``/drillstring/drillstring_controller``.
    """

    SERVICE = "set_parameters"
    TYPE = "rcl_interfaces/srv/SetParameters"

    def __init__(self, node: Any, target: str) -> None:
        self.target = names.validate_full_topic_name(target)
        self.client = node.create_client(f"{self.target}/{self.SERVICE}", self.TYPE)

    def ready(self) -> bool:
        """Whether the target's ``set_parameters`` service is matched."""
        return self.client.service_is_ready()

    def set(self, values: Mapping[str, P.Value],
            on_result: Callable[[list[P.SetResult]], None]) -> int:
        """Ask the target to set ``values``; returns the request's id.

        Raises
        ------
        ParameterError
            A value no ROS parameter can hold (checked here, before anything is sent).
        """
        request = msgs.SetParameters_Request(parameters=[
            msgs.Parameter(name=name, value=to_message(v)) for name, v in values.items()])

        def answered(response: Any) -> None:
            on_result([P.SetResult(bool(r.successful), str(r.reason))
                       for r in response.results])

        return self.client.call_async(request, answered)

    def forget(self, request_id: int) -> None:
        """Drop a request's answer if it comes later."""
        self.client.forget(request_id)

    def close(self) -> None:
        self.client.close()
