"""Raw CDR in and out of Cyclone readers and writers, bypassing cyclonedds' (de)serialization.

``DataReader.take()`` deserializes the whole batch and fails as a whole on one malformed
sample (after the batch has already been taken), and wraps data-less samples in
``InvalidSample``. The C-layer calls it is built on (``cyclonedds._clayer.ddspy_take`` and
``ddspy_write``, cyclonedds 11.0.1) move each sample's serialized bytes, 4-byte encapsulation
header included; using those lets every sample be decoded, checked and counted on its own, and
lets recorded bytes be replayed unchanged. This module is the only place that touches them.
"""

from __future__ import annotations

from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import DDSException

from drillstring_common.errors import TransportError


def take_raw(reader_ref: int, mask: int, max_samples: int) -> list[tuple[bytes, bool, int, int]]:
    """Take up to ``max_samples`` samples matching ``mask``.

    Returns
    -------
    list of (bytes, bool, int, int)
        Serialized sample (with CDR header), whether it carries data (``valid_data``), the
        writer's source timestamp (ns since the Unix epoch) and the writer's instance handle
        (``publication_handle``).

    Raises
    ------
    TransportError
        If Cyclone reports an error (e.g. the reader was deleted).
    """
    ret = ddspy_take(reader_ref, mask, max_samples)
    if isinstance(ret, int):
        raise TransportError(f"DDS take failed: {DDSException(ret)}")
    return [(data, info.valid_data, info.source_timestamp, info.publication_handle)
            for data, info in ret]


def write_raw(writer_ref: int, data: bytes) -> None:
    """Write one serialized sample (CDR header included), padded to 4 bytes as Cyclone does.

    Raises
    ------
    TransportError
        If Cyclone rejects the sample (it checks the data against the type).
    """
    data = bytes(data)
    data += b"\0" * (-len(data) % 4)
    ret = ddspy_write(writer_ref, data)
    if ret < 0:
        raise TransportError(f"DDS write of {len(data)} raw bytes failed: {DDSException(ret)}")
