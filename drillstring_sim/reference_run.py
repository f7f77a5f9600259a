"""A scenario run closed-loop on the reference path (``solve_ivp``), to check the stepper against.

The driver, not the physics: :class:`~drillstring_sim.physics.reference.ReferenceIntegrator`
integrates the model; this module feeds it the scenario's controller (a fresh law per run), its
WOB schedule and its control mode, the way :func:`~drillstring_sim.simulate.simulate` feeds the
fixed-step stepper.
"""

from __future__ import annotations

import itertools

import numpy as np

from drillstring_common.measurement import Measurement
from drillstring_common.timebase import ns_to_s, ns_to_s_array, s_to_ns
from drillstring_sim.physics.reference import ReferenceIntegrator


def reference_run(
    scenario, *, method: str = "DOP853", rtol: float = 1e-11, atol: float = 1e-11
) -> tuple[np.ndarray, np.ndarray]:
    """Run a :class:`~drillstring_sim.scenario.Scenario` on the reference path.

    Continuous control integrates across whole intervals between breakpoints
    (controller switches, WOB steps) and samples dense output on the publish grid;
    sampled control restarts at each control sample with the held command.

    Returns
    -------
    t : (n,) array, s      the publish grid
    x : (n, 2N) array      states there
    """
    sc = scenario
    model = sc.plant.model()
    pub = s_to_ns(sc.plant.publish_period)
    end = s_to_ns(sc.duration)
    grid_ns = np.arange(0, end + 1, pub, dtype=np.int64)
    t_grid = ns_to_s_array(grid_ns)
    ref = ReferenceIntegrator(
        model, [0.0] * (2 * model.n), wob=sc.plant.wob, method=method, rtol=rtol, atol=atol
    )
    x = np.empty((len(t_grid), 2 * model.n))
    x[0] = ref.x
    ctrl = sc.controller.build()  # fresh: no state from another run
    wob_steps = [s_to_ns(t) for t, _ in sc.wob_schedule]
    if sc.control_mode == "continuous":
        brk = sorted({s_to_ns(t) for t in ctrl.breakpoints() if 0 <= t <= sc.duration}
                     | {t for t in wob_steps if t <= end} | {0, end})
        for a, b in itertools.pairwise(brk):
            ta, tb = ns_to_s(a), ns_to_s(b)
            f = ctrl.on_interval(ta)
            sel = (grid_ns > a) & (grid_ns <= b)
            x[sel] = ref.advance(
                tb, lambda t, y, f=f: f(t, Measurement.from_state(y)), sc.wob_at(ta), t_grid[sel]
            )
        return t_grid, x
    ctl = s_to_ns(sc.control_period)
    brk = sorted(set(range(0, end + 1, ctl)) | set(grid_ns.tolist())
                 | {t for t in wob_steps if t <= end})
    u = sc.plant.initial_torque
    k = 1
    for a, b in itertools.pairwise(brk):
        ta = ns_to_s(a)
        if a % ctl == 0:
            u = ctrl.update(ta, sc.control_period, Measurement.from_state(ref.x))
        ref.advance(ns_to_s(b), lambda t, y, u=u: u, sc.wob_at(ta))
        if b % pub == 0:
            x[k] = ref.x
            k += 1
    return t_grid, x
