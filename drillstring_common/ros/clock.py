"""Time of the rig's nodes: the plant's paced node time, and every node's ROS clock.

The plant owns the time of a rig run: its node time starts at 0 s and advances by the
nominal step. In ``wall`` and ``sim`` mode a :class:`PacedClock` maps node time to
``time.monotonic()`` deadlines (``rate`` node seconds per wall second); in ``lockstep``
the plant does not pace at all and time advances when every peer has answered.

Every node's ROS time is its :class:`NodeClock`, as an rclpy node's clock (rclpy
``TimeSource``): with ``use_sim_time`` false the system clock; set true, the time of the last
``/clock`` message received on a best-effort depth-1 subscription, 0 before the first, and
it may jump back (a restarted publisher). Switching ``use_sim_time`` at run time switches
the source.
"""

from __future__ import annotations

import math
import time

from drillstring_common.errors import ParameterError
from drillstring_common.timebase import ns_to_s


class SimClock:
    """``use_sim_time``: the time of the last ``/clock`` message, 0 before the first.

    Time never runs backwards here unless :attr:`allow_backwards` is set (the default, as
    ROS: a restarted plant starts its time again).
    """

    def __init__(self, allow_backwards: bool = True) -> None:
        self._t_ns = 0
        self.received = 0
        self.allow_backwards = allow_backwards

    def on_clock(self, t_ns: int) -> None:
        """Feed one ``/clock`` sample (ns)."""
        if t_ns >= self._t_ns or self.allow_backwards:
            self._t_ns = int(t_ns)
        self.received += 1

    def now_ns(self) -> int:
        """Current time, ns (0 before the first ``/clock``)."""
        return self._t_ns


class NodeClock:
    """The clock of one node: :func:`time.time_ns` until :meth:`use_sim_time` switches it to
    a :class:`SimClock` fed through :meth:`on_clock`."""

    def __init__(self) -> None:
        self.sim: SimClock | None = None

    @property
    def ros_time_is_active(self) -> bool:
        return self.sim is not None

    def use_sim_time(self, on: bool) -> None:
        if on and self.sim is None:
            self.sim = SimClock()
        elif not on:
            self.sim = None

    def on_clock(self, t_ns: int) -> None:
        if self.sim is not None:
            self.sim.on_clock(t_ns)

    def now_ns(self) -> int:
        return time.time_ns() if self.sim is None else self.sim.now_ns()


TIME_MODES = ("wall", "sim", "lockstep")


def check_rate(rate: float) -> float:
    """A rate factor (node seconds per wall second) that is finite and > 0."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
        math.isfinite(rate) and rate > 0
    ):
        raise ParameterError(f"--rate {rate!r}: must be a finite number > 0")
    return float(rate)


class PacedClock:
    """Node time paced against the monotonic clock.

    Parameters
    ----------
    rate : float
        Node seconds per wall second (1 = real time).
    origin : float, optional
        ``time.monotonic()`` value at node time 0 (default: now).
    """

    def __init__(self, rate: float = 1.0, origin: float | None = None) -> None:
        self.rate = check_rate(rate)
        self.origin = time.monotonic() if origin is None else float(origin)

    def deadline(self, t_ns: int) -> float:
        """``time.monotonic()`` value (s) at which node time ``t_ns`` (ns) is reached."""
        return self.origin + ns_to_s(t_ns) / self.rate

    def now_ns(self) -> int:
        """Current node time, ns."""
        return int((time.monotonic() - self.origin) * self.rate * 1e9)
