"""The transports' message codec: rosbags' generated (de)serialisers, the rig's message classes.

:func:`encode` / :func:`decode` (what the DDS and rclpy backends call for every sample) run the
classic CDR (XCDR1) functions ``rosbags`` generates from each type's definition, through the
project's one type store (:func:`drillstring_common.ros.typesupport.typestore`), for every
type. Node code keeps the :mod:`drillstring_common.ros.msgs` classes on both sides: rosbags'
serialiser reads fields by attribute, so a message goes in as it is, except that numeric
sequences must be contiguous numpy arrays of the field's dtype (and a ``byte`` is signed in
rosbags' store, an octet in ours); :func:`to_rosbags` converts those fields, checking them as
cyclonedds does. rosbags decodes to its own dataclasses with numpy arrays; :func:`from_rosbags`
turns them into the ``msgs`` classes with lists, so a subscriber gets exactly what
:func:`msgs.decode` gives. Both conversions are built once per type from
:func:`~drillstring_common.ros.typesupport.fields`. tests/ros/test_codec.py checks the bytes
and the decoded messages against cyclonedds (:func:`msgs.encode` / :func:`msgs.decode`, the
reference) for every type the rig uses.

Why rosbags and not a codec of our own: ``benchmarks/bench_codec.py`` timed the hand-written
JointState/Float64 codec this module held before against rosbags and cyclonedds. A rig cycle
(plant and controller, 10 ms) cost 84 µs with it, 61 µs with rosbags and 194 µs with cyclonedds
(rosbags was 2.8x to 3.7x faster on the types it left to cyclonedds, and within 0.6x to 2.2x
of it on its own two), so 237 hand-written lines did not earn their keep. With rosbags and
the conversions above the cycle costs {CYCLE} (bench_codec.py, {DATE}).

An offline bag knows all its samples up front: :class:`JointStateLayout` and
:func:`encode_float64_array` encode whole arrays of them at once with numpy, row ``k`` byte for
byte :func:`encode` of the ``k``-th message. That does earn its lines: the 50001 JointStates
of a 500 s run take {BULK}.

Layout reminders (OMG XCDR1, the ROS 2 wire format): a 4-byte encapsulation header
(``00 01`` little endian, ``00 00`` big endian, two option bytes), then the body, every
primitive aligned to its size counted from the body's start; a string is a uint32 length
that counts the terminating NUL, the UTF-8 bytes, the NUL; a sequence is a uint32 count, then
the elements (doubles aligned to 8).
"""

from __future__ import annotations

import array
import struct
from collections.abc import Callable
from functools import cache
from operator import attrgetter
from typing import Any, NamedTuple

from drillstring_common.errors import ParameterError
from drillstring_common.ros import cdr, typesupport


@cache
def _msgs():
    """:mod:`drillstring_common.ros.msgs`, imported on first use: it pulls in cyclonedds (~90 ms),
    which the bulk encoders (an offline bag) never need."""
    from drillstring_common.ros import msgs

    return msgs


# --- one message at a time: rosbags' serialisers, the msgs classes on our side --------------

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


class _Plan(NamedTuple):
    """How one type crosses between the msgs classes and rosbags' serialisers."""

    type_name: str
    store: Any
    #: msgs object -> an object rosbags' serialiser takes; None: the message itself will do.
    to_wire: Callable[[Any], Any] | None
    #: rosbags object -> msgs object.
    from_wire: Callable[[Any], Any]


@cache
def _serde_errors() -> tuple[type[BaseException], ...]:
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
        return _plan(spec).to_wire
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
        return _plan(spec).from_wire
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
def _plan(type_name: str) -> _Plan:
    cls = _msgs().message_class(type_name)  # UnknownNameError for a type the rig does not use
    store = typesupport.typestore()
    store.get_msgdef(type_name)  # rosbags generates its functions now, not on the first sample
    fields = typesupport.fields(type_name)[1]
    names = [name for name, _desc in fields]
    to_wire = [_field_to_wire(*desc) for _name, desc in fields]
    return _Plan(
        type_name, store,
        _rebuild(store.types[type_name], names, to_wire) if any(to_wire) else None,
        _rebuild(cls, names, [_field_from_wire(*desc) for _name, desc in fields]),
    )


_CLASS_PLANS: dict[type, _Plan] = {}


def _plan_of(msg: Any) -> _Plan:
    plan = _CLASS_PLANS.get(type(msg))
    if plan is None:  # type_name_of: UnknownNameError for anything but a msgs message
        plan = _CLASS_PLANS[type(msg)] = _plan(_msgs().type_name_of(msg))
    return plan


def prepare(type_name: str) -> None:
    """Build the (de)serialisers of ``type_name`` now (~10 ms a type), so that the first
    sample on a 100 Hz loop is not the slow one; publishers and subscriptions call it.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    """
    _plan(type_name)


