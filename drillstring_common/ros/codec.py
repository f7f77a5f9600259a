"""The DDS backend's message codec: hand-written XCDR1 for the hot messages, cyclonedds for the rest.

At 100 Hz the rig encodes and decodes ``sensor_msgs/JointState`` and ``std_msgs/Float64`` on
the measurement-to-command path; cyclonedds' generic Python serializer spends ~50 µs on a
JointState (a ``struct.pack_into`` per field, an alignment call per member). The two codecs
here do the same classic CDR (XCDR1) with one ``struct`` call per block: same bytes, same
objects (tests/ros/test_codec.py checks both against :func:`drillstring_common.ros.msgs.encode`
/ :func:`~drillstring_common.ros.msgs.decode`, the reference). Every other type goes to those.

An offline bag knows all its samples up front: :class:`JointStateLayout` and
:func:`encode_float64_array` encode whole arrays of them at once with numpy, row ``k`` byte for
byte the one-message encoding (the layout is computed by the same field writers).

Layout reminders (OMG XCDR1, the ROS 2 wire format): a 4-byte encapsulation header
(``00 01`` little endian, ``00 00`` big endian, two option bytes), then the body, every
primitive aligned to its size counted from the body's start; a string is a uint32 length
that counts the terminating NUL, the UTF-8 bytes, the NUL; a sequence is a uint32 count, then
the elements (doubles aligned to 8).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from functools import cache
from typing import TYPE_CHECKING, Any

from drillstring_common.errors import ParameterError
from drillstring_common.ros import cdr

if TYPE_CHECKING:
    from drillstring_common.ros import msgs

_U32 = {"<": struct.Struct("<I"), ">": struct.Struct(">I")}
_STAMP = {"<": struct.Struct("<iI"), ">": struct.Struct(">iI")}
_F64 = {"<": struct.Struct("<d"), ">": struct.Struct(">d")}
_U32_LE, _STAMP_LE, _F64_LE = _U32["<"], _STAMP["<"], _F64["<"]


@cache
def _msgs():
    """:mod:`drillstring_common.ros.msgs`, imported on first use: it pulls in cyclonedds (~90 ms),
    which the bulk encoders (an offline bag) never need."""
    from drillstring_common.ros import msgs

    return msgs


# --- encoding (always little endian, as every ROS 2 writer on x86/ARM) ------------------------


def _pad(out: bytearray, align: int) -> None:
    out += b"\0" * (-(len(out) - 4) % align)


def _put_string(out: bytearray, s: str) -> None:
    b = s.encode("utf-8")
    _pad(out, 4)
    out += _U32_LE.pack(len(b) + 1)
    out += b
    out += b"\0"


def _put_doubles(out: bytearray, values: Any) -> int:
    """Append a float64 sequence; returns the byte offset of its first element."""
    n = len(values)
    _pad(out, 4)
    out += _U32_LE.pack(n)
    if n:
        _pad(out, 8)
    at = len(out)
    if n:
        out += struct.pack(f"<{n}d", *values)
    return at


def _encode_float64(msg: msgs.Float64) -> bytes:
    return cdr.LE_HEADER + _F64_LE.pack(msg.data)


def _put_joint_state(
    out: bytearray, sec: int, nanosec: int, frame_id: str, names: Any,
    position: Any, velocity: Any, effort: Any,
) -> tuple[int, int, int]:
    """Append a JointState body; returns the offsets of position, velocity and effort."""
    out += _STAMP_LE.pack(sec, nanosec)
    _put_string(out, frame_id)
    _pad(out, 4)
    out += _U32_LE.pack(len(names))
    for name in names:
        _put_string(out, name)
    return (_put_doubles(out, position), _put_doubles(out, velocity), _put_doubles(out, effort))


def _encode_joint_state(msg: msgs.JointState) -> bytes:
    header = msg.header
    out = bytearray(cdr.LE_HEADER)
    _put_joint_state(out, header.stamp.sec, header.stamp.nanosec, header.frame_id, msg.name,
                     msg.position, msg.velocity, msg.effort)
    return bytes(out)


@cache
def _encoders() -> dict[type, Callable[[Any], bytes]]:
    m = _msgs()
    return {m.Float64: _encode_float64, m.JointState: _encode_joint_state}


def has_fast_encoder(cls: type) -> bool:
    """Whether :func:`encode` has a hand-written encoder for message class ``cls``."""
    return cls in _encoders()


def encode(msg: Any) -> bytes:
    """Classic CDR, little endian, header included: byte for byte :func:`msgs.encode`.

    Raises
    ------
    UnknownNameError
        If ``msg`` is not a :mod:`~drillstring_common.ros.msgs` message.
    ParameterError
        If a field does not fit its ROS type.
    """
    fast = _encoders().get(type(msg))
    if fast is None:
        return _msgs().encode(msg)
    try:
        return fast(msg)
    except (struct.error, TypeError, AttributeError, UnicodeEncodeError) as exc:
        raise ParameterError(
            f"cannot encode {type(msg).__name__} {msg!r}: a field does not fit its ROS type ({exc})"
        ) from exc


# --- bulk encoding: many samples of one fixed layout at once (offline bags) ------------------


class JointStateLayout:
    """The fixed XCDR1 layout of JointState samples with one set of joint names.

    Once the names and ``frame_id`` are known, every sample with one value per joint in
    ``position``, ``velocity`` and ``effort`` has the same size and the same bytes except the
    stamp and the doubles, so a whole run encodes as one numpy array: row ``k`` is byte for
    byte :func:`encode` of the ``k``-th message (the layout is built by the same writer).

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
        out = bytearray(cdr.LE_HEADER)
        offsets = _put_joint_state(out, 0, 0, frame_id, self.names, [0.0] * n, [0.0] * n,
                                   [0.0] * n)
        #: Bytes per serialized sample, header included.
        self.size = len(out)
        self._template = np.frombuffer(bytes(out), dtype=np.uint8)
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


