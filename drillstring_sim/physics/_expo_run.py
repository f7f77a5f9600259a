"""The ``expo`` method's stepping loop over one ``advance`` call (private to the stepper).

Per step, in the bit's current mode:

* stuck, or a constant friction law: one exact step to the end of the call (or ``J_MAX``
  base steps), cut at the first base-grid point where the mode's event has happened;
* sliding: a collocation step of ``J`` base steps, ``J`` chosen from the previous step's
  error estimate; rejected if its estimate exceeds ``expo_tol``; also cut at an event;
* fewer than ``J_MIN`` base steps left, or wanted: single-base-step collocation
  (``short_step``).

The base step in which an event happens is taken by the Runge-Kutta path
(:meth:`HybridStepper._one_step`), which locates the event inside it and switches the mode
exactly as for the fixed-step methods.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from drillstring_common.torque import AffineTorque
from drillstring_sim.physics import _expo
from drillstring_sim.physics.model import SLIP_NEG, SLIP_POS, STICK

if TYPE_CHECKING:
    from drillstring_sim.physics.stepper import HybridStepper, Span


def _context(st: HybridStepper, gain: tuple[float, ...], wob: float) -> tuple:
    """(T_s, friction by direction, shift-invariant?) for this law and WOB, memoised."""
    ctx = st._ctx.get((gain, wob))
    if ctx is None:
        model = st.model
        friction = {d: _expo.slip_friction(model, d, wob) for d in (SLIP_POS, SLIP_NEG)}
        # The chain only feels angle differences (and the affine law, if its angle gains
        # sum to zero): integrate relative to the bit angle, so that big absolute angles
        # late in a run add no rounding to the speeds.
        invariant = not gain or sum(gain[: model.n]) == 0.0
        if len(st._ctx) > 64:
            st._ctx.clear()
        ctx = st._ctx[(gain, wob)] = (model.static_torque(wob), friction, invariant)
    return ctx


def _ops(st: HybridStepper, stick: bool, gain: tuple[float, ...], h: float) -> _expo.Ops:
    key = (stick, gain, h)
    ops = st._ops.get(key)
    if ops is None:
        ops = st._ops[key] = _expo.ops_for(st.model, stick, gain, h)
    return ops


def run(st: HybridStepper, span: Span, u: AffineTorque, wob: float) -> None:
    """Integrate ``span.nb`` base steps of ``span.h`` with ``expo``."""
    n = st.model.n
    gain = u.gain
    beta_t = u.offset * st.model.inv_inertia[0]
    ts, friction, invariant = _context(st, gain, wob)
    i = 0
    while i < span.nb:
        left = span.nb - i
        mode = st.mode
        ops = _ops(st, mode == STICK, gain, span.h)
        fr = None if mode == STICK else friction[mode]
        if fr is not None and not fr.constant and left < _expo.J_MIN:
            i = _short_steps(st, span, i, left, u, wob, ops, fr, invariant)
            continue
        x0 = np.array(st.x)
        ref = float(x0[n - 1]) if invariant else 0.0
        x0[:n] -= ref
        if fr is None or fr.constant:
            j = min(left, _expo.J_MAX)
            xs = _expo.linear_step(ops, x0, beta_t, 0.0 if fr is None else fr.value(0.0), ref, j)
            k = _expo.first_event(xs, mode, st._tr_row, ts)
            if k:
                _take(st, span, i, xs[:k])
        else:
            j = _expo.snap(min(st._j_next, _expo.J_MAX), left)
            if j is None:
                i = _short_steps(st, span, i, min(left, _expo.J_MIN), u, wob, ops, fr, invariant)
                st._j_next = float(_expo.J_MIN)
                continue
            col = ops.collocation(j)
            err, omega, yc = _expo.collocation_step(ops, col, x0, beta_t, fr)
            k = _expo.first_event(omega, mode, None, ts)
            j_next = _expo.next_j(j, err, st.expo_tol, col.m)
            if err > st.expo_tol:
                st.n_rejected += 1
                # Aim short of an event seen in the rejected samples.
                st._j_next = min(j_next, float(k)) if k < j else j_next
                if _expo.snap(min(st._j_next, _expo.J_MAX), left) is None:
                    count = k + 1 if k < j else _expo.J_MIN
                    i = _short_steps(st, span, i, min(left, count), u, wob, ops, fr, invariant)
                    st._j_next = float(_expo.J_MIN)
                continue
            st._j_next = j_next
            if k:
                _take_lazy(st, span, i, ops, yc, ref, k)
        i += k
        if k < j:
            # The event's base step: located and switched by the Runge-Kutta path.
            i = st._rk_steps(1, i, span, u, wob)
            st._j_next = float(2 * _expo.J_MIN)


def _take(st: HybridStepper, span: Span, i: int, xs: np.ndarray) -> None:
    """Accept the ``len(xs)`` base steps after base step ``i`` of one expo step."""
    k = len(xs)
    st.x = xs[-1].tolist()
    st.t = span.time(i + k)
    st.n_steps += 1
    out, q = span.out, span.q
    if out is not None:
        off = (-(i + 1)) % q  # first row that lands on an output time
        rows = xs[off::q]
        o0 = (i + 1 + off) // q - 1
        out.x[o0 : o0 + len(rows)] = rows
        out.mode[o0 : o0 + len(rows)] = st.mode


def _take_lazy(st: HybridStepper, span: Span, i: int, ops: _expo.Ops, yc: np.ndarray,
               ref: float, k: int) -> None:
    """Accept ``k`` base steps of a collocation step, computing their states straight
    into the output where every base step is an output time."""
    out = span.out
    if out is not None and span.q == 1:
        xs = ops.states(yc, ref, k, out.x[i : i + k])
        out.mode[i : i + k] = st.mode
        st.x = xs[-1].tolist()
        st.t = span.time(i + k)
        st.n_steps += 1
    else:
        _take(st, span, i, ops.states(yc, ref, k))


def _short_steps(st: HybridStepper, span: Span, i: int, count: int, u: AffineTorque,
                 wob: float, ops: _expo.Ops, fr: _expo.SlipFriction, invariant: bool) -> int:
    """Up to ``count`` single base steps of a sliding bit (``_expo.short_step``); the base
    step that holds an event is redone by ``rk4`` and ends the run of steps."""
    mode = st.mode
    beta_t = u.offset * st.model.inv_inertia[0]
    for _ in range(count):
        x1 = _expo.short_step(ops, st.x, beta_t, fr, invariant)
        if -mode * x1[-1] >= 0.0:
            return st._rk_steps(1, i, span, u, wob)
        i += 1
        st.x = x1.tolist()
        st.t = span.time(i)
        st.n_steps += 1
        span.record(i, x1, mode)
    return i
