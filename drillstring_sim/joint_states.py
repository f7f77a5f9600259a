"""The plant's JointState, one home for both writers of it: the live plant node and the offline bag.

Joint order is the chain's, table first (``rotary_table``, ``pipe``, ``collar``, ``bit`` for the
paper's four disks); position in rad, velocity in rad/s, effort in N·m: the drive torque on the
table, the rock-bit torque on the bit, 0 on the disks between.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from drillstring_common.ros import msgs


def joint_state(t_ns: int, names, position, velocity, effort) -> msgs.JointState:
    """A JointState stamped ``t_ns`` (sim time, ns), frame_id empty."""
    from drillstring_common.ros import msgs  # cyclonedds: not needed by write_result_bag

    return msgs.JointState(
        header=msgs.Header(stamp=msgs.stamp_from_ns(t_ns), frame_id=""),
        name=list(names),
        position=[float(v) for v in position],
        velocity=[float(v) for v in velocity],
        effort=[float(v) for v in effort],
    )


def efforts(drive_torque: float, bit_torque: float, n: int) -> list[float]:
    """JointState effort: drive torque on the table, rock-bit torque on the bit, 0 between."""
    e = [0.0] * n
    e[0] = float(drive_torque)
    e[-1] = float(bit_torque)
    return e


def efforts_array(drive_torque, bit_torque, n: int) -> np.ndarray:
    """:func:`efforts` of every sample at once: a ``(len(drive_torque), n)`` float array."""
    e = np.zeros((len(drive_torque), n))
    e[:, 0] = drive_torque
    e[:, -1] = bit_torque  # n == 1: the bit's torque, as in efforts()
    return e
