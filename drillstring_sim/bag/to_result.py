"""Turn a recorded rig bag into a :class:`~drillstring_sim.result.SimResult`.

So metrics and figures apply to a live recording exactly as to an offline run. Reads
``<namespace>/joint_states`` (``sensor_msgs/JointState``: position rad, velocity rad/s,
effort N·m with ``effort[0]`` the table drive torque and ``effort[-1]`` the rock-bit torque)
and the WOB: ``<namespace>/wob`` (``std_msgs/Float64``, N) where the bag has it, else the
``wob`` the plant reports on ``/diagnostics`` (a ``ros2 bag record`` of a live rig in which
nobody stepped WOB), else the paper's 30 kN (:data:`DEFAULT_WOB`), said in ``meta``.
"""

from __future__ import annotations

import os
import re

import numpy as np

from drillstring_common.errors import BagError, ParameterError
from drillstring_common.timebase import ns_to_s_array
from drillstring_sim.bag._decode import decode, stamp_ns
from drillstring_sim.bag.reader import open_bag, read_bag
from drillstring_sim.result import SLIP_NEG, SLIP_POS, STICK, SimResult

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT64 = "std_msgs/msg/Float64"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
#: WOB of a bag with neither WOB messages nor plant diagnostics: the paper's (Table 1), N.
DEFAULT_WOB = 30e3
_NS_RE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)*$")


def result_from_bag(
    path: str | os.PathLike[str], *, namespace: str = "/drillstring"
) -> SimResult:
    """Read a rig recording back as a :class:`SimResult`.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.mcap`` file or a ``ros2 bag record`` directory (a truncated recording is
        recovered, with a warning).
    namespace : str
        Namespace of the rig's topics, e.g. ``/drillstring`` or ``/rig1``; ``/`` for none.

    Returns
    -------
    SimResult
        ``t`` (s) is the joint_states header stamp; ``wob`` (N) is the last WOB value
        (message, else plant report, else the default: ``meta["wob_source"]``) received at or
        before each joint_states message, both by log (receive) time, the one clock the
        recorder stamps every topic with; samples before the first value take the first. ``mode`` is derived from the bit speed: exactly 0 ->
        STICK, else its sign. ``vd`` is None. ``drive_torque`` is ``effort[0]``, the
        torque the drive applies; ``table_torque`` is the last ``table_torque`` command
        received at or before each sample (``effort[0]`` where there is none yet).

    Raises
    ------
    BagError
        If the bag cannot be read, has no joint_states, a topic has the wrong type, or the
        joint_states messages are inconsistent (names or array lengths).
    ParameterError
        If ``namespace`` is not a ROS namespace.
    """
    ns = _namespace(namespace)
    js_topic, wob_topic = f"{ns}/joint_states", f"{ns}/wob"
    stamps: list[int] = []
    js_log: list[int] = []
    pos: list[np.ndarray] = []
    vel: list[np.ndarray] = []
    eff: list[np.ndarray] = []
    names: tuple[str, ...] | None = None
    wob_log: list[int] = []
    wob_val: list[float] = []
    tq_topic = f"{ns}/table_torque"
    tq_log: list[int] = []
    tq_val: list[float] = []
    diag_log: list[int] = []
    diag_val: list[float] = []
    for m in read_bag(path, topics=(js_topic, wob_topic, tq_topic, "/diagnostics")):
        if m.topic == js_topic:
            _check_type(path, m.topic, m.type_name, JOINT_STATE)
            msg = decode(m.type_name, m.data)
            these = tuple(msg.name)  # type: ignore[attr-defined]
            if names is None:
                names = these
                if len(names) < 2:
                    raise BagError(f"{path}: {js_topic} has {len(names)} joint(s); need >= 2")
            elif these != names:
                raise BagError(
                    f"{path}: {js_topic} at log time {m.log_time_ns} ns has joints {these}, "
                    f"the first message had {names}"
                )
            arrays = [np.asarray(getattr(msg, k), dtype=float)
                      for k in ("position", "velocity", "effort")]
            if any(a.shape != (len(names),) for a in arrays):
                raise BagError(
                    f"{path}: {js_topic} at log time {m.log_time_ns} ns: position, velocity and "
                    f"effort must each have {len(names)} entries, got "
                    f"{[a.size for a in arrays]}"
                )
            stamps.append(stamp_ns(msg.header.stamp))  # type: ignore[attr-defined]
            js_log.append(m.log_time_ns)
            pos.append(arrays[0])
            vel.append(arrays[1])
            eff.append(arrays[2])
        elif m.topic == tq_topic:
            _check_type(path, m.topic, m.type_name, FLOAT64)
            tq_log.append(m.log_time_ns)
            tq_val.append(float(decode(m.type_name, m.data).data))  # type: ignore[attr-defined]
        elif m.topic == "/diagnostics":
            if m.type_name == DIAGNOSTICS:
                w = _plant_wob(decode(m.type_name, m.data))
                if w is not None:
                    diag_log.append(m.log_time_ns)
                    diag_val.append(w)
        else:
            _check_type(path, m.topic, m.type_name, FLOAT64)
            wob_log.append(m.log_time_ns)
            wob_val.append(float(decode(m.type_name, m.data).data))  # type: ignore[attr-defined]
    if names is None:
        raise BagError(f"{path}: no messages on {js_topic}{_known_topics(path)}")
    if wob_val:
        wob_source = f"{wob_topic} ({len(wob_val)} messages)"
    elif diag_val:
        wob_log, wob_val = diag_log, diag_val
        wob_source = f"the plant's /diagnostics ({len(diag_val)} reports; no {wob_topic} message)"
    else:
        wob_log, wob_val = [0], [DEFAULT_WOB]
        wob_source = (f"default {DEFAULT_WOB:g} N, the paper's (no {wob_topic} message and no "
                      "plant /diagnostics in the bag)")

    velocity = np.vstack(vel)
    effort = np.vstack(eff)
    js_times = np.asarray(js_log, dtype=np.int64)
    wob, _ = _hold(wob_log, wob_val, js_times)
    # The command computed from sample k is received at sample k's (sim) time: hold the last
    # command at or before each sample; samples before any command show the drive torque.
    table_torque = effort[:, 0].copy()
    if tq_val:
        held, seen = _hold(tq_log, tq_val, js_times)
        table_torque[seen] = held[seen]
    bit_speed = velocity[:, -1]
    mode = np.full(len(bit_speed), SLIP_POS, dtype=np.int8)
    mode[bit_speed < 0] = SLIP_NEG
    mode[bit_speed == 0] = STICK  # exactly zero (-0.0 included): the integrator's stick value
    return SimResult(
        t=ns_to_s_array(np.asarray(stamps, dtype=np.int64)),
        position=np.vstack(pos),
        velocity=velocity,
        table_torque=table_torque,
        bit_torque=effort[:, -1].copy(),
        wob=wob,
        mode=mode,
        disk_names=names,
        vd=None,
        drive_torque=effort[:, 0].copy(),
        meta={
            "source": str(path),
            "namespace": ns or "/",
            "joint_states_topic": js_topic,
            "wob_topic": wob_topic,
            "wob_messages": len(wob_val),
            "wob_source": wob_source,
            "table_torque_messages": len(tq_val),
        },
    )


