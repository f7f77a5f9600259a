"""A node's ROS time: the wall clock, or ``use_sim_time``'s ``/clock``.

As an rclpy node's clock (rclpy ``TimeSource``): with ``use_sim_time`` false the time is the
system clock; set true, it is the time of the last ``/clock`` message received on a
best-effort depth-1 subscription, 0 before the first, and it may jump back (a restarted
publisher). Switching ``use_sim_time`` at run time switches the source.
"""

from __future__ import annotations

import time

#: What ``/clock`` is: the topic, its type and the QoS rclpy's TimeSource subscribes with.
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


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
