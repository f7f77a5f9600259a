"""Offline runs: ``simulate(scenario) -> SimResult``, faster than real time.

The run is driven on an integer-nanosecond timeline so that samples land on
exact multiples of the publish period, as the live plant stamps them. The
same :class:`~drillstring_sim.plant_core.PlantCore` steps the live plant node,
so a lockstep rig run reproduces a sampled offline run.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drillstring_control.base import Controller, Measurement
from drillstring_sim.errors import ConfigError
from drillstring_sim.physics.stepper import TorqueInput
from drillstring_sim.plant_core import PlantCore
from drillstring_sim.result import SimResult
from drillstring_sim.scenario import Scenario
from drillstring_sim.timebase import ns_to_s, ns_to_s_array, s_to_ns


def _grid(period_ns: int, end_ns: int) -> range:
    return range(0, end_ns + 1, period_ns)


def _breakpoints(sc: Scenario, end_ns: int, pub_ns: int, ctrl_ns: int) -> list[int]:
    pts = set(_grid(pub_ns, end_ns))
    if sc.control_mode == "sampled":
        pts.update(_grid(ctrl_ns, end_ns))
    pts.update(s_to_ns(t) for t, _ in sc.wob_schedule if s_to_ns(t) <= end_ns)
    if sc.control_mode == "continuous":
        pts.update(
            s_to_ns(t) for t in sc.controller.breakpoints() if 0.0 <= t <= ns_to_s(end_ns)
        )
    return sorted(pts)


def continuous_law(ctrl: Controller, t_start: float) -> TorqueInput:
    """``u(t, x)`` of a controller on an interval starting at ``t_start`` (s)."""
    f = ctrl.on_interval(t_start)

    def law(t: float, x: Sequence[float]) -> float:
        return f(t, Measurement.from_state(x))

    return law


def simulate(sc: Scenario, x0: Sequence[float] | None = None) -> SimResult:
    """Run a scenario from rest (or from ``x0``) and sample it on the publish grid.

    Parameters
    ----------
    sc : Scenario
    x0 : sequence of float, optional
        Initial state (rad, rad/s), default all zero (the paper's "start at rest").

    Returns
    -------
    SimResult
        Samples at ``t = k · publish_period`` for ``k = 0 .. duration/publish_period``.
    """
    pub_ns = s_to_ns(sc.plant.publish_period)
    ctrl_ns = s_to_ns(sc.control_period)
    end_ns = s_to_ns(sc.duration)
    if pub_ns <= 0 or ctrl_ns <= 0:
        raise ConfigError("publish_period and control_period must be at least 1 ns")
    if end_ns % pub_ns:
        raise ConfigError(
            f"duration = {sc.duration!r} s is not a whole number of publish periods "
            f"({sc.plant.publish_period!r} s)"
        )
    plant = PlantCore(sc.plant, x0=x0)
    ctrl = sc.controller
    wob_steps = {s_to_ns(t): w for t, w in sc.wob_schedule}
    n = end_ns // pub_ns + 1
    nd = plant.model.n
    pos = np.empty((n, nd))
    vel = np.empty((n, nd))
    cmd = np.empty(n)
    drive = np.empty(n)
    tb = np.empty(n)
    wob = np.empty(n)
    mode = np.empty(n, dtype=np.int8)
    continuous = sc.control_mode == "continuous"
    law = None
    held = plant.torque
    k = 0
    pts = _breakpoints(sc, end_ns, pub_ns, ctrl_ns)
    for i, t_ns in enumerate(pts):
        t = ns_to_s(t_ns)
        if t_ns in wob_steps:
            plant.set_wob(wob_steps[t_ns])
        x = plant.state
        before = held
        if continuous:
            law = continuous_law(ctrl, t)
            held = law(t, x)
        elif t_ns % ctrl_ns == 0:
            held = ctrl.update(t, sc.control_period, Measurement.from_state(x))
            plant.set_torque(held)
        if t_ns % pub_ns == 0:
            s = plant.sample()
            pos[k] = s.position
            vel[k] = s.velocity
            cmd[k] = held
            drive[k] = held if continuous else before
            tb[k] = s.bit_torque
            wob[k] = s.wob
            mode[k] = s.mode
            k += 1
        if i + 1 < len(pts):
            plant.advance(ns_to_s(pts[i + 1]), law)
    counters = plant.counters()
    return SimResult(
        t=ns_to_s_array(np.arange(n, dtype=np.int64) * pub_ns),
        position=pos,
        velocity=vel,
        table_torque=cmd,
        bit_torque=tb,
        wob=wob,
        mode=mode,
        disk_names=sc.plant.chain.disk_names,
        vd=getattr(ctrl, "vd", None),
        meta={
            "scenario": sc.name,
            "control_mode": sc.control_mode,
            "control_period": sc.control_period,
            "physics_step": sc.plant.physics_step,
            "publish_period": sc.plant.publish_period,
            "integrator": sc.plant.integrator,
            "friction_law": sc.plant.friction_law,
            **counters,
        },
        drive_torque=drive,
    )