def to_rosbags(msg: Any) -> Any:
    """``msg`` as rosbags' ``serialize_cdr`` (the project's type store) takes it: the message
    itself, or for a type with numeric sequences, ``byte`` or bounded fields a rosbags
    dataclass with those fields converted (nested messages converted where they need it).

    Raises
    ------
    UnknownNameError
        If ``msg`` is not a :mod:`~drillstring_common.ros.msgs` message.
    ParameterError
        If a converted field does not fit its ROS type.
    """
    plan = _plan_of(msg)
    if plan.to_wire is None:
        return msg
    try:
        return plan.to_wire(msg)
    except _serde_errors() as exc:
        raise ParameterError(_unencodable(msg, exc)) from exc


def from_rosbags(type_name: str, obj: Any) -> Any:
    """A rosbags message of ``type_name`` (what ``deserialize_cdr`` returns) as the
    :mod:`~drillstring_common.ros.msgs` class, numeric sequences as lists: equal to what
    :func:`msgs.decode` gives for the same bytes.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    """
    return _plan(type_name).from_wire(obj)


def _unencodable(msg: Any, exc: BaseException) -> str:
    kind = "struct.error" if isinstance(exc, struct.error) else type(exc).__name__
    return (f"cannot encode {type(msg).__name__} {msg!r}: a field does not fit its ROS type "
            f"({kind}: {exc})")


def encode(msg: Any) -> bytes:
    """Classic CDR, little endian, header included: byte for byte :func:`msgs.encode`.

    Raises
    ------
    UnknownNameError
        If ``msg`` is not a :mod:`~drillstring_common.ros.msgs` message.
    ParameterError
        If a field does not fit its ROS type.
    """
    plan = _plan_of(msg)
    try:
        wire = msg if plan.to_wire is None else plan.to_wire(msg)
        return bytes(plan.store.serialize_cdr(wire, plan.type_name, little_endian=True))
    except _serde_errors() as exc:
        raise ParameterError(_unencodable(msg, exc)) from exc


def decode(type_name: str, data: bytes | bytearray | memoryview) -> Any:
    """Classic CDR (either byte order, header included) to a message: :func:`msgs.decode`.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    ParameterError
        If the data is not classic CDR or is truncated/malformed.
    """
    plan = _plan(type_name)
    try:
        obj = plan.store.deserialize_cdr(data, type_name)
    except _serde_errors() as exc:
        # rosbags takes the headers cdr takes; cdr's error says which header it was
        cdr.byte_order(data, f"{type_name} data")
        raise ParameterError(
            f"{type_name} data of {len(data)} bytes is malformed CDR ({exc})") from exc
    return plan.from_wire(obj)


# --- bulk encoding: many samples of one fixed layout at once (offline bags) ------------------

_U32_LE = struct.Struct("<I")
_STAMP_LE = struct.Struct("<iI")


def _pad(out: bytearray, align: int) -> None:
    out += b"\0" * (-(len(out) - 4) % align)


def _put_string(out: bytearray, s: str) -> None:
    b = s.encode("utf-8")
    _pad(out, 4)
    out += _U32_LE.pack(len(b) + 1)
    out += b
    out += b"\0"


def _put_doubles(out: bytearray, n: int) -> int:
    """Append a sequence of ``n`` zero doubles; returns the byte offset of its first element."""
    _pad(out, 4)
    out += _U32_LE.pack(n)
    if n:
        _pad(out, 8)
    at = len(out)
    out += bytes(8 * n)
    return at


def _joint_state_template(frame_id: str, names: tuple[str, ...]) -> tuple[bytes, list[int]]:
    """A JointState sample with zero stamp and doubles, and the offsets of position, velocity
    and effort (the fields :class:`JointStateLayout` fills in)."""
    out = bytearray(cdr.LE_HEADER)
    out += _STAMP_LE.pack(0, 0)
    _put_string(out, frame_id)
    _pad(out, 4)
    out += _U32_LE.pack(len(names))
    for name in names:
        _put_string(out, name)
    offsets = [_put_doubles(out, len(names)) for _ in range(3)]
    return bytes(out), offsets


