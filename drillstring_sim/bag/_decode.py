"""The one place the bag package turns CDR bytes into message objects.

Kept to one function so it can be switched to the project's own decoder
(``drillstring_common.ros.msgs.decode``) later. It uses ``rosbags``' Jazzy type store, an encoder
independent of both the writer and the DDS transport (the project's one store,
:func:`drillstring_common.ros.typesupport.typestore`). Decoded messages are ``rosbags``
dataclasses: nested messages as attributes, numeric sequences as numpy arrays.
"""

from __future__ import annotations

from drillstring_common.errors import BagError, UnknownNameError
from drillstring_common.ros.typesupport import typestore
from drillstring_common.timebase import stamp_to_ns


def decode(type_name: str, data: bytes) -> object:
    """Deserialize classic-CDR ``data`` (with its 4-byte header) as ``type_name``.

    Raises
    ------
    UnknownNameError
        If ``type_name`` is not a Jazzy message type.
    BagError
        If the bytes do not decode as that type.
    """
    store = typestore()
    if type_name not in store.types:
        raise UnknownNameError(f"message type {type_name!r} is not a known Jazzy message type")
    try:
        return store.deserialize_cdr(data, type_name)
    except Exception as exc:  # noqa: BLE001 - rosbags raises SerdeError and struct/Value errors
        raise BagError(f"cannot decode {len(data)} bytes as {type_name}: {exc}") from None


def stamp_ns(stamp: object) -> int:
    """``builtin_interfaces/Time`` -> integer nanoseconds."""
    return stamp_to_ns(int(stamp.sec), int(stamp.nanosec))  # type: ignore[attr-defined]
