"""A second integration path for checking the first: ``scipy.integrate.solve_ivp`` with events.

The same :func:`~drillstring_sim.physics.model.rhs` is integrated with an
adaptive high-order method (DOP853 by default), and stick/slip transitions are
terminal events located by scipy's root finder. Tests use it at tight
tolerance as the reference; the benchmark times it at the tolerance that
matches the fixed-step stepper's accuracy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from drillstring_common.errors import IntegrationError
from drillstring_sim.physics.model import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    DrillStringModel,
    classify_mode,
    reaction_torque,
    rhs,
)

TorqueLaw = Callable[[float, Sequence[float]], float]


class ReferenceIntegrator:
    """Piecewise ``solve_ivp`` integration of the hybrid system.

    Parameters
    ----------
    model : DrillStringModel
    x0 : sequence of float
    wob : float, N
    method, rtol, atol : passed to ``solve_ivp``
    """

    def __init__(
        self,
        model: DrillStringModel,
        x0: Sequence[float],
        *,
        wob: float,
        method: str = "DOP853",
        rtol: float = 1e-11,
        atol: float = 1e-11,
        t0: float = 0.0,
    ) -> None:
        self.model = model
        self.x = np.asarray(x0, dtype=float).copy()
        self.t = float(t0)
        self.mode = classify_mode(self.x, wob, model)
        if self.mode == STICK:
            self.x[-1] = 0.0
        self.method, self.rtol, self.atol = method, rtol, atol
        self.n_rhs = 0
        self.n_events = 0

    def _events(self, mode: int, wob: float):
        model = self.model
        ts = model.static_torque(wob)
        if mode == STICK:

            def up(t, y):
                return reaction_torque(y, model) - ts

            def down(t, y):
                return reaction_torque(y, model) + ts

            up.terminal = down.terminal = True
            up.direction, down.direction = 1.0, -1.0
            return [up, down]

        def stop(t, y):
            return y[-1]

        stop.terminal = True
        stop.direction = -1.0 if mode == SLIP_POS else 1.0
        return [stop]

    def advance(
        self, t_end: float, u: TorqueLaw, wob: float, t_eval: np.ndarray | None = None
    ) -> np.ndarray | None:
        """Integrate to ``t_end`` (s) with torque ``u(t, x)`` and constant ``wob``.

        If ``t_eval`` (increasing times in ``(self.t, t_end]``) is given, the states there
        are returned as an array of shape ``(len(t_eval), n_states)``, from scipy's dense
        output of each segment.
        """
        samples = None if t_eval is None else np.empty((len(t_eval), len(self.x)))
        j = 0
        model = self.model
        # A WOB change can free a stuck bit at once.
        if self.mode == STICK and abs(reaction_torque(self.x, model)) > model.static_torque(wob):
            self.mode = SLIP_POS if reaction_torque(self.x, model) > 0 else SLIP_NEG
        guard = 0
        while self.t < t_end:
            guard += 1
            if guard > 10_000:
                raise IntegrationError(f"reference: too many events before t = {t_end} s")
            mode = self.mode

            def f(t, y, mode=mode):
                return rhs(t, y, u(t, y), wob, mode, model)

            sol = solve_ivp(
                f,
                (self.t, t_end),
                self.x,
                method=self.method,
                rtol=self.rtol,
                atol=self.atol,
                events=self._events(mode, wob),
                dense_output=t_eval is not None,
            )
            if sol.status < 0:
                raise IntegrationError(f"reference: solve_ivp failed: {sol.message}")
            self.n_rhs += sol.nfev
            hit = [i for i, te in enumerate(sol.t_events) if len(te)]
            seg_end = sol.t_events[hit[0]][0] if (sol.status == 1 and hit) else t_end
            if samples is not None:
                j0 = j
                while j < len(t_eval) and t_eval[j] <= seg_end:
                    j += 1
                if j > j0:
                    samples[j0:j] = sol.sol(t_eval[j0:j]).T
                    if mode == STICK:
                        samples[j0:j, -1] = 0.0
            if sol.status == 1 and hit:
                te = seg_end
                x = np.array(sol.y_events[hit[0]][0])
                x[-1] = 0.0
                self.n_events += 1
                tr = reaction_torque(x, model)
                if mode != STICK and abs(tr) <= model.static_torque(wob):
                    self.mode = STICK
                else:
                    self.mode = SLIP_POS if tr >= 0.0 else SLIP_NEG
                self.t, self.x = float(te), x
                if not math.isfinite(te) or te <= sol.t[0] and guard > 2 and mode == self.mode:
                    raise IntegrationError(f"reference: event chatter at t = {te}")
            else:
                self.t, self.x = float(t_end), sol.y[:, -1].copy()
                if self.mode == STICK:
                    self.x[-1] = 0.0
        if samples is not None and j < len(t_eval):
            samples[j:] = self.x
        return samples
