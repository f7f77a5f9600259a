"""Many runs of one chain stepped together: lanes of the same model functions.

A :class:`BatchedStepper` holds L independent runs (lanes) of one
:class:`~drillstring_sim.physics.model.DrillStringModel`, each with its own state, bit mode,
weight on bit and held table torque. Every base step evaluates the single run's own
functions over a lanes axis: :func:`~drillstring_sim.physics.model.rhs` (with the friction
law's array form), the Runge-Kutta formula of ``drillstring_sim.physics._rk``,
:func:`~drillstring_sim.physics.model.event_value` and
:func:`~drillstring_sim.physics.model.event_free`; each lane goes through the floating-point
operations of a single run, in the same order. A lane whose step holds a stick/slip event is
taken again, from the same state, by a :class:`~drillstring_sim.physics.stepper.HybridStepper`
(:meth:`~HybridStepper.set_state`, :meth:`~HybridStepper.step`): its event is located and its
mode switched exactly as in a single run. Events are rare, so this costs little.

So a lane equals a single run of the same point (``HybridStepper.advance`` over the same
intervals) bit for bit, except where numpy's vectorised ``exp`` of the Stribeck law differs
from ``math.exp`` in the last bit (``drillstring_sim.physics.friction``).

Internally the state is one (2N, L) array, component first, which is how the model
functions index it (row ``i`` is component ``i`` of every lane); :attr:`BatchedStepper.x`
gives it lanes first, (L, 2N). The Runge-Kutta formulas combine the items of a state list
elementwise; the lanes' state goes through them as a list of one item, the (2N, L) block,
so each term of a formula is one numpy operation over all components and lanes: the same
formula and the same operations per element as a single run's list of 2N floats.
"""

from __future__ import annotations

import math

import numpy as np

from drillstring_common.errors import IntegrationError, ParameterError, UnknownNameError
from drillstring_common.torque import held
from drillstring_sim.physics._rk import METHODS as RK_METHODS
from drillstring_sim.physics.model import (
    STICK,
    DrillStringModel,
    classify_mode,
    event_free,
    event_value,
    rhs,
)
from drillstring_sim.physics.stepper import HybridStepper

__all__ = ["BATCHED_METHODS", "BatchedStepper"]

#: Methods with a batched form: the fixed-step Runge-Kutta formulas (``expo`` has none).
BATCHED_METHODS = tuple(RK_METHODS)


