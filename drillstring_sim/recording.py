"""Write an offline result as a rosbag2 MCAP bag holding what a live recording would hold.

Topics (under the namespace, ``/drillstring`` by default), all stamped in sim
time at exact multiples of the publish period:

* ``joint_states`` (sensor_msgs/JointState): rad, rad/s; effort = drive torque on
  the table, rock-bit torque on the bit, 0 on the pipe and collar (N·m);
* ``table_velocity``, ``bit_velocity`` (std_msgs/Float64, rad/s);
* ``table_torque`` (std_msgs/Float64, N·m): the command computed at that sample;
* ``wob`` (std_msgs/Float64, N).

The bag is written to a temporary name and renamed when complete (the bag
writer's atomic mode), so a failed run leaves no file.
"""

from __future__ import annotations

import os
from typing import IO

import numpy as np

from drillstring_sim.bag.writer import BagWriter
from drillstring_sim.result import SimResult
from drillstring_sim.ros import msgs
from drillstring_sim.timebase import s_to_ns
from drillstring_sim.topics import (
    BIT_VELOCITY,
    DEFAULT_NAMESPACE,
    JOINT_STATES,
    PLANT_OUTPUTS,
    TABLE_TORQUE,
    TABLE_VELOCITY,
    WOB,
)


def joint_state(t_ns: int, names, position, velocity, effort) -> msgs.JointState:
    """A JointState stamped ``t_ns`` (sim time, ns), frame_id empty."""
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


def write_result_bag(
    result: SimResult,
    target: str | os.PathLike[str] | IO[bytes],
    *,
    namespace: str = DEFAULT_NAMESPACE,
) -> int:
    """Write ``result`` as a bag; returns the number of messages written."""
    drive = result.table_torque if result.drive_torque is None else result.drive_torque
    n = len(result.disk_names)
    topics = {spec: spec.resolve(namespace) for spec in PLANT_OUTPUTS}
    t_ns = [s_to_ns(t) for t in np.asarray(result.t, dtype=float)]
    f64 = msgs.Float64
    with BagWriter(target) as bag:
        for spec, name in topics.items():
            bag.add_topic(name, spec.type_name, spec.qos)
        js, tv, bv = topics[JOINT_STATES], topics[TABLE_VELOCITY], topics[BIT_VELOCITY]
        tq, wb = topics[TABLE_TORQUE], topics[WOB]
        last_wob = None
        for k, tk in enumerate(t_ns):
            pos = result.position[k]
            vel = result.velocity[k]
            msg = joint_state(tk, result.disk_names, pos, vel,
                              efforts(drive[k], result.bit_torque[k], n))
            bag.write(js, msgs.encode(msg), tk, tk)
            bag.write(tv, msgs.encode(f64(data=float(vel[0]))), tk, tk)
            bag.write(bv, msgs.encode(f64(data=float(vel[-1]))), tk, tk)
            bag.write(tq, msgs.encode(f64(data=float(result.table_torque[k]))), tk, tk)
            w = float(result.wob[k])
            if w != last_wob:  # WOB is a latched setpoint: published when it changes
                bag.write(wb, msgs.encode(f64(data=w)), tk, tk)
                last_wob = w
        return bag.message_count
