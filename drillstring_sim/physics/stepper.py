"""Hybrid fixed-step integrator: Runge-Kutta steps with stick/slip transitions as events.

Shaped like scipy's ``OdeSolver``: construct with argument checks, then call
:meth:`HybridStepper.advance`; the stepper carries ``t``, ``x``, ``mode``, a
``status`` and counters. The same stepper drives the offline simulator and the
real-time plant node, so both produce the same numbers for the same inputs.

Transitions are located inside a step, not waited for: a fixed step almost
never lands inside the Karnopp band |ω_b| < ζ.

* slipping in direction d: event when ``d·ω_b`` reaches 0. At the event the bit
  speed is set to exactly 0 and the mode becomes ``STICK`` if ``|T_r| <= T_s``,
  else the bit slides on in direction ``sgn(T_r)``.
* stuck: event when ``|T_r|`` reaches ``T_s``; the bit breaks away in direction
  ``sgn(T_r)``.

Event times are found by bracketing (Illinois) on the length of a sub-step
from the start of the step, so an event costs a few extra sub-steps and the
rest of the step is integrated in the new mode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from drillstring_sim.errors import IntegrationError, ParameterError, UnknownNameError
from drillstring_sim.physics._rk import METHODS
from drillstring_sim.physics.model import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    DrillStringModel,
    classify_mode,
    reaction_torque,
    rhs,
)

#: Torque input ``u(t, x)`` in N·m: a constant for a held command, the control law for
#: continuous control.
TorqueInput = Callable[[float, Sequence[float]], float]

DEFAULT_METHOD = "rk4"
_MAX_EVENTS_PER_STEP = 64
_MAX_LOCATE_ITER = 60


class HybridStepper:
    """Integrate the chain with explicit stick/slip mode.

    Parameters
    ----------
    model : DrillStringModel
    x0 : sequence of float
        Initial state (rad, rad/s; see ``drillstring_sim.physics.model``).
    t0 : float, s
        Initial time.
    wob : float, N
        Initial weight on bit (used to classify the initial mode).
    max_step : float, s
        Largest physics step (> 0). ``advance`` splits longer intervals evenly.
    method : str
        Name in :data:`METHODS` (``rk4`` default).
    event_tol : float, s
        Tolerance on event times.
    mode : int, optional
        Initial mode; classified from ``x0`` when omitted.

    Attributes
    ----------
    t, x, mode : current time (s), state, mode
    status : "running" or "failed"
    n_steps, n_rhs, n_events, n_sticks, n_slips : counters
    """

    def __init__(
        self,
        model: DrillStringModel,
        x0: Sequence[float],
        *,
        t0: float = 0.0,
        wob: float,
        max_step: float = 1e-3,
        method: str = DEFAULT_METHOD,
        event_tol: float = 1e-10,
        mode: int | None = None,
    ) -> None:
        if method not in METHODS:
            valid = ", ".join(sorted(METHODS))
            raise UnknownNameError(f"integration method {method!r} is unknown; valid: {valid}")
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise ParameterError(f"max_step = {max_step!r}: must be a finite number > 0 (s)")
        if not (math.isfinite(event_tol) and event_tol > 0):
            raise ParameterError(f"event_tol = {event_tol!r}: must be a finite number > 0 (s)")
        if len(x0) != 2 * model.n:
            raise ParameterError(
                f"x0 has {len(x0)} values: a {model.n}-disk chain has {2 * model.n} states"
            )
        x = [float(v) for v in x0]
        if not all(math.isfinite(v) for v in x):
            raise ParameterError(f"x0 = {x!r}: all states must be finite")
        self.model = model
        self.method = method
        self._step, self.order = METHODS[method]
        self.max_step = float(max_step)
        self.event_tol = float(event_tol)
        self.t = float(t0)
        if mode is None:
            mode = classify_mode(x, wob, model)
        elif mode not in (STICK, SLIP_POS, SLIP_NEG):
            raise ParameterError(f"mode = {mode!r}: must be STICK (0), SLIP_POS (1) or SLIP_NEG (-1)")
        if mode == STICK:
            x[-1] = 0.0
        self.x = x
        self.mode = mode
        self.status = "running"
        self.n_steps = self.n_rhs = self.n_events = self.n_sticks = self.n_slips = 0

    # ------------------------------------------------------------------ events
    def _event_value(self, x: Sequence[float], mode: int, ts: float) -> float:
        """Negative before the event, >= 0 once it has happened."""
        if mode == STICK:
            return abs(reaction_torque(x, self.model)) - ts
        return -mode * x[-1]

    def _transition(self, x: list[float], wob: float, mode: int, x_ahead: Sequence[float]) -> int:
        """Mode after an event in ``mode`` at state ``x`` (the bit speed is zero there).

        A stuck bit whose event fired has ``|T_r| >= T_s``: it breaks away in the direction
        of ``T_r``. A sliding bit that stopped sticks if the rock can hold it
        (``|T_r| <= T_s``), else reverses. Where ``T_r`` is exactly zero (zero WOB), the
        direction is taken from ``x_ahead``, a state just past the event.
        """
        x[-1] = 0.0
        model = self.model
        tr = reaction_torque(x, model)
        if mode != STICK and abs(tr) <= model.static_torque(wob):
            return STICK
        if tr == 0.0:
            tr = reaction_torque(x_ahead, model)
        return SLIP_POS if tr >= 0.0 else SLIP_NEG

    def check_inputs(self, wob: float) -> None:
        """Re-classify a stuck bit after an input change (a WOB step can free it)."""
        if self.mode == STICK:
            if abs(reaction_torque(self.x, self.model)) > self.model.static_torque(wob):
                new = self._transition(self.x, wob, STICK, self.x)
                self.mode = new
                self.n_events += 1
                self.n_slips += 1

    # ------------------------------------------------------------------ stepping
    def _substep(self, u: TorqueInput, wob: float, mode: int, t: float, x, h: float):
        model = self.model

        def f(tt, xx):
            return rhs(tt, xx, u(tt, xx), wob, mode, model)

        x1, nev = self._step(f, t, x, h)
        self.n_rhs += nev
        return x1

    def _one_step(self, h: float, u: TorqueInput, wob: float) -> None:
        t, x, mode = self.t, self.x, self.mode
        ts = self.model.static_torque(wob)
        remaining = h
        for _ in range(_MAX_EVENTS_PER_STEP):
            x1 = self._substep(u, wob, mode, t, x, remaining)
            g1 = self._event_value(x1, mode, ts)
            if g1 < 0.0 or (g1 == 0.0 and mode == STICK):
                if mode == STICK:
                    x1[-1] = 0.0
                self.t, self.x, self.mode = t + remaining, x1, mode
                return
            s, xe = self._locate(u, wob, mode, t, x, remaining, ts)
            self.n_events += 1
            new = self._transition(xe, wob, mode, x1)
            if new == STICK:
                self.n_sticks += 1
            elif mode == STICK:
                self.n_slips += 1
            t, x, mode = t + s, xe, new
            remaining -= s
            if remaining <= self.event_tol:
                self.t, self.x, self.mode = t + remaining, x, mode
                return
        self.status = "failed"
        raise IntegrationError(
            f"more than {_MAX_EVENTS_PER_STEP} stick/slip events in one step at t = {t:.9g} s; "
            "reduce max_step"
        )

    def _locate(self, u, wob, mode, t, x, h, ts) -> tuple[float, list[float]]:
        """Smallest sub-step s in (0, h] at which the event has happened, and the state there."""
        a, ga = 0.0, self._event_value(x, mode, ts)
        b = h
        xb = self._substep(u, wob, mode, t, x, b)
        gb = self._event_value(xb, mode, ts)
        if ga >= 0.0:
            # Already at the event at the start of the sub-step (e.g. a break-away that
            # turns straight back): the transition happens now.
            return 0.0, list(x)
        side = 0
        for _ in range(_MAX_LOCATE_ITER):
            if b - a <= self.event_tol:
                break
            # Illinois false position: keeps the bracket shrinking from both sides.
            s = (a * gb - b * ga) / (gb - ga)
            if not (a < s < b):
                s = 0.5 * (a + b)
            xs = self._substep(u, wob, mode, t, x, s)
            gs = self._event_value(xs, mode, ts)
            if gs >= 0.0:
                b, gb, xb = s, gs, xs
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                a, ga = s, gs
                if side == 1:
                    gb *= 0.5
                side = 1
        return b, xb

    def advance(self, t_end: float, u: TorqueInput, wob: float) -> None:
        """Integrate from ``self.t`` to ``t_end`` with the inputs held as given.

        Parameters
        ----------
        t_end : float, s
            Target time, ``>= self.t``; ``t_end == self.t`` does nothing.
        u : callable ``u(t, x) -> N·m``
            Table torque. Called at every Runge-Kutta stage.
        wob : float, N
            Weight on bit over the interval.
        """
        span = t_end - self.t
        if span < 0.0:
            raise ParameterError(
                f"t_end = {t_end!r} s is before the stepper's time {self.t!r} s: time only advances"
            )
        if span == 0.0:
            return
        n = max(1, math.ceil(span / self.max_step - 1e-9))
        h = span / n
        t0 = self.t
        try:
            for i in range(n):
                self._one_step(h, u, wob)
                self.t = t0 + (i + 1) * h if i + 1 < n else t_end
                self.n_steps += 1
        except IntegrationError:
            raise
        if not all(math.isfinite(v) for v in self.x):
            self.status = "failed"
            raise IntegrationError(f"state became non-finite at t = {self.t:.9g} s: {self.x!r}")


def held(torque: float) -> TorqueInput:
    """A torque input that holds one value (a sampled command), N·m."""

    def u(t: float, x: Sequence[float]) -> float:
        return torque

    return u