class BatchedStepper:
    """L lanes of the chain, stepped together with explicit stick/slip mode per lane.

    Parameters
    ----------
    model : DrillStringModel
    x0 : (L, 2N) array
        Initial states (rad, rad/s), one row per lane.
    t0 : float, s
        Initial time (all lanes).
    wob : float or (L,) array, N
        Weight on bit of each lane, constant over the run (>= 0, finite).
    max_step : float, s
        Largest base step (> 0); :meth:`advance` splits an interval evenly, as
        :meth:`HybridStepper.advance` does.
    method : str
        ``rk4`` (default), ``heun`` or ``euler`` (:data:`BATCHED_METHODS`).
    event_tol : float, s
        Tolerance on event times (the event steps' :class:`HybridStepper`).
    mode : (L,) int array, optional
        Initial modes; each lane classified from its state
        (:func:`~drillstring_sim.physics.model.classify_mode`) when omitted.

    Attributes
    ----------
    t : float, s
        Time of all lanes.
    mode : (L,) int8 array
        Bit mode of each lane (STICK / SLIP_POS / SLIP_NEG).
    status : "running" or "failed"
    n_steps : int
        Base steps taken (each one for all lanes).
    n_event_steps, n_events, n_sticks, n_slips : (L,) int64 arrays
        Per lane: base steps taken again by the single-run stepper because they hold an
        event; events located in them; of which sticks, and break-aways from stick.
    """

    def __init__(
        self,
        model: DrillStringModel,
        x0,
        *,
        t0: float = 0.0,
        wob,
        max_step: float = 1e-3,
        method: str = "rk4",
        event_tol: float = 1e-10,
        mode=None,
    ) -> None:
        if method not in RK_METHODS:
            raise UnknownNameError(
                f"integration method {method!r} has no batched form; valid: "
                f"{', '.join(BATCHED_METHODS)}"
            )
        x0 = np.array(x0, dtype=float)
        if x0.ndim != 2 or x0.shape[0] < 1 or x0.shape[1] != 2 * model.n:
            raise ParameterError(
                f"x0 has shape {x0.shape}: need (lanes >= 1, {2 * model.n}) for a "
                f"{model.n}-disk chain"
            )
        if not np.all(np.isfinite(x0)):
            raise ParameterError("x0: all states must be finite")
        lanes = x0.shape[0]
        wob = np.array(np.broadcast_to(np.asarray(wob, dtype=float), (lanes,)))
        if not np.all(np.isfinite(wob) & (wob >= 0.0)):
            raise ParameterError(f"wob = {wob!r}: every lane's WOB must be finite and >= 0 (N)")
        # The single-run stepper that takes the event steps: it checks max_step, event_tol.
        self._events = HybridStepper(model, x0[0], t0=t0, wob=float(wob[0]), max_step=max_step,
                                     method=method, event_tol=event_tol)
        if mode is None:
            mode = [classify_mode(row, w, model) for row, w in zip(x0.tolist(), wob.tolist())]
        mode = np.array(mode)
        if mode.shape != (lanes,) or not np.all(np.isin(mode, (-1, 0, 1))):
            raise ParameterError(
                f"mode = {mode!r}: need one of STICK (0), SLIP_POS (1), SLIP_NEG (-1) per lane"
            )
        self.model = model
        self.method = method
        self._step = RK_METHODS[method][0]
        self.max_step = self._events.max_step
        self.lanes = lanes
        self.wob = wob
        self._ts = model.static_torque(wob)
        self.mode = mode.astype(np.int8)
        self._mode_f = self.mode.astype(float)
        x0[self.mode == STICK, -1] = 0.0  # a stuck bit does not move (as HybridStepper)
        self._x = self._settled(np.array(x0.T))
        self.t = float(t0)
        self.status = "running"
        self.n_steps = 0
        zeros = np.zeros(lanes, dtype=np.int64)
        self.n_event_steps, self.n_events = zeros.copy(), zeros.copy()
        self.n_sticks, self.n_slips = zeros.copy(), zeros.copy()

    @property
    def x(self) -> np.ndarray:
        """States, (L, 2N) (rad, rad/s): a read-only view, replaced (not changed) by the next
        :meth:`advance`."""
        return self._x.T

    @staticmethod
    def _settled(x: np.ndarray) -> np.ndarray:
        """``x``, a new (2N, L) array that nothing else holds, made read-only: the state."""
        x.flags.writeable = False
        return x

    def advance(self, t_end: float, u) -> None:
        """Integrate every lane from ``self.t`` to ``t_end`` with the table torque held.

        The interval is split into ``max(1, ceil(span / max_step))`` equal base steps and the
        time after the last one is exactly ``t_end``, as in :meth:`HybridStepper.advance`.

        Parameters
        ----------
        t_end : float, s
            Target time, ``>= self.t``; ``t_end == self.t`` does nothing.
        u : float or (L,) array, N·m
            Table torque of each lane over the interval (finite).
        """
        span = t_end - self.t
        if not span >= 0.0:
            raise ParameterError(
                f"t_end = {t_end!r} s is before the stepper's time {self.t!r} s: time only advances"
            )
        if span == 0.0:
            return
        u = np.asarray(u, dtype=float)
        if u.shape not in ((), (self.lanes,)) or not np.isfinite(u).all():
            raise ParameterError(
                f"u has shape {u.shape}: need a finite torque (N·m), one or one per lane "
                f"({self.lanes})"
            )
        nb = max(1, math.ceil(span / self.max_step - 1e-9))
        h = span / nb
        t0 = self.t
        x = self._x
        # A lane that overflows is reported below (IntegrationError), as a single run reports
        # it, not by numpy's floating-point warnings on the way.
        with np.errstate(over="ignore", invalid="ignore"):
            for i in range(1, nb + 1):
                x = self._base_step(x, h, u)
                self.t = t0 + i * h if i < nb else t_end
                self.n_steps += 1
        self._x = self._settled(x)
        if not np.isfinite(self._x).all():
            self.status = "failed"
            bad = np.flatnonzero(~np.all(np.isfinite(self._x), axis=0))
            raise IntegrationError(
                f"state became non-finite at t = {self.t:.9g} s in lane(s) {bad.tolist()}"
            )

    def _base_step(self, x0: np.ndarray, h: float, u: np.ndarray) -> np.ndarray:
        """One base step of every lane from the (2N, L) state ``x0``; returns a new one."""
        model, wob, mode = self.model, self.wob, self._mode_f

        def f(t, block):  # the state as a list of one item, see the module docstring
            return [np.array(rhs(t, block[0], u, wob, mode, model))]

        (x,), _ = self._step(f, self.t, [x0], h)
        ok = event_free(event_value(x, mode, self._ts, model), mode)
        x[-1][(mode == STICK) & ok] = 0.0  # a stuck bit does not move (HybridStepper._one_step)
        if not ok.all():  # some lane's step holds an event (a few lanes at most)
            self._event_steps(np.flatnonzero(~ok), x0, x, h, u)
        return x

    def _event_steps(self, lanes: np.ndarray, x0: np.ndarray, x: np.ndarray, h: float,
                     u: np.ndarray) -> None:
        """Take the base step of ``lanes`` again by the single-run stepper, from their states
        in ``x0``; write the results into ``x`` and the lanes' modes."""
        st = self._events
        for i in lanes.tolist():
            st.set_state(self.t, x0[:, i].tolist(), int(self.mode[i]))
            e0, s0, b0 = st.n_events, st.n_sticks, st.n_slips
            st.step(h, held(float(u if u.ndim == 0 else u[i])), float(self.wob[i]))
            x[:, i] = st.x
            self.mode[i] = st.mode
            self._mode_f[i] = st.mode
            self.n_event_steps[i] += 1
            self.n_events[i] += st.n_events - e0
            self.n_sticks[i] += st.n_sticks - s0
            self.n_slips[i] += st.n_slips - b0
