"""Time sources of the rig's nodes: wall (real time), sim (rate x real time), lockstep.

The plant owns the time of a rig run: its node time starts at 0 s and advances by the
nominal step. In ``wall`` and ``sim`` mode a :class:`PacedClock` maps node time to
``time.monotonic()`` deadlines (``rate`` node seconds per wall second); in ``lockstep``
the plant does not pace at all and time advances when every peer has answered.

Other nodes follow ``use_sim_time`` through their transport node's clock
(:mod:`drillstring_sim.ros.clock`).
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
