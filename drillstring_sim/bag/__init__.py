"""Recording: rosbag2-compatible MCAP files written, read, recovered, repaired and exported.

Times are supplied by the caller (sim time); payloads are classic CDR bytes. See
``shared/design/ros2_interop.md`` ("rosbag2-compatible MCAP") for the file layout.

Names are imported lazily, so ``drillstring-bag`` and the recorder do not pull in numpy or the
physics package unless :func:`result_from_bag` is used.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

_EXPORTS = {
    "BagBlockWriter": "block_writer",
    "BagWriter": "writer",
    "BagInfo": "reader",
    "BagMessage": "reader",
    "RepairReport": "reader",
    "TopicInfo": "reader",
    "open_bag": "reader",
    "read_bag": "reader",
    "repair": "reader",
    "OfferedQos": "qos_yaml",
    "dump_offered_qos": "qos_yaml",
    "parse_offered_qos": "qos_yaml",
    "export_csv": "export",
    "result_from_bag": "to_result",
}

__all__ = [
    "BagBlockWriter",
    "BagInfo",
    "BagMessage",
    "BagWriter",
    "OfferedQos",
    "RepairReport",
    "TopicInfo",
    "dump_offered_qos",
    "export_csv",
    "open_bag",
    "parse_offered_qos",
    "read_bag",
    "repair",
    "result_from_bag",
]

if TYPE_CHECKING:
    from drillstring_sim.bag.block_writer import BagBlockWriter
    from drillstring_sim.bag.export import export_csv
    from drillstring_sim.bag.qos_yaml import OfferedQos, dump_offered_qos, parse_offered_qos
    from drillstring_sim.bag.reader import (
        BagInfo,
        BagMessage,
        RepairReport,
        TopicInfo,
        open_bag,
        read_bag,
        repair,
    )
    from drillstring_sim.bag.to_result import result_from_bag
    from drillstring_sim.bag.writer import BagWriter


def __getattr__(name: str) -> object:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    return getattr(import_module(f"{__name__}.{module}"), name)