class JointStateLayout:
    """The fixed XCDR1 layout of JointState samples with one set of joint names.

    Once the names and ``frame_id`` are known, every sample with one value per joint in
    ``position``, ``velocity`` and ``effort`` has the same size and the same bytes except the
    stamp and the doubles, so a whole run encodes as one numpy array: row ``k`` is byte for
    byte :func:`encode` of the ``k``-th message (tests/ros/test_codec_bulk.py checks it against
    both rosbags and cyclonedds).

    Parameters
    ----------
    names : sequence of str
        Joint names, in message order.
    frame_id : str
        ``header.frame_id`` of every sample.

    Raises
    ------
    ParameterError
        If a name or the frame id is not a string.

    Examples
    --------
    >>> import numpy as np
    >>> from drillstring_common.ros import msgs
    >>> layout = JointStateLayout(["table", "bit"])
    >>> rows = layout.encode(np.array([1_500_000_000]), np.zeros((1, 2)), np.ones((1, 2)),
    ...                      np.zeros((1, 2)))
    >>> rows.shape == (1, layout.size)
    True
    >>> m = msgs.JointState(header=msgs.Header(stamp=msgs.Time(sec=1, nanosec=500_000_000),
    ...                     frame_id=""), name=["table", "bit"], position=[0.0, 0.0],
    ...                     velocity=[1.0, 1.0], effort=[0.0, 0.0])
    >>> rows[0].tobytes() == encode(m)
    True
    """

    def __init__(self, names: Any, frame_id: str = "") -> None:
        import numpy as np

        self.names = tuple(names)
        for what in (*self.names, frame_id):
            if not isinstance(what, str):
                raise ParameterError(f"joint name or frame_id {what!r}: must be a string")
        self.frame_id = frame_id
        n = len(self.names)
        template, offsets = _joint_state_template(frame_id, self.names)
        #: Bytes per serialized sample, header included.
        self.size = len(template)
        self._template = np.frombuffer(template, dtype=np.uint8)
        arrays = ["position", "velocity", "effort"] if n else []  # no field for 0 doubles
        self._dtype = np.dtype({
            "names": ["sec", "nanosec", *arrays],
            "formats": ["<i4", "<u4", *[("<f8", (n,))] * len(arrays)],
            "offsets": [len(cdr.LE_HEADER), len(cdr.LE_HEADER) + 4, *offsets[: len(arrays)]],
            "itemsize": self.size,
        })

    def encode(self, stamp_ns: Any, position: Any, velocity: Any, effort: Any) -> Any:
        """Serialize ``len(stamp_ns)`` samples; returns a ``(n, size)`` uint8 array.

        Parameters
        ----------
        stamp_ns : (n,) int array, ns
            ``header.stamp`` of each sample (sim time).
        position, velocity, effort : (n, N) float arrays, rad, rad/s, N·m
            One value per joint (``N = len(names)``), cast to float64.

        Raises
        ------
        ParameterError
            If a shape does not match, or a stamp's seconds fall outside int32.
        """
        import numpy as np

        sec, nanosec = stamps_from_ns_array(stamp_ns)
        n, joints = len(sec), len(self.names)
        out = np.empty((n, self.size), dtype=np.uint8)
        out[:] = self._template
        view = out.reshape(-1).view(self._dtype)
        view["sec"] = sec
        view["nanosec"] = nanosec
        for field, values in (("position", position), ("velocity", velocity),
                              ("effort", effort)):
            a = np.asarray(values, dtype=np.float64)
            if a.shape != (n, joints):
                raise ParameterError(
                    f"JointState {field} of shape {a.shape}: must be ({n}, {joints}), one value "
                    "per joint and sample"
                )
            if joints:
                view[field] = a
        return out


def encode_float64_array(values: Any) -> Any:
    """``std_msgs/Float64`` of every value at once: a ``(n, 12)`` uint8 array.

    Row ``k`` is byte for byte :func:`encode` of ``Float64(data=values[k])``.

    Raises
    ------
    ParameterError
        If ``values`` is not one-dimensional.
    """
    import numpy as np

    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 1:
        raise ParameterError(f"Float64 values of shape {a.shape}: must be one-dimensional")
    out = np.empty((len(a), len(cdr.LE_HEADER) + 8), dtype=np.uint8)
    out[:, : len(cdr.LE_HEADER)] = np.frombuffer(cdr.LE_HEADER, dtype=np.uint8)
    out[:, len(cdr.LE_HEADER):] = a.astype("<f8").reshape(-1, 1).view(np.uint8)
    return out


def stamps_from_ns_array(t_ns: Any) -> tuple[Any, Any]:
    """``builtin_interfaces/Time`` fields ``(sec, nanosec)`` of integer ns, as int64 arrays.

    Element by element :func:`msgs.stamp_from_ns`: ``nanosec`` in [0, 1e9), also for t < 0.

    Raises
    ------
    ParameterError
        If ``t_ns`` is not a one-dimensional integer array, or a ``sec`` falls outside int32.
    """
    import numpy as np

    from drillstring_common.timebase import ns_to_stamp_array

    t = np.asarray(t_ns)
    if t.ndim != 1 or not np.issubdtype(t.dtype, np.integer):
        raise ParameterError(
            f"stamps of shape {t.shape} and dtype {t.dtype}: must be a 1-D integer array of ns"
        )
    sec, nanosec = ns_to_stamp_array(t)
    if len(sec) and not (sec.min() >= -(2**31) and sec.max() < 2**31):
        bad = int(t[(sec < -(2**31)) | (sec >= 2**31)][0])
        raise ParameterError(
            f"time {bad} ns: seconds outside builtin_interfaces/Time int32 range"
        )
    return sec, nanosec
