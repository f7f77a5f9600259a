"""How each message type crosses between the msgs classes and rosbags' generated serialisers.

One :class:`Plan` per type, built on first use from
:func:`~drillstring_common.ros.typesupport.fields` (see :mod:`drillstring_common.ros.codec`,
which uses them): the conversion of a msgs message into what rosbags' ``serialize_cdr`` takes
(numeric sequences as numpy arrays of their dtype, ``byte`` as rosbags' signed char, bounds
checked as cyclonedds checks them) and of rosbags' decoded dataclasses back into the msgs
classes (numeric sequences as lists).
"""

from __future__ import annotations

import array
import struct
from collections.abc import Callable
from functools import cache
from operator import attrgetter
from typing import Any, NamedTuple

from drillstring_common.ros import typesupport


@cache
def _msgs():
    """:mod:`drillstring_common.ros.msgs`, imported on first use (it pulls in cyclonedds)."""
    from drillstring_common.ros import msgs

    return msgs


#: ROS base type of a numeric sequence -> (``array.array`` code, numpy dtype) of its wire
#: array. ``array.array`` checks each element as ``struct`` does (a float in an integer field,
#: a value out of range, a string: errors), which ``numpy.asarray`` would convert silently.
#: ``byte`` is an octet here and in the msgs classes; on the wire its bytes are the same.
_NUMERIC: dict[str, tuple[str | None, str]] = {
    "bool": (None, "bool"), "byte": ("B", "uint8"), "uint8": ("B", "uint8"),
    "int8": ("b", "int8"), "int16": ("h", "int16"), "uint16": ("H", "uint16"),
    "int32": ("i", "int32"), "uint32": ("I", "uint32"), "int64": ("q", "int64"),
    "uint64": ("Q", "uint64"), "float32": ("f", "float32"), "float64": ("d", "float64"),
}


class Plan(NamedTuple):
    """How one type crosses between the msgs classes and rosbags' serialisers."""

    type_name: str
    store: Any
    #: msgs object -> an object rosbags' serialiser takes; None: the message itself will do.
    to_wire: Callable[[Any], Any] | None
    #: rosbags object -> msgs object.
    from_wire: Callable[[Any], Any]


@cache
def serde_errors() -> tuple[type[BaseException], ...]:
    """What rosbags and the conversions raise on a value that does not fit its ROS type."""
    from rosbags.serde import SerdeError

    return (SerdeError, struct.error, TypeError, AttributeError, ValueError, OverflowError)


def _octet_to_wire(value: int) -> int:
    # rosbags packs ROS ``byte`` as a signed char: the same octet, two's complement
    if not 0 <= value <= 255:
        raise ValueError(f"byte {value!r} outside 0..255")
    return value - 256 if value > 127 else value


def _octet_from_wire(value: int) -> int:
    return value & 0xFF


def _numbers(code: str | None, dtype_name: str) -> Callable[[Any], Any]:
    """A numeric sequence (list, tuple, bytes, numpy array) -> 1-D contiguous numpy array."""
    import numpy as np

    dtype, frombuffer, ndarray = np.dtype(dtype_name), np.frombuffer, np.ndarray

    def to_array(values: Any) -> Any:
        if type(values) is ndarray:
            if values.dtype == dtype and values.ndim == 1:
                return np.ascontiguousarray(values)  # the array itself when it already is
            values = values.tolist()  # another dtype or shape: checked element by element
        elif type(values) is not list and isinstance(values, (bytes, bytearray, str)) \
                and code != "B":
            # array.array would take a bytes object as raw memory, and a str as characters
            raise TypeError(f"{type(values).__name__} for a {dtype_name} sequence")
        if code is None:
            return np.array([bool(v) for v in values], dtype=dtype)
        return frombuffer(array.array(code, values), dtype)  # positional: keywords cost 0.3 µs

    return to_array


