"""Classic CDR (XCDR1) framing: the one home of the encapsulation-header rule.

Every serialized ROS 2 message starts with a 4-byte encapsulation header: ``00 01``
(little endian) or ``00 00`` (big endian), then two option bytes. Jazzy's RMWs speak only
classic CDR, so anything else (XCDR2 ``00 06``..., a truncated sample) is refused here, by
the transports, the codec, the bag writers and the recorder alike.
"""

from __future__ import annotations

from typing import Any

from drillstring_common.errors import ParameterError

#: The header every writer of the rig puts first: little endian, no options.
LE_HEADER = b"\x00\x01\x00\x00"
#: The two classic CDR encapsulation ids and the ``struct`` byte order each stands for.
BYTE_ORDER = {b"\x00\x00": ">", b"\x00\x01": "<"}
_RULE = "a classic CDR (XCDR1) header, 00 01 (little endian) or 00 00 (big endian)"


def byte_order(data: bytes | bytearray | memoryview, what: str) -> str:
    """``"<"`` or ``">"`` for classic CDR ``data``; else ParameterError naming ``what``."""
    if len(data) < 4:
        raise ParameterError(f"{what}: {len(data)} bytes, needs at least the 4-byte CDR header")
    order = BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        raise ParameterError(f"{what}: must start with {_RULE}, got {bytes(data[:4]).hex(' ')}")
    return order


def check_rows(payloads: Any, what: str, mask: Any = None) -> None:
    """:func:`byte_order` for every row of a ``(n, L)`` uint8 array (those where ``mask`` is
    true, if given), naming the first bad row."""
    import numpy as np

    a = np.asarray(payloads)
    bad = np.ones(a.shape[0], dtype=bool)
    for h in BYTE_ORDER:
        bad &= (a[:, 0] != h[0]) | (a[:, 1] != h[1])
    if mask is not None:
        bad &= mask
    if bad.any():
        k = int(np.argmax(bad))
        raise ParameterError(f"{what}: must start with {_RULE}, got "
                             f"{a[k, :4].tobytes().hex(' ')} in row {k}")
