"""Write an offline result as a rosbag2 MCAP bag holding what a live recording would hold.

Topics (under the namespace, ``/drillstring`` by default), all stamped in sim
time at exact multiples of the publish period:

* ``joint_states`` (sensor_msgs/JointState): rad, rad/s; effort = drive torque on
  the table, rock-bit torque on the bit, 0 on the pipe and collar (N·m);
* ``table_velocity``, ``bit_velocity`` (std_msgs/Float64, rad/s);
* ``table_torque`` (std_msgs/Float64, N·m): the command computed at that sample;
* ``wob`` (std_msgs/Float64, N).

The bag is written to a temporary name and renamed when complete (the bag
writer's atomic mode), so a failed run leaves no file. An offline run knows every
sample up front, so :func:`write_result_bag` encodes and writes them a block at a
time; :func:`write_result_bag_per_message` is the same bag written message by
message, the reference it is tested against.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import IO

import numpy as np

from drillstring_common.errors import ParameterError
from drillstring_common.ros import codec
from drillstring_common.ros.topics import (
    BIT_VELOCITY,
    DEFAULT_NAMESPACE,
    JOINT_STATES,
    PLANT_OUTPUTS,
    TABLE_TORQUE,
    TABLE_VELOCITY,
    WOB,
)
from drillstring_common.timebase import s_to_ns, s_to_ns_array
from drillstring_sim.bag.block_writer import BagBlockWriter
from drillstring_sim.bag.writer import BagWriter
from drillstring_sim.joint_states import joint_state
from drillstring_sim.result import SimResult

#: Samples encoded and framed per block: bounds the extra memory of a bag write (a few MB at
#: 4 joints), however long the run.
BLOCK_ROWS = 4096


def write_result_bag(
    result: SimResult,
    target: str | os.PathLike[str] | IO[bytes],
    *,
    namespace: str = DEFAULT_NAMESPACE,
    block_rows: int = BLOCK_ROWS,
    progress: Callable[[float], None] | None = None,
) -> int:
    """Write ``result`` as a bag; returns the number of messages written.

    The samples are encoded ``block_rows`` at a time (:mod:`drillstring_common.ros.codec`'s bulk
    encoders) and written as whole blocks (:class:`~drillstring_sim.bag.block_writer.BagBlockWriter`):
    message for message the bag :func:`write_result_bag_per_message` writes, chunked by size.
    ``progress(t)``, if given, is called after each block with the sim time written up to (s).
    """
    if isinstance(block_rows, bool) or not isinstance(block_rows, int) or block_rows < 1:
        raise ParameterError(f"block_rows {block_rows!r}: must be an integer >= 1")
    effort = result.joint_efforts()
    topics = {spec: spec.resolve(namespace) for spec in PLANT_OUTPUTS}
    layout = codec.JointStateLayout(result.disk_names)
    t = np.asarray(result.t, dtype=float)
    wob = np.asarray(result.wob, dtype=float)
    with BagBlockWriter(target) as bag:
        for spec, name in topics.items():
            bag.add_topic(name, spec.type_name, spec.qos)
        for a in range(0, len(t), block_rows):
            b = min(a + block_rows, len(t))
            t_ns = s_to_ns_array(t[a:b])
            vel = np.asarray(result.velocity[a:b], dtype=float)
            rows = {
                topics[JOINT_STATES]: layout.encode(
                    t_ns, result.position[a:b], vel, effort[a:b]),
                topics[TABLE_VELOCITY]: codec.encode_float64_array(vel[:, 0]),
                topics[BIT_VELOCITY]: codec.encode_float64_array(vel[:, -1]),
                topics[TABLE_TORQUE]: codec.encode_float64_array(result.table_torque[a:b]),
                topics[WOB]: codec.encode_float64_array(wob[a:b]),
            }
            bag.write_rows(t_ns, rows, present={topics[WOB]: _changed(wob, a, b)})
            if progress is not None:
                progress(float(t[b - 1]))
        return bag.message_count


def _changed(wob: np.ndarray, a: int, b: int) -> np.ndarray:
    """Samples ``a:b`` where WOB differs from the sample before (the first always counts).

    WOB is a latched setpoint: published when it changes (NaN != NaN: every NaN sample).
    """
    w = wob[max(a - 1, 0):b]
    changed = np.empty(b - a, dtype=bool)
    if a == 0:
        changed[:1] = True
        np.not_equal(w[1:], w[:-1], out=changed[1:])
    else:
        np.not_equal(w[1:], w[:-1], out=changed)
    return changed


def write_result_bag_per_message(
    result: SimResult,
    target: str | os.PathLike[str] | IO[bytes],
    *,
    namespace: str = DEFAULT_NAMESPACE,
    **writer_options,
) -> int:
    """:func:`write_result_bag` message by message: one message object, one cyclonedds
    :func:`msgs.encode` and one :meth:`BagWriter.write` each, as a live recording writes.

    The reference the block path is tested against (and timed against in
    ``benchmarks/bench_bag.py``); ``writer_options`` go to :class:`BagWriter`.
    """
    effort = result.joint_efforts()
    topics = {spec: spec.resolve(namespace) for spec in PLANT_OUTPUTS}
    from drillstring_common.ros import msgs

    t_ns = [s_to_ns(t) for t in np.asarray(result.t, dtype=float)]
    f64 = msgs.Float64
    with BagWriter(target, **writer_options) as bag:
        for spec, name in topics.items():
            bag.add_topic(name, spec.type_name, spec.qos)
        js, tv, bv = topics[JOINT_STATES], topics[TABLE_VELOCITY], topics[BIT_VELOCITY]
        tq, wb = topics[TABLE_TORQUE], topics[WOB]
        last_wob = None
        for k, tk in enumerate(t_ns):
            pos = result.position[k]
            vel = result.velocity[k]
            msg = joint_state(tk, result.disk_names, pos, vel, effort[k])
            bag.write(js, msgs.encode(msg), tk, tk)
            bag.write(tv, msgs.encode(f64(data=float(vel[0]))), tk, tk)
            bag.write(bv, msgs.encode(f64(data=float(vel[-1]))), tk, tk)
            bag.write(tq, msgs.encode(f64(data=float(result.table_torque[k]))), tk, tk)
            w = float(result.wob[k])
            if w != last_wob:  # WOB is a latched setpoint: published when it changes
                bag.write(wb, msgs.encode(f64(data=w)), tk, tk)
                last_wob = w
        return bag.message_count
