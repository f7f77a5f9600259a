"""The transports' message codec: rosbags' generated (de)serialisers, the rig's message classes.

:func:`encode` / :func:`decode` (what the DDS and rclpy backends call for every sample) run the
classic CDR (XCDR1) functions ``rosbags`` generates from each type's definition, in the
project's one type store (:func:`drillstring_common.ros.typesupport.typestore`), for every
type. Node code keeps the :mod:`drillstring_common.ros.msgs` classes on both sides. rosbags'
serialiser reads fields by attribute, so a message goes in as it is, except that numeric
sequences must be numpy arrays of the field's dtype and a ``byte`` is signed in rosbags' store
(an octet 0..255 in ours): :func:`to_rosbags` converts those fields, checking values and bounds
as cyclonedds does. :func:`from_rosbags` turns rosbags' dataclasses (numpy arrays) into the
msgs classes (lists): a subscriber gets what :func:`msgs.decode` gives. Both are built once per
type from :func:`~drillstring_common.ros.typesupport.fields`; tests/ros/test_codec.py checks
them against cyclonedds (:func:`msgs.encode` / :func:`msgs.decode`, the reference) for every
type the rig uses.

Why no codec of our own (``benchmarks/bench_codec.py``, run back to back on main's tree and on
this one, 2 cores at load 2). With the hand-written JointState/Float64 codec this module held
(cyclonedds for the other types), a rig cycle's messages (plant and controller, 10 ms, building
them included) cost 31.6 µs, rosbags on its own objects 23.0 µs, cyclonedds 69.8 µs; with rosbags
and the conversions they cost 33.9 µs (rosbags 27.8, cyclonedds 71.4 in that run), 6.3 µs of it
converting. So about the same per cycle, and every type goes one generated way. What the
hand-written code did better is the measurement-to-command path (JointState and Float64, encode
and decode: 18.0 against 23.5 µs): timed in one process (min of 30) its JointState encoder took
4.2 µs against 8.2, its decoder 7.9 against 8.6; in turn the controller state (Float64MultiArray)
encodes in 4.3 µs against the cyclonedds fallback's 11.4. A few µs of a 10 ms period either way.

An offline bag knows all its samples up front: :class:`JointStateLayout` and
:func:`encode_float64_array` encode whole arrays of them at once with numpy, row ``k`` byte for
byte :func:`encode` of the ``k``-th message. That does earn its lines: the 50001 JointStates of
a 500 s run in 6.8 ms, 60x faster than a loop of rosbags' ``serialize_cdr`` (0.41 s) and 103x
than one of :func:`encode` (0.70 s).

Layout reminders (OMG XCDR1, the ROS 2 wire format): a 4-byte encapsulation header
(``00 01`` little endian, ``00 00`` big endian, two option bytes), then the body, every
primitive aligned to its size counted from the body's start; a string is a uint32 length
that counts the terminating NUL, the UTF-8 bytes, the NUL; a sequence is a uint32 count, then
the elements (doubles aligned to 8).
"""

from __future__ import annotations

import struct
from typing import Any

from drillstring_common.errors import ParameterError
from drillstring_common.ros import _rosbags_plans as plans
from drillstring_common.ros import cdr

# --- one message at a time: rosbags' serialisers, the msgs classes on our side --------------


def prepare(type_name: str) -> None:
    """Build the (de)serialisers of ``type_name`` now (~10 ms a type), so that the first
    sample on a 100 Hz loop is not the slow one; publishers and subscriptions call it.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    """
    plans.plan(type_name)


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
    plan = plans.plan_of(msg)
    if plan.to_wire is None:
        return msg
    try:
        return plan.to_wire(msg)
    except plans.serde_errors() as exc:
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
    return plans.plan(type_name).from_wire(obj)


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
    plan = plans.plan_of(msg)
    try:
        wire = msg if plan.to_wire is None else plan.to_wire(msg)
        return bytes(plan.store.serialize_cdr(wire, plan.type_name, little_endian=True))
    except plans.serde_errors() as exc:
        raise ParameterError(_unencodable(msg, exc)) from exc


def decode(type_name: str, data: bytes | bytearray | memoryview) -> Any:
    """Classic CDR (either byte order, header included) to a message: :func:`msgs.decode`.

    Up to 3 bytes after the message (alignment padding) are ignored; more is malformed
    (rosbags' rule).

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    ParameterError
        If the data is not classic CDR or is truncated/malformed.
    """
    plan = plans.plan(type_name)
    try:
        obj = plan.store.deserialize_cdr(data, type_name)
    except plans.serde_errors() as exc:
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
