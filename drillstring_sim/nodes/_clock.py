"""Time sources of the rig's nodes: wall (real time), sim (rate x real time), lockstep.

The plant owns the time of a rig run: its node time starts at 0 s and advances by the
nominal step. In ``wall`` and ``sim`` mode a :class:`PacedClock` maps node time to
``time.monotonic()`` deadlines (``rate`` node seconds per wall second); in ``lockstep``
the plant does not pace at all and time advances when every peer has answered.

Other nodes follow ``use_sim_time`` semantics with a :class:`SimClock`: their time is the
last ``/clock`` message received, 0 before the first.
"""

from __future__ import annotations

import math
import time

from drillstring_sim.errors import ParameterError
from drillstring_sim.timebase import ns_to_s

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


class SimClock:
    """``use_sim_time``: the time of the last ``/clock`` message, 0 before the first.

    Time never runs backwards here: an older ``/clock`` sample (a restarted plant) is
    taken as a jump only if :attr:`allow_backwards` is set.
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
        """Current node time, ns (0 before the first ``/clock``)."""
        return self._t_ns
