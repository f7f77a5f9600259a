"""The launcher's logic without processes or a transport.

- :func:`controller_params` (and :func:`~drillstring_sim.plant_models.plant_params`): a
  scenario's controller and plant as ROS 2 parameters, written to one params file for both
  nodes;
- :class:`EventSchedule`: the scenario's WOB steps and controller switch, due per sample.

(What the run produced is a :class:`~drillstring_sim.nodes._live_result.LiveResult`.)

Lockstep timing: when the plant holds at t_k (``lockstep/hold``) the launcher publishes the events due in
``(t_k, t_k+1]``; the plant applies a WOB after integrating to ``t_k+1`` and the controller
applies an enable before computing the command for ``t_k+1``, which is where the offline
simulator applies a step that falls on the publish grid. (A step between grid points is
applied by the offline simulator at its own breakpoint; live it takes effect at the next
sample.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from drillstring_common.ros.topics import CONTROLLER_NODE, DEFAULT_NAMESPACE, PLANT_NODE
from drillstring_common.timebase import s_to_ns
from drillstring_control.registry import ControllerSpec
from drillstring_sim.scenario import Scenario


def controller_params(spec: ControllerSpec, *, t_on: float | None = None) -> dict[str, Any]:
    """Flat ``drillstring_controller`` parameters of ``spec`` (every registered law, the drive
    and the torque sub), with ``t_on`` overridden if given (for laws that have one)."""
    values = spec.values()
    if t_on is not None and spec.t_on is not None:
        values["t_on"] = t_on
    return values


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        d = out
        *head, last = key.split(".")
        for h in head:
            d = d.setdefault(h, {})
        d[last] = value
    return out


def write_params_file(path: str | Path, plant: dict[str, Any], controller: dict[str, Any],
                      namespace: str = DEFAULT_NAMESPACE) -> Path:
    """Write a ROS 2 params file holding both nodes' parameters (floats round-trip exactly),
    keyed by the nodes' fully qualified names in ``namespace``."""
    ns = "" if namespace == "/" else namespace.rstrip("/")
    doc = {
        f"{ns}/{PLANT_NODE}": {"ros__parameters": _nest(plant)},
        f"{ns}/{CONTROLLER_NODE}": {"ros__parameters": _nest(controller)},
    }
    p = Path(path)
    p.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return p


@dataclass(frozen=True)
class Event:
    """A scenario event: ``kind`` "wob" (value N) or "enable" (value bool) at ``t_ns``."""

    t_ns: int
    kind: str
    value: Any


class EventSchedule:
    """The scenario's WOB steps and controller switch-on, handed out sample by sample.

    Parameters
    ----------
    sc : Scenario
    period_ns : int
        Publish period of the plant, ns.

    Attributes
    ----------
    initial_wob : float, N
        WOB to start the plant with (a step at t = 0 folded in).
    controller_t_on : float or None, s
        ``t_on`` to start the controller with: ``inf`` when the switch is played through
        ``controller/enable``, the scenario's own if it is <= 0, None for laws without one.
    """

    def __init__(self, sc: Scenario, period_ns: int) -> None:
        self.period_ns = int(period_ns)
        self.initial_wob = sc.plant.wob
        events: list[Event] = []
        for t, w in sc.wob_schedule:
            t_ns = s_to_ns(t)
            if t_ns <= 0:
                self.initial_wob = w
            else:
                events.append(Event(t_ns, "wob", w))
        self.controller_t_on: float | None = None
        t_on = sc.controller.t_on
        if t_on is not None:
            if math.isfinite(t_on) and t_on > 0:
                self.controller_t_on = math.inf
                events.append(Event(s_to_ns(t_on), "enable", True))
            else:
                self.controller_t_on = t_on
        self.events = sorted(events, key=lambda e: (e.t_ns, e.kind))
        self._next = 0

    def due(self, t_k_ns: int) -> list[Event]:
        """Events to publish on receipt of sample ``t_k_ns``: those in ``(.., t_k + period]``."""
        out = []
        limit = t_k_ns + self.period_ns
        while self._next < len(self.events) and self.events[self._next].t_ns <= limit:
            out.append(self.events[self._next])
            self._next += 1
        return out

    def ack_horizon(self, t_k_ns: int, end_ns: int) -> int:
        """Latest sample the plant may pass without hearing from us, once ``due(t_k_ns)``
        is played (the stamp of the launcher's lockstep ack, ns).

        The next event is played on receipt of the first sample t_j with t_j + period >= its
        time, so the plant must wait at t_j: it may pass every sample up to t_j - period.
        With no event left, it may run to ``end_ns``.
        """
        if self._next >= len(self.events):
            return max(int(t_k_ns), int(end_ns))
        t_e, p = self.events[self._next].t_ns, self.period_ns
        t_j = -(-(t_e - p) // p) * p  # the first multiple of the period >= t_e - period
        return max(int(t_k_ns), t_j - p)