def _plant_wob(diag: object) -> float | None:
    """The ``wob`` value of the plant's status in a DiagnosticArray, N (None if absent)."""
    for status in getattr(diag, "status", []):
        if status.name.endswith(": plant"):
            for kv in status.values:
                if kv.key == "wob":
                    try:
                        return float(kv.value)
                    except ValueError:
                        return None
    return None


def _hold(
    log: list[int], values: list[float], at: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order hold of (log time, value) samples onto times ``at``.

    Returns the held values (the first value before any sample) and a mask of the times
    that had a sample at or before them.
    """
    order = np.argsort(np.asarray(log), kind="stable")
    times = np.asarray(log, dtype=np.int64)[order]
    vals = np.asarray(values, dtype=float)[order]
    idx = np.searchsorted(times, at, side="right") - 1
    return vals[np.maximum(idx, 0)], idx >= 0


def _namespace(namespace: str) -> str:
    if not isinstance(namespace, str) or not namespace.startswith("/"):
        raise ParameterError(f"namespace {namespace!r}: must be absolute, e.g. '/drillstring'")
    ns = namespace.rstrip("/")
    if not _NS_RE.match(ns) or "__" in ns:
        raise ParameterError(f"namespace {namespace!r}: not a valid ROS namespace")
    return ns


def _check_type(path: object, topic: str, got: str, want: str) -> None:
    if got != want:
        raise BagError(f"{path}: {topic} has type {got!r}, expected {want}")


def _known_topics(path: str | os.PathLike[str]) -> str:
    names = [t.name for t in open_bag(path).topics]
    return f" (topics in the bag: {', '.join(names) or 'none'})"
