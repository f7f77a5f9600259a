"""A node's status as a ``/diagnostics`` message: the one conversion every rig node uses.

A node core reports its status as :class:`~drillstring_sim.nodes._plant_node_core.Diagnostics`
(data, no messages); its adapter publishes it with :func:`diagnostic_array`.
"""

from __future__ import annotations

from typing import Any

from drillstring_sim.nodes._plant_node_core import Diagnostics


def diagnostic_array(diag: Diagnostics, t_ns: int) -> Any:
    """A ``diagnostic_msgs/DiagnosticArray`` holding the one status ``diag``.

    Parameters
    ----------
    diag : Diagnostics
    t_ns : int, ns
        Header stamp (the node's time).
    """
    from drillstring_common.ros import msgs

    status = msgs.DiagnosticStatus(
        level=diag.level, name=diag.name, message=diag.message, hardware_id=diag.hardware_id,
        values=[msgs.KeyValue(key=k, value=v) for k, v in diag.values],
    )
    return msgs.DiagnosticArray(header=msgs.Header(stamp=msgs.stamp_from_ns(t_ns), frame_id=""),
                                status=[status])
