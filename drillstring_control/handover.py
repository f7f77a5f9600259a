"""A start law until the law's ``t_on``, then the law, bumplessly (``start_law``).

A field string is brought up to speed by the drive's own speed loop before a stick-slip law
is switched on (Aarsnes & Shor's ``MAIN.m`` loop, then SoftSpeed, Z-Torque or PD). With the
parameter ``start_law`` naming a registered law, :func:`drillstring_control.registry.build`
puts the configured law behind :class:`HandOver`:

* before ``t_on`` the start law runs (built from the same parameter values, switched on
  from the start: ``t_on = 0``);
* from ``t_on`` the law runs; a law with internal state is built afresh there with ``u0`` =
  the start law's last torque, so its integral starts from it (bumpless); a law without
  state (``pd``) is its own.

``force`` (the controller node's ``controller/enable``): True hands over at once (the
lockstep rig plays the switch this way at ``t_on``), False holds ``u0`` (open loop), None
follows ``t_on``. The law after the hand-over is evaluated on its switched-on branch (the
node may hold ``t_on = inf`` and switch by ``force``), which is the branch its own ``t_on``
selects offline: the same floats either way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_control.base import LawParameter, StatefulController, saturate

START_LAW = LawParameter(
    "start_law", "none",
    "law that runs until t_on and hands over to the controller bumplessly (none: u0 "
    "before t_on; e.g. speed_loop) (restart to change)", read_only=True)


class HandOver(StatefulController):
    """``start`` until ``law``'s ``t_on``, then ``law`` (rebuilt by ``rebuild(u0)`` if stateful).

    Parameters
    ----------
    start : Controller
        Runs from the first sample (its own ``t_on`` should be <= 0).
    law : Controller
        The configured law; it must have a ``t_on``.
    rebuild : callable
        ``rebuild(u0)`` -> the law with ``u0`` (N·m) replaced: called at the hand-over.
    """

    def __init__(self, start: Any, law: Any, rebuild: Callable[[float], Any]) -> None:
        t_on = getattr(law, "t_on", None)
        if "t_on" not in type(law).shared or t_on is None:
            raise ParameterError(f"start_law = {start.name!r}: hands over at the controller's "
                                 f"t_on, and {law.name!r} has none")
        self.start, self.law, self._rebuild = start, law, rebuild
        self.name = law.name
        self.t_on = float(t_on)
        self.u0 = law.u0
        self.torque_limit = getattr(law, "torque_limit", None)
        super().__init__()

    @property
    def reference(self) -> float | None:
        return self.law.reference

    def to_params(self) -> dict[str, Any]:
        """The law's parameters, the start law's name and its own parameters."""
        own = {q.name for q in type(self.start).own}
        return {**self.law.to_params(), START_LAW.name: self.start.name,
                **{k: v for k, v in self.start.to_params().items() if k in own}}

    @classmethod
    def from_params(cls, p: Any) -> HandOver:
        raise TypeError("HandOver wraps two laws: drillstring_control.registry.build makes it")

    def breakpoints(self) -> tuple[float, ...]:
        return self.law.breakpoints()

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and (self.start, self.law) == (other.start, other.law)

    def __repr__(self) -> str:
        return f"HandOver({self.start!r} -> {self.law!r})"

    def reset(self) -> None:
        self.start.reset()
        self.law.reset()
        self.after: Any = None       # the stateful law from the hand-over on
        self.last = self.u0          # the start law's last torque, N·m

    def _rebuilt(self) -> Any:
        law = self._rebuild(self.last)
        law.force = True  # switched on whatever its t_on (the node may hold inf)
        return law

    def command(self, t: float, m: Measurement) -> float:
        if self.force is False:
            return saturate(self.u0, self.torque_limit)
        if not self.active(t):
            return self.start.command(t, m)
        if not isinstance(self.law, StatefulController):  # stateless: its switched-on branch
            return self.law.on_interval(math.inf)(t, m)
        return (self._rebuilt() if self.after is None else self.after).command(t, m)

    def advance(self, t: float, dt: float, m: Measurement) -> float:
        if self.force is False:
            return saturate(self.u0, self.torque_limit)
        if not self.active(t):
            self.last = self.start.update(t, dt, m)
            return self.last
        if not isinstance(self.law, StatefulController):
            return self.law.on_interval(math.inf)(t, m)
        if self.after is None:  # the hand-over: the integral starts from the last torque
            self.after = self._rebuilt()
        return self.after.update(t, dt, m)
