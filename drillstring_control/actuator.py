"""Actuator realism around any law: torque limit, slew-rate limit, first-order drive lag and
measurement delay (``Actuated``). All off by default, so the paper's numbers stay as they are.

Per control update at time ``t`` with period ``dt`` (sampled mode):

1. the law sees the measurement taken ``delay`` seconds ago (the newest stored measurement
   with stamp ``<= t − delay``; the oldest one until the delay has elapsed);
2. its command is clipped to ``±torque_limit`` (the drive's torque capacity);
3. the change from the previous drive torque is limited to ``slew_rate · dt``;
4. the drive follows with a first-order lag of time constant ``lag``, discretised exactly for
   a command held over ``dt``: ``y ← y + (1 − exp(−dt / lag)) (u − y)``.

The drive torque ``y`` is what the plant receives (held over the period). A delay, slew or
lag makes the wrapper stateful, so it runs in sampled mode.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np

from drillstring_common.checks import non_negative
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_control.base import (
    Controller,
    LawParameter,
    StatefulController,
    limit_from_param,
    saturate,
)

SLEW_RATE = LawParameter("actuator.slew_rate", 0.0,
                         "largest rate of change of the drive torque (N·m/s; 0 = none)")
LAG = LawParameter("actuator.lag", 0.0, "first-order drive time constant (s; 0 = none)")
DELAY = LawParameter("actuator.delay", 0.0, "measurement delay seen by the law (s; 0 = none)")
#: The drive's parameters, the same for every law.
PARAMETERS: tuple[LawParameter, ...] = (SLEW_RATE, LAG, DELAY)


def needs_drive(p: Mapping[str, Any]) -> bool:
    """Whether the actuator parameters ask for a drive model (any of them non-zero)."""
    return any(p.get(q.name, 0.0) != 0 for q in PARAMETERS)


class Actuated(StatefulController):
    """A law behind a realistic drive.

    Parameters
    ----------
    inner : Controller
    torque_limit : float or None, N·m     None = none
    slew_rate : float or None, N·m/s      None = none
    lag : float, s                        0 = none
    delay : float, s                      0 = none
    """

    def __init__(self, inner: Controller, *, torque_limit: float | None = None,
                 slew_rate: float | None = None, lag: float = 0.0, delay: float = 0.0) -> None:
        if not isinstance(inner, Controller):
            raise ParameterError(f"inner = {inner!r}: must be a Controller")
        self.inner = inner
        self.name = inner.name
        self.torque_limit = None if torque_limit is None else _pos("torque_limit", torque_limit)
        self.slew_rate = None if slew_rate is None else _pos("slew_rate", slew_rate)
        self.lag = non_negative("lag", lag)
        self.delay = non_negative("delay", delay)
        super().__init__()

    @classmethod
    def around(cls, inner: Controller, p: Mapping[str, Any]) -> Actuated:
        """``inner`` behind the drive the actuator parameters describe; the drive's torque
        capacity is the law's own ``torque_limit`` (the law keeps it for anti-windup)."""
        limit = limit_from_param(p["torque_limit"]) if "torque_limit" in p else None
        slew = non_negative(SLEW_RATE.name, p[SLEW_RATE.name])
        return cls(inner, torque_limit=limit, slew_rate=slew or None,
                   lag=non_negative(LAG.name, p[LAG.name]),
                   delay=non_negative(DELAY.name, p[DELAY.name]))

    def to_params(self) -> dict[str, Any]:
        """The inner law's parameters and the drive's."""
        return {**self.inner.to_params(),
                SLEW_RATE.name: 0.0 if self.slew_rate is None else float(self.slew_rate),
                LAG.name: float(self.lag), DELAY.name: float(self.delay)}

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> Actuated:
        raise TypeError("Actuated wraps a law: drillstring_control.registry.build makes it")

    @property
    def reference(self) -> float | None:
        return self.inner.reference

    @property
    def t_on(self) -> float:
        bps = self.inner.breakpoints()
        return bps[0] if bps else -math.inf

    def active(self, t: float) -> bool:
        return t >= self.t_on if self.force is None else self.force

    def breakpoints(self) -> tuple[float, ...]:
        return self.inner.breakpoints()

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self._key() == other._key()

    def _key(self) -> tuple:
        return (self.inner, self.torque_limit, self.slew_rate, self.lag, self.delay)

    def __repr__(self) -> str:
        return (f"Actuated({self.inner!r}, torque_limit={self.torque_limit}, "
                f"slew_rate={self.slew_rate}, lag={self.lag}, delay={self.delay})")

    def reset(self) -> None:
        self.inner.reset()
        self.y = None
        self.buf: deque[tuple[float, Measurement]] = deque()

    def _delayed(self, t: float, m: Measurement) -> Measurement:
        if self.delay == 0.0:
            return m
        self.buf.append((t, m))
        cut = t - self.delay + 1e-9  # stamps are multiples of dt: tolerate their rounding
        while len(self.buf) > 1 and self.buf[1][0] <= cut:
            self.buf.popleft()
        return self.buf[0][1]

    def command(self, t: float, m: Measurement) -> float:
        return self.y if self.y is not None else self.inner.command(t, m)

    def advance(self, t: float, dt: float, m: Measurement) -> float:
        force, inner, seen = self.force, self.inner, self._delayed(t, m)
        if force is None:
            u = inner.update(t, dt, seen)
        elif isinstance(inner, StatefulController):
            inner.force = force  # the law switches itself and keeps its state
            u = inner.update(t, dt, seen)
        else:  # a stateless law: the branch of its switch that the enable flag selects
            u = inner.on_interval(math.inf if force else -math.inf)(t, seen)
        u = saturate(u, self.torque_limit)
        y = self.y
        if y is None:  # first command: the drive starts there
            self.y = u
            return u
        if self.slew_rate is not None:
            step = self.slew_rate * dt
            u = np.clip(u - y, -step, step) + y if isinstance(u, np.ndarray) else (
                y + max(-step, min(step, u - y)))
        if self.lag > 0.0:
            u = y + (1.0 - math.exp(-dt / self.lag)) * (u - y)
        self.y = u
        return u


def _pos(name: str, v: object) -> float:
    x = non_negative(name, v)
    if x == 0.0:
        raise ParameterError(f"{name} = {v!r}: must be > 0 (or None for no limit)")
    return x
