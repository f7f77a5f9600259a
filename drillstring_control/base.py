"""The one controller interface every law implements, and the registry of laws by name."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_common.measurement import Measurement
from drillstring_common.torque import AffineTorque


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

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which the law switches discontinuously (e.g. ``t_on``)."""
        return ()

    def on_interval(self, t_start: float) -> Callable[[float, Measurement], float]:
        """The law as it applies on an interval that starts at ``t_start`` (s).

        Continuous control integrates between breakpoints; a Runge-Kutta stage at
        the end of an interval must still see the interval's branch of a switched
        law, not the one after the switch. Laws without breakpoints return
        :meth:`command`.
        """
        return self.command

    def affine_law(self, t_start: float, n_disks: int) -> AffineTorque | None:
        """The law on the interval starting at ``t_start`` (s) as ``u = gain · x + offset``.

        ``x`` is the chain state ``(φ_0..φ_{N-1}, ω_0..ω_{N-1})`` of an ``n_disks`` chain
        (table first, bit last). Returns None when the law is not affine there (e.g. a
        saturating law), in which case integrators call :meth:`on_interval` instead. The
        default is None; laws that are affine say so, which lets the exponential
        integrator fold the feedback into the chain's linear dynamics.
        """
        return None

    def update(self, t: float, dt: float, m: Measurement) -> float:
        if not dt >= 0.0:
            raise ParameterError(f"dt = {dt!r} s: a controller update needs dt >= 0")
        return self.command(t, m)

    def reset(self) -> None:
        """Forget internal state (nothing for stateless laws)."""


def saturate(u: float, limit: float | None) -> float:
    """Clip ``u`` to ``[-limit, limit]`` N·m; ``None`` means no limit (arrays elementwise)."""
    if limit is None:
        return u
    if isinstance(u, np.ndarray):
        return np.clip(u, -limit, limit)
    return max(-limit, min(limit, u))


def where(cond, a, b):
    """``a if cond else b``, elementwise when ``cond`` is an array (batched lanes)."""
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b


class StatefulController(Controller):
    """Base of the laws with internal state (integrators, filters): sampled mode only.

    State advances in :meth:`update` only; :meth:`command` evaluates the law with the state
    as it is. ``force`` (None, True, False) overrides the ``t_on`` switch (the controller
    node's ``controller/enable``): True runs the law, False holds ``u0``.
    """

    stateless = False

    def __init__(self) -> None:
        self.force: bool | None = None
        self.reset()

    def active(self, t: float) -> bool:
        if self.force is not None:
            return self.force
        return t >= self.t_on

    def breakpoints(self) -> tuple[float, ...]:
        return (self.t_on,) if math.isfinite(self.t_on) else ()

    def update(self, t: float, dt: float, m: Measurement) -> float:
        if not dt >= 0.0:
            raise ParameterError(f"dt = {dt!r} s: a controller update needs dt >= 0")
        return self.advance(t, dt, m)

    @abstractmethod
    def advance(self, t: float, dt: float, m: Measurement) -> float:
        """Advance the state by ``dt`` (s; >= 0, checked) and return the command, N·m."""


def check_switch_time(name: str, value: object) -> float:
    """A switch-on time in s: any number but NaN (``inf`` = never); bools are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ParameterError(f"{name} = {value!r}: must be a number of seconds (inf = never)")
    return float(value)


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
    from drillstring_control.pid import PIDController
    from drillstring_control.softspeed import SoftSpeedController
    from drillstring_control.ztorque import ZTorqueController

    return {c.name: c for c in (PDController, ConstantTorque, PIDController,
                                SoftSpeedController, ZTorqueController)}


CONTROLLERS: tuple[str, ...] = ("pd", "constant", "pid", "softspeed", "ztorque")


def get_controller_class(name: str) -> type[Controller]:
    """Controller class by registry name; an unknown name lists the valid ones."""
    reg = _registry()
    if name not in reg:
        raise UnknownNameError(f"controller {name!r} is unknown; valid: {', '.join(sorted(reg))}")
    return reg[name]