# --- decoding (either byte order) -------------------------------------------------------------


class _Reader:
    """A cursor over one serialized sample's body."""

    __slots__ = ("data", "e", "pos")

    def __init__(self, data: bytes, e: str) -> None:
        self.data, self.pos, self.e = data, 4, e

    def align(self, n: int) -> None:
        self.pos += -(self.pos - 4) % n

    def need(self, n: int, what: str) -> None:
        if self.pos + n > len(self.data):
            raise ParameterError(
                f"{what} at byte {self.pos} needs {n} bytes, {len(self.data) - self.pos} left"
            )

    def u32(self, what: str) -> int:
        self.align(4)
        self.need(4, what)
        (v,) = _U32[self.e].unpack_from(self.data, self.pos)
        self.pos += 4
        return v

    def string(self, what: str) -> str:
        n = self.u32(f"{what} length")
        if n == 0:
            raise ParameterError(f"{what} at byte {self.pos}: length 0 (no terminating NUL)")
        self.need(n, what)
        end = self.pos + n - 1
        if self.data[end] != 0:
            raise ParameterError(f"{what} at byte {self.pos}: not NUL-terminated")
        s = self.data[self.pos:end].decode("utf-8")
        self.pos += n
        return s

    def doubles(self, what: str) -> list[float]:
        n = self.u32(f"{what} count")
        if not n:
            return []
        self.align(8)
        self.need(8 * n, what)
        values = list(struct.unpack_from(f"{self.e}{n}d", self.data, self.pos))
        self.pos += 8 * n
        return values


def _decode_float64(r: _Reader) -> msgs.Float64:
    r.need(8, "Float64.data")
    return _msgs().Float64(data=_F64[r.e].unpack_from(r.data, r.pos)[0])


def _decode_joint_state(r: _Reader) -> msgs.JointState:
    r.need(8, "JointState.header.stamp")
    sec, nanosec = _STAMP[r.e].unpack_from(r.data, r.pos)
    r.pos += 8
    frame_id = r.string("JointState.header.frame_id")
    count = r.u32("JointState.name count")
    # every string takes at least 5 bytes: a huge count in a short sample is malformed
    r.need(5 * count, "JointState.name")
    names = [r.string(f"JointState.name[{i}]") for i in range(count)]
    m = _msgs()
    return m.JointState(
        header=m.Header(stamp=m.Time(sec=sec, nanosec=nanosec), frame_id=frame_id),
        name=names,
        position=r.doubles("JointState.position"),
        velocity=r.doubles("JointState.velocity"),
        effort=r.doubles("JointState.effort"),
    )


_DECODERS: dict[str, Callable[[_Reader], Any]] = {
    "std_msgs/msg/Float64": _decode_float64,
    "sensor_msgs/msg/JointState": _decode_joint_state,
}


def decode(type_name: str, data: bytes | bytearray | memoryview) -> Any:
    """Classic CDR (either byte order, header included) to a message: :func:`msgs.decode`.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not one of the rig's types.
    ParameterError
        If the data is not classic CDR or is truncated/malformed.
    """
    fast = _DECODERS.get(type_name)
    if fast is None:
        return _msgs().decode(type_name, data)
    raw = bytes(data)
    order = cdr.byte_order(raw, f"{type_name} data")
    try:
        return fast(_Reader(raw, order))
    except ParameterError as exc:
        raise ParameterError(f"{type_name} data of {len(raw)} bytes is malformed CDR: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"{type_name} data of {len(raw)} bytes is malformed CDR: a string is not UTF-8 ({exc})"
        ) from None
