"""Offline runs: ``simulate(scenario) -> SimResult``, faster than real time.

The run is driven on an integer-nanosecond timeline so that samples land on
exact multiples of the publish period, as the live plant stamps them. The
same plant (either string model, :func:`drillstring_sim.plant_models.make_plant`)
steps the live plant node, so a lockstep rig run reproduces a sampled offline run.

Continuous control hands the plant whole intervals between real breakpoints
(controller switches, WOB steps) together with the publish grid inside them
(:meth:`Plant.advance_grid`), so a multi-step integrator (``expo``) can cross
many publish periods per step (the 4-disk chain only). Sampled control steps from one
breakpoint (control sample, publish time, WOB step) to the next through the
:class:`~drillstring_sim.plant_models.PlantModel` interface, exactly as the live plant does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from drillstring_common.errors import ConfigError
from drillstring_common.measurement import Measurement
from drillstring_common.timebase import ns_to_s, ns_to_s_array, s_to_ns
from drillstring_control.base import Controller
from drillstring_sim.physics.model import bit_torques
from drillstring_sim.physics.stepper import AffineTorque, GridSamples, TorqueInput
from drillstring_sim.plant import Plant
from drillstring_sim.plant_models import PlantModel, make_plant
from drillstring_sim.result import SimResult
from drillstring_sim.scenario import Scenario


def _grid(period_ns: int, end_ns: int) -> range:
    return range(0, end_ns + 1, period_ns)


def _breakpoints(sc: Scenario, end_ns: int, pub_ns: int, ctrl_ns: int) -> list[int]:
    """Times (ns) where the inputs may change: the interval ends of the run."""
    pts = {0, end_ns}
    pts.update(s_to_ns(t) for t, _ in sc.wob_schedule if s_to_ns(t) <= end_ns)
    if sc.control_mode == "sampled":
        pts.update(_grid(pub_ns, end_ns))
        pts.update(_grid(ctrl_ns, end_ns))
    else:
        pts.update(
            s_to_ns(t) for t in sc.controller.breakpoints() if 0.0 <= t <= ns_to_s(end_ns)
        )
    return sorted(pts)


def continuous_law(ctrl: Controller, t_start: float, n_disks: int | None = None) -> TorqueInput:
    """``u(t, x)`` of a controller on an interval starting at ``t_start`` (s).

    With ``n_disks`` given and a controller that reports an affine law there, that
    :class:`AffineTorque` is returned (which the ``expo`` integrator can use); otherwise
    the law wrapped around :meth:`Controller.on_interval`.
    """
    if n_disks is not None:
        affine = ctrl.affine_law(t_start, n_disks)
        if affine is not None:
            return affine
    f = ctrl.on_interval(t_start)

    def law(t: float, x: Sequence[float]) -> float:
        return f(t, Measurement.from_state(x))

    return law


class _Record:
    """The result arrays, filled by publish-grid index."""

    def __init__(self, n: int, n_states: int) -> None:
        self.x = np.empty((n, n_states))
        self.cmd = np.empty(n)
        self.drive = np.empty(n)
        self.wob = np.empty(n)
        self.mode = np.empty(n, dtype=np.int8)
        self.tb = np.empty(n)
        self.effort: np.ndarray | None = None  # joint_states effort (sampled runs)

    def point(self, k: int, x: Sequence[float], mode: int, wob: float, cmd: float,
              drive: float) -> None:
        self.x[k] = x
        self.mode[k] = mode
        self.wob[k] = wob
        self.cmd[k] = cmd
        self.drive[k] = drive


def _torques(law: TorqueInput, x: np.ndarray, k0: int, pub_ns: int) -> np.ndarray:
    """The law's torque at samples ``k0, k0+1, ...`` of the publish grid, N·m (one matrix
    product for an affine law)."""
    if isinstance(law, AffineTorque):
        if not law.gain:
            return np.full(len(x), law.offset)
        return x @ np.asarray(law.gain) + law.offset
    t = ns_to_s_array(np.arange(k0, k0 + len(x), dtype=np.int64) * pub_ns)
    return np.array([law(float(tt), xx) for tt, xx in zip(t, x.tolist())])


def _run_continuous(sc: Scenario, plant: Plant, rec: _Record, pts: list[int],
                    pub_ns: int, progress: Callable[[float], None]) -> None:
    ctrl = sc.controller.build()  # fresh: no state from another run
    nd = plant.model.n
    wob_steps = {s_to_ns(t): w for t, w in sc.wob_schedule}
    for i, a in enumerate(pts):
        t = ns_to_s(a)
        progress(t)
        if a in wob_steps:
            plant.set_wob(wob_steps[a])
        law = continuous_law(ctrl, t, nd)
        if a % pub_ns == 0:
            u = law(t, plant.state)
            rec.point(a // pub_ns, plant.state, plant.stepper.mode, plant.wob, u, u)
        if i + 1 < len(pts):
            _interval(plant, a, pts[i + 1], pub_ns, law, rec)


def _interval(plant: Plant, a: int, b: int, pub_ns: int, law: TorqueInput,
              rec: _Record) -> None:
    """Advance from ``a`` to ``b`` (ns), recording the publish times strictly inside."""
    first, last = a // pub_ns + 1, (b - 1) // pub_ns
    if first > last:
        plant.advance(ns_to_s(b), law)
        return
    pos = a
    if a % pub_ns:  # off-grid start: reach the first publish time on its own
        _grid_run(plant, first * pub_ns, 1, law, rec, first, 1, pub_ns)
        pos = first * pub_ns
    stop = b if b % pub_ns == 0 else last * pub_ns
    if stop > pos:
        n = (stop - pos) // pub_ns
        # The state at b itself is recorded as the start of the next interval.
        _grid_run(plant, stop, n, law, rec, pos // pub_ns + 1, n - 1 if stop == b else n, pub_ns)
    if stop < b:
        plant.advance(ns_to_s(b), law)


def _grid_run(plant: Plant, stop: int, n: int, law: TorqueInput, rec: _Record, k0: int,
              keep: int, pub_ns: int) -> None:
    """Advance to ``stop`` (ns) writing ``n`` publish-grid samples from index ``k0`` straight
    into the record; the torques and WOB of the first ``keep`` of them too."""
    plant.advance_grid(ns_to_s(stop), n, law, GridSamples(rec.x[k0 : k0 + n],
                                                         rec.mode[k0 : k0 + n]))
    k1 = k0 + keep
    if keep:
        rec.wob[k0:k1] = plant.wob
        u = _torques(law, rec.x[k0:k1], k0, pub_ns)
        rec.cmd[k0:k1] = u
        rec.drive[k0:k1] = u


def _run_sampled(sc: Scenario, plant: PlantModel, rec: _Record, pts: list[int], pub_ns: int,
                 ctrl_ns: int, progress: Callable[[float], None]) -> None:
    ctrl = sc.controller.build()  # fresh: no state from another run
    wob_steps = {s_to_ns(t): w for t, w in sc.wob_schedule}
    held = plant.torque
    rec.effort = np.empty((len(rec.tb), len(plant.joint_names)))
    for i, a in enumerate(pts):
        t = ns_to_s(a)
        progress(t)
        if a in wob_steps:
            plant.set_wob(wob_steps[a])
        before = held
        # the sample the plant node publishes, before the command computed from it: a
        # lockstep rig matches it float for float
        s = plant.sample() if a % pub_ns == 0 else None
        if a % ctrl_ns == 0:
            # what the controller node reads from joint_states (torque sub included)
            held = ctrl.update(t, sc.control_period, plant.measurement())
            plant.set_torque(held)
        if s is not None:
            k = a // pub_ns
            rec.point(k, (*s.position, *s.velocity), s.mode, s.wob, held, before)
            rec.tb[k] = s.bit_torque
            rec.effort[k] = s.effort
        if i + 1 < len(pts):
            plant.advance(ns_to_s(pts[i + 1]))


def _no_progress(t: float) -> None:
    pass


def simulate(sc: Scenario, x0: Sequence[float] | None = None, *,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Run a scenario from rest (or from ``x0``) and sample it on the publish grid.

    Parameters
    ----------
    sc : Scenario
    x0 : sequence of float, optional
        Initial state (rad, rad/s), default all zero (the paper's "start at rest").
    progress : callable, optional
        ``progress(t)`` with the sim time reached (s) at every boundary of the intervals the
        run is cut into (in sampled mode every control sample; in continuous mode only the
        controller switches and WOB steps), the end included.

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
    plant = make_plant(sc.plant, x0=x0)
    nd = len(plant.joint_names)
    n = end_ns // pub_ns + 1
    rec = _Record(n, 2 * nd)
    pts = _breakpoints(sc, end_ns, pub_ns, ctrl_ns)
    progress = progress or _no_progress
    if sc.control_mode == "continuous":
        _run_continuous(sc, plant, rec, pts, pub_ns, progress)
        rec.tb[:] = bit_torques(rec.x, rec.wob, rec.mode, plant.model)
    else:
        _run_sampled(sc, plant, rec, pts, pub_ns, ctrl_ns, progress)
    counters = plant.counters()
    return SimResult(
        t=ns_to_s_array(np.arange(n, dtype=np.int64) * pub_ns),
        position=rec.x[:, :nd].copy(),
        velocity=rec.x[:, nd:].copy(),
        table_torque=rec.cmd,
        bit_torque=rec.tb,
        wob=rec.wob,
        mode=rec.mode,
        disk_names=plant.joint_names,
        vd=sc.controller.reference,
        meta={
            "scenario": sc.name,
            "control_mode": sc.control_mode,
            "control_period": sc.control_period,
            "physics_step": sc.plant.physics_step,
            "publish_period": sc.plant.publish_period,
            **plant.describe(),
            **counters,
        },
        drive_torque=rec.drive,
        effort=rec.effort,
    )
