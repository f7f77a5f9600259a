"""The one controller interface every law implements, and the registry of laws by name."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from drillstring_sim.errors import ParameterError, UnknownNameError


@dataclass(frozen=True)
class Measurement:
    """What a controller sees at one instant.

    Attributes
    ----------
    table_angle, bit_angle : float, rad
    table_speed, bit_speed : float, rad/s
    """

    table_angle: float
    bit_angle: float
    table_speed: float
    bit_speed: float

    @classmethod
    def from_state(cls, x) -> Measurement:
        """From a chain state vector ``(φ..., ω...)`` (table first, bit last)."""
        n = len(x) // 2
        return cls(x[0], x[n - 1], x[n], x[2 * n - 1])


class Controller(ABC):
    """A table-torque law ``u = law(t, measurement)``.

    ``command(t, m)`` is a pure function of its arguments for stateless laws, so
    the law can be evaluated inside the integration (continuous control).
    ``update(t, dt, m)`` is the sampled-control entry point: it may advance internal
    state by ``dt`` (s) and returns the command; ``dt == 0`` recomputes the
    command without advancing state, ``dt < 0`` is an error.
    """

    #: Registry name (``pd``, ``constant``, ...).
    name: str = ""
    #: True if ``command`` depends on no internal state (usable in continuous mode).
    stateless: bool = True

    @abstractmethod
    def command(self, t: float, m: Measurement) -> float:
        """Table torque in N·m at time ``t`` (s) for measurement ``m``."""

    def update(self, t: float, dt: float, m: Measurement) -> float:
        if not dt >= 0.0:
            raise ParameterError(f"dt = {dt!r} s: a controller update needs dt >= 0")
        return self.command(t, m)

    def reset(self) -> None:
        """Forget internal state (nothing for stateless laws)."""


def saturate(u: float, limit: float | None) -> float:
    """Clip ``u`` to ``[-limit, limit]`` N·m; ``None`` means no limit."""
    if limit is None:
        return u
    return max(-limit, min(limit, u))


def check_limit(limit: float | None) -> float | None:
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0:
        raise ParameterError(f"torque_limit = {limit!r}: must be a number > 0 (N·m) or null")
    if not math.isfinite(limit):
        return None
    return float(limit)


def _registry() -> dict[str, type[Controller]]:
    from drillstring_control.constant import ConstantTorque
    from drillstring_control.pd import PDController

    return {c.name: c for c in (PDController, ConstantTorque)}


CONTROLLERS: tuple[str, ...] = ("pd", "constant")


def get_controller_class(name: str) -> type[Controller]:
    """Controller class by registry name; an unknown name lists the valid ones."""
    reg = _registry()
    if name not in reg:
        raise UnknownNameError(f"controller {name!r} is unknown; valid: {', '.join(sorted(reg))}")
    return reg[name]