def _bounded(convert: Callable[[Any], Any] | None, bound: int, what: str) -> Callable:
    def check(value: Any) -> Any:
        if len(value) > bound:
            raise ValueError(f"{what} of length {len(value)} exceeds its bound {bound}")
        return value if convert is None else convert(value)

    return check


def _each(convert: Callable[[Any], Any]) -> Callable[[Any], list]:
    return lambda values: [convert(v) for v in values]


def _field_to_wire(kind: Any, spec: Any) -> Callable[[Any], Any] | None:
    """The conversion of one field's value for rosbags' serialiser (None: none needed)."""
    from rosbags.typesys.base import Nodetype

    if kind == Nodetype.BASE:
        name, bound = spec
        if name == "string":
            return _bounded(None, bound, "string") if bound else None
        return _octet_to_wire if name == "byte" else None
    if kind == Nodetype.NAME:
        return plan(spec).to_wire
    (sub_kind, sub_spec), size = spec
    if sub_kind == Nodetype.BASE and sub_spec[0] != "string":
        convert: Callable | None = _numbers(*_NUMERIC[sub_spec[0]])
    else:
        inner = _field_to_wire(sub_kind, sub_spec)
        convert = None if inner is None else _each(inner)
    if kind == Nodetype.SEQUENCE and size:
        return _bounded(convert, size, "sequence")
    return convert


def _field_from_wire(kind: Any, spec: Any) -> Callable[[Any], Any] | None:
    """The conversion of one decoded field's value to the msgs classes' (None: none needed)."""
    import numpy as np
    from rosbags.typesys.base import Nodetype

    if kind == Nodetype.BASE:
        return _octet_from_wire if spec[0] == "byte" else None
    if kind == Nodetype.NAME:
        return plan(spec).from_wire
    (sub_kind, sub_spec), _size = spec
    if sub_kind != Nodetype.BASE:
        return _each(_field_from_wire(sub_kind, sub_spec))
    base = sub_spec[0]
    if base == "string":
        return None  # rosbags gives a list of str already
    if kind == Nodetype.ARRAY and base in ("uint8", "byte"):
        return np.ndarray.tobytes  # the msgs classes keep uint8[N] as bytes, as cyclonedds
    if base == "byte":  # int8 in rosbags' store, octets 0..255 in ours
        return lambda a: a.view(np.uint8).tolist()
    return np.ndarray.tolist


def _rebuild(cls: type, names: list[str],
             converts: list[Callable[[Any], Any] | None]) -> Callable[[Any], Any]:
    """``obj -> cls(*fields of obj in .msg order, each through its conversion if it has one)``."""
    get = attrgetter(*names) if len(names) > 1 else (
        (lambda o, n=names[0]: (getattr(o, n),)) if names else (lambda o: ()))
    todo = [(i, f) for i, f in enumerate(converts) if f is not None]
    if not todo:
        return lambda obj: cls(*get(obj))

    def rebuild(obj: Any) -> Any:
        values = list(get(obj))
        for i, convert in todo:
            values[i] = convert(values[i])
        return cls(*values)

    return rebuild


@cache
def plan(type_name: str) -> Plan:
    cls = _msgs().message_class(type_name)  # UnknownNameError for a type the rig does not use
    store = typesupport.typestore()
    store.get_msgdef(type_name)  # rosbags generates its functions now, not on the first sample
    fields = typesupport.fields(type_name)[1]
    names = [name for name, _desc in fields]
    to_wire = [_field_to_wire(*desc) for _name, desc in fields]
    return Plan(
        type_name, store,
        _rebuild(store.types[type_name], names, to_wire) if any(to_wire) else None,
        _rebuild(cls, names, [_field_from_wire(*desc) for _name, desc in fields]),
    )


_CLASS_PLANS: dict[type, Plan] = {}


def plan_of(msg: Any) -> Plan:
    found = _CLASS_PLANS.get(type(msg))
    if found is None:  # type_name_of: UnknownNameError for anything but a msgs message
        found = _CLASS_PLANS[type(msg)] = plan(_msgs().type_name_of(msg))
    return found
