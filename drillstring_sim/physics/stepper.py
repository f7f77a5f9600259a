"""Hybrid integrator: the chain stepped with stick/slip transitions as located events.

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

Methods (:data:`METHODS`): the explicit Runge-Kutta formulas ``rk4``, ``heun``, ``euler``
take fixed steps of at most ``max_step``. ``expo`` (``drillstring_sim.physics._expo``)
integrates the chain's linear dynamics exactly and collocates the one scalar friction
term, over steps of many base steps ``max_step`` chosen by an error estimate; events are
detected on the same base grid as the fixed-step methods and the base step that holds one
is taken by ``rk4`` with the location above. ``expo`` needs the torque input's affine form
(:class:`~drillstring_common.torque.AffineTorque`); any other input, or a friction law
it cannot split, is integrated by ``rk4`` steps instead (``n_fallback`` counts them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from drillstring_common.errors import IntegrationError, ParameterError, UnknownNameError
from drillstring_common.torque import AffineTorque, TorqueInput, held
from drillstring_sim.physics import _expo, _expo_run
from drillstring_sim.physics._rk import METHODS as RK_METHODS
from drillstring_sim.physics._rk import rk4
from drillstring_sim.physics.model import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    DrillStringModel,
    classify_mode,
    event_free,
    event_value,
    reaction_torque,
    rhs,
)

__all__ = [
    "DEFAULT_METHOD",
    "METHODS",
    "RK_METHODS",
    "AffineTorque",
    "GridSamples",
    "HybridStepper",
    "TorqueInput",
    "held",
]

#: name -> (base step function, order of accuracy of a base step). ``expo`` takes its
#: event steps (and fallback steps) with ``rk4``; between events it is exact in the
#: linear part and error-controlled in the friction term.
METHODS = {**RK_METHODS, "expo": (rk4, 4)}
DEFAULT_METHOD = "rk4"
#: Local error target of ``expo`` per step (rad/s of bit speed), default.
DEFAULT_EXPO_TOL = 1e-10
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
        Largest physics step (> 0), the base step: ``advance`` splits longer intervals
        evenly into base steps. Events are detected at base-step ends; ``expo`` steps
        span many base steps where its error estimate allows.
    method : str
        Name in :data:`METHODS` (``rk4`` default).
    event_tol : float, s
        Tolerance on event times.
    mode : int, optional
        Initial mode; classified from ``x0`` when omitted.
    expo_tol : float, rad/s
        ``expo`` only: local error target per step (step length × largest defect of the
        collocated friction term on the base grid).

    Attributes
    ----------
    t, x, mode : current time (s), state, mode
    status : "running" or "failed"
    n_steps, n_rhs, n_events, n_sticks, n_slips : counters (``n_steps`` counts steps
        taken: base steps for Runge-Kutta, multi-base-step steps for ``expo``)
    n_rejected, n_fallback : ``expo`` only: rejected steps; base steps taken by ``rk4``
        (the steps that hold an event, and all steps of a non-affine input)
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
        expo_tol: float = DEFAULT_EXPO_TOL,
    ) -> None:
        if method not in METHODS:
            valid = ", ".join(sorted(METHODS))
            raise UnknownNameError(f"integration method {method!r} is unknown; valid: {valid}")
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise ParameterError(f"max_step = {max_step!r}: must be a finite number > 0 (s)")
        if not (math.isfinite(event_tol) and event_tol > 0):
            raise ParameterError(f"event_tol = {event_tol!r}: must be a finite number > 0 (s)")
        if not (math.isfinite(expo_tol) and expo_tol > 0):
            raise ParameterError(f"expo_tol = {expo_tol!r}: must be a finite number > 0 (rad/s)")
        x = _checked_state("x0", x0, model)
        self.model = model
        self.method = method
        self._step, self.order = METHODS[method]
        self.max_step = float(max_step)
        self.event_tol = float(event_tol)
        self.expo_tol = float(expo_tol)
        self._j_next = float(2 * _expo.J_MIN)
        self._ops: dict[tuple, _expo.Ops] = {}
        self._ctx: dict[tuple, tuple] = {}
        self._tr_row = _expo.reaction_row(model)
        self._expo_law = _expo.slip_friction(model, SLIP_POS, 1.0) is not None
        self.t = float(t0)
        if mode is None:
            mode = classify_mode(x, wob, model)
        self.x, self.mode = _held_bit(x, _checked_mode(mode))
        self.status = "running"
        self.n_steps = self.n_rhs = self.n_events = self.n_sticks = self.n_slips = 0
        self.n_rejected = self.n_fallback = 0

    # ------------------------------------------------------------------ events
    def _transition(self, x: list[float], wob: float, mode: int, x_ahead: Sequence[float],
                    back: bool = False) -> int:
        """Mode after an event in ``mode`` at state ``x`` (the bit speed is zero there).

        A stuck bit whose event fired has ``|T_r| >= T_s``: it breaks away in the direction
        of ``T_r``. A sliding bit that stopped sticks if the rock can hold it
        (``|T_r| <= T_s``), else reverses. Where ``T_r`` is exactly zero (zero WOB), the
        direction is taken from ``x_ahead``, a state just past the event. ``back``: a slide
        that started from rest turned straight back (its ``T_r`` too small to set the
        direction the bit actually moves): it slides the other way.
        """
        x[-1] = 0.0
        model = self.model
        tr = reaction_torque(x, model)
        if mode != STICK and abs(tr) <= model.static_torque(wob):
            return STICK
        if back:
            return -mode
        if tr == 0.0:
            tr = reaction_torque(x_ahead, model)
        return SLIP_POS if tr >= 0.0 else SLIP_NEG

    def check_inputs(self, wob: float) -> None:
        """Re-classify a stuck bit after an input change (a WOB step can free it)."""
        stuck = self.mode == STICK
        if stuck and abs(reaction_torque(self.x, self.model)) > self.model.static_torque(wob):
            self.mode = self._transition(self.x, wob, STICK, self.x)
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
            g1 = event_value(x1, mode, ts, self.model)
            if event_free(g1, mode):
                if mode == STICK:
                    x1[-1] = 0.0
                self.t, self.x, self.mode = t + remaining, x1, mode
                return
            s, xe, back = self._locate(u, wob, mode, t, x, remaining, ts)
            self.n_events += 1
            new = self._transition(xe, wob, mode, x1, back)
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

    def _locate(self, u, wob, mode, t, x, h, ts) -> tuple[float, list[float], bool]:
        """Smallest sub-step s in (0, h] at which the event has happened, the state there, and
        whether a slide that started from rest turned straight back (s = 0)."""
        a, ga = 0.0, event_value(x, mode, ts, self.model)
        b = h
        xb = self._substep(u, wob, mode, t, x, b)
        gb = event_value(xb, mode, ts, self.model)
        if ga == 0.0 and mode != STICK:
            # A slide that starts from rest (just switched, ω_b = 0 exactly): its stop is the
            # next zero of ω_b after it has moved in its direction, not the start. Find a
            # time at which it is moving (halving towards the start); without one, the
            # slide turned straight back and the event is now.
            s = 0.5 * h
            while s > self.event_tol:
                xs = self._substep(u, wob, mode, t, x, s)
                gs = event_value(xs, mode, ts, self.model)
                if gs < 0.0:
                    a, ga = s, gs
                    break
                b, gb, xb = s, gs, xs
                s *= 0.5
        if ga >= 0.0:
            # Already at the event at the start of the sub-step (e.g. a break-away that
            # turns straight back): the transition happens now.
            return 0.0, list(x), mode != STICK and ga == 0.0
        side = 0
        for _ in range(_MAX_LOCATE_ITER):
            if b - a <= self.event_tol:
                break
            # Illinois false position: keeps the bracket shrinking from both sides.
            s = (a * gb - b * ga) / (gb - ga)
            if not (a < s < b):
                s = 0.5 * (a + b)
            xs = self._substep(u, wob, mode, t, x, s)
            gs = event_value(xs, mode, ts, self.model)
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
        return b, xb, False

    def set_state(self, t: float, x: Sequence[float], mode: int) -> None:
        """Continue from time ``t`` (s), state ``x`` (rad, rad/s) and bit mode ``mode``.

        Checked as at construction (2N finite values; ``mode`` STICK, SLIP_POS or SLIP_NEG);
        a stuck bit's speed is set to exactly 0. Counters and the method's settings are
        kept. With :meth:`step`, this takes single steps from states held elsewhere (the
        lanes of :class:`~drillstring_sim.physics.batched.BatchedStepper` whose step holds
        a stick/slip event).
        """
        if not (isinstance(t, (int, float)) and math.isfinite(t)):
            raise ParameterError(f"t = {t!r}: must be a finite number (s)")
        x = _checked_state("x", x, self.model)
        self.x, self.mode = _held_bit(x, _checked_mode(mode))
        self.t = float(t)

    def step(self, h: float, u: TorqueInput, wob: float) -> None:
        """One base step of ``h`` s from the current state with the inputs held, by the
        Runge-Kutta formula of the method (``rk4`` for ``expo``).

        A stick/slip event inside the step is located and the mode switched, the rest of
        the step is taken in the new mode: exactly what :meth:`advance` does for each of its
        base steps (``advance(t + h, u, wob)`` with ``h <= max_step`` and a Runge-Kutta
        method is this one step). Counts one step.

        Parameters
        ----------
        h : float, s
            Step length, finite and > 0 (:meth:`advance` keeps its steps within
            ``max_step``; here that is the caller's choice).
        u : callable ``u(t, x) -> N·m``
            Table torque.
        wob : float, N
            Weight on bit over the step.
        """
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
            raise ParameterError(f"h = {h!r}: must be a finite number > 0 (s)")
        t_end = self.t + h
        self._one_step(h, u, wob)
        self.t = t_end
        self.n_steps += 1
        if not math.isfinite(sum(self.x)):  # finite iff every state is (no overflow here)
            self.status = "failed"
            raise IntegrationError(f"state became non-finite at t = {self.t:.9g} s: {self.x!r}")

    def advance(self, t_end: float, u: TorqueInput, wob: float) -> None:
        """Integrate from ``self.t`` to ``t_end`` with the inputs held as given.

        Parameters
        ----------
        t_end : float, s
            Target time, ``>= self.t``; ``t_end == self.t`` does nothing.
        u : callable ``u(t, x) -> N·m``
            Table torque: called at every Runge-Kutta stage; an :class:`AffineTorque`
            lets ``expo`` use its affine form.
        wob : float, N
            Weight on bit over the interval.
        """
        self._run(t_end, u, wob, 0, None)

    def advance_grid(self, t_end: float, u: TorqueInput, wob: float, n: int,
                     out: GridSamples | None = None) -> GridSamples:
        """Like :meth:`advance`, returning the states at ``n`` equally spaced times.

        The times are ``t0 + k (t_end − t0) / n`` for ``k = 1 .. n`` (``t0 = self.t``), the
        last one ``t_end``; each output spacing is split evenly into base steps of at most
        ``max_step``. ``expo`` produces all of them from one matrix product per step.

        ``out``, if given, receives the samples (arrays of shapes (n, 2N) and (n,), e.g. views
        into a caller's result arrays) and is returned.

        Returns
        -------
        GridSamples
            ``x`` (n, 2N) states and ``mode`` (n,) int8 modes at those times.
        """
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError(f"n = {n!r}: the number of output times must be an int >= 1")
        if out is None:
            out = GridSamples(np.empty((n, len(self.x))), np.empty(n, dtype=np.int8))
        elif out.x.shape != (n, len(self.x)) or out.mode.shape != (n,):
            raise ParameterError(
                f"out holds {out.x.shape} states and {out.mode.shape} modes: need "
                f"({n}, {len(self.x)}) and ({n},)"
            )
        return self._run(t_end, u, wob, n, out)

    # ------------------------------------------------------------------ drivers
    def _run(self, t_end: float, u: TorqueInput, wob: float, n_out: int,
             out: GridSamples | None) -> GridSamples | None:
        span = t_end - self.t
        if span < 0.0:
            raise ParameterError(
                f"t_end = {t_end!r} s is before the stepper's time {self.t!r} s: time only advances"
            )
        if n_out:
            if span == 0.0:
                out.x[:] = self.x
                out.mode[:] = self.mode
                return out
            q = max(1, math.ceil(span / n_out / self.max_step - 1e-9))
            nb = n_out * q
        else:
            if span == 0.0:
                return None
            nb = max(1, math.ceil(span / self.max_step - 1e-9))
            q = nb
        grid = Span(nb, span / nb, self.t, t_end, out, q)
        if self.method == "expo" and self._expo_ready(u, wob):
            _expo_run.run(self, grid, u, wob)
        else:
            for i in range(1, nb + 1):
                self._one_step(grid.h, u, wob)
                self.t = grid.time(i)
                self.n_steps += 1
                grid.record(i, self.x, self.mode)
            if self.method == "expo":
                self.n_fallback += nb
        if not math.isfinite(sum(self.x)):  # finite iff every state is (no overflow here)
            self.status = "failed"
            raise IntegrationError(f"state became non-finite at t = {self.t:.9g} s: {self.x!r}")
        return out

    def _expo_ready(self, u: TorqueInput, wob: float) -> bool:
        """True if ``expo`` can take this interval (affine input, a law it can split)."""
        if not isinstance(u, AffineTorque):
            return False
        if u.gain and len(u.gain) != len(self.x):
            raise ParameterError(
                f"AffineTorque gain has {len(u.gain)} values: the state has {len(self.x)}"
            )
        return self._expo_law

    def _rk_steps(self, count: int, i: int, span: Span, u: TorqueInput, wob: float) -> int:
        """``count`` base steps by ``rk4`` after base step ``i`` (``expo``'s event steps)."""
        for _ in range(count):
            self._one_step(span.h, u, wob)
            i += 1
            self.t = span.time(i)
            self.n_steps += 1
            self.n_fallback += 1
            span.record(i, self.x, self.mode)
        return i


def _checked_state(key: str, x: Sequence[float], model: DrillStringModel) -> list[float]:
    """``x`` as a list of 2N finite floats, or ParameterError naming ``key``."""
    if len(x) != 2 * model.n:
        raise ParameterError(
            f"{key} has {len(x)} values: a {model.n}-disk chain has {2 * model.n} states"
        )
    out = [float(v) for v in x]
    if not all(math.isfinite(v) for v in out):
        raise ParameterError(f"{key} = {out!r}: all states must be finite")
    return out


def _checked_mode(mode: object) -> int:
    if mode not in (STICK, SLIP_POS, SLIP_NEG):
        raise ParameterError(f"mode = {mode!r}: must be STICK (0), SLIP_POS (1) or SLIP_NEG (-1)")
    return int(mode)


def _held_bit(x: list[float], mode: int) -> tuple[list[float], int]:
    """A stuck bit does not move: its speed is exactly 0."""
    if mode == STICK:
        x[-1] = 0.0
    return x, mode


class Span(NamedTuple):
    """One ``advance`` call's base grid: ``nb`` base steps of ``h`` s from ``t0`` to ``t_end``,
    an output (into ``out``) after every ``q``-th."""

    nb: int
    h: float
    t0: float
    t_end: float
    out: GridSamples | None
    q: int

    def time(self, i: int) -> float:
        """Time after base step ``i`` (the end exactly ``t_end``), s."""
        return self.t0 + i * self.h if i < self.nb else self.t_end

    def record(self, i: int, x, mode: int) -> None:
        """Store the state after base step ``i`` if that is an output time."""
        if self.out is not None and i % self.q == 0:
            self.out.x[i // self.q - 1] = x
            self.out.mode[i // self.q - 1] = mode


class GridSamples(NamedTuple):
    """States on an output grid (see :meth:`HybridStepper.advance_grid`).

    Attributes
    ----------
    x : (n, 2N) float array, rad and rad/s
    mode : (n,) int8 array, STICK / SLIP_POS / SLIP_NEG
    """

    x: np.ndarray
    mode: np.ndarray
