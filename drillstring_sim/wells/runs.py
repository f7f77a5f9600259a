"""Offline runs of the distributed plant under a sampled drive law; results as data.

A *drive* is any ``drive(t, sample) -> torque`` (N·m) called at every control instant
``t_k = k · period`` with the plant's sample there; the torque is held until the next
instant (the live rig's sampled control). :func:`controller_drive` adapts a
:mod:`drillstring_control` law (``pd``, ``softspeed``, ``ztorque``, ...) to that shape.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from drillstring_common.checks import positive
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_control.base import Controller
from drillstring_sim.wells.plant import DistributedPlantCore, DistributedSample

#: ``drive(t, sample) -> torque`` N·m, called at each control instant.
Drive = Callable[[float, DistributedSample], float]


@dataclass(frozen=True)
class WellRun:
    """Time histories of a distributed-plant run on the control grid.

    Attributes
    ----------
    t : (n,) s
    joint_names : tuple of str (top drive, probes, bit)
    position, velocity : (n, J) rad, rad/s at the joints
    drive_torque : (n,) N·m, the drive's command from ``t`` on
    surface_torque : (n,) N·m, torque in the pipe just below the top drive
    bit_torque : (n,) N·m
    wob : (n,) N
    mode : (n,) int8, bit mode
    depth, mid : (N+1,), (N,) m, node and element depths of the profiles
    profile_t : (m,) s, times of the profiles (empty if none were taken)
    profile_speed : (m, N+1) rad/s;  profile_torque : (m, N) N·m
    meta : dict
    """

    t: np.ndarray
    joint_names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    drive_torque: np.ndarray
    surface_torque: np.ndarray
    bit_torque: np.ndarray
    wob: np.ndarray
    mode: np.ndarray
    depth: np.ndarray
    mid: np.ndarray
    profile_t: np.ndarray
    profile_speed: np.ndarray
    profile_torque: np.ndarray
    meta: dict = field(default_factory=dict)

    @property
    def top_drive_speed(self) -> np.ndarray:
        return self.velocity[:, 0]

    @property
    def bit_speed(self) -> np.ndarray:
        return self.velocity[:, -1]


def run_well(core: DistributedPlantCore, drive: Drive, duration: float, period: float = 0.01,
             *, wob_schedule: Sequence[tuple[float, float]] = (),
             profile_period: float = 0.0) -> WellRun:
    """Run ``core`` for ``duration`` s under ``drive`` sampled every ``period`` s.

    ``wob_schedule``: (t s, WOB N) steps applied at the first control instant at or after
    ``t``. ``profile_period`` > 0 records the speed and torque along the string every that
    many seconds (a multiple of ``period``) for depth-time pictures.
    """
    positive("duration", duration)
    positive("period", period)
    n = round(duration / period)
    if abs(n * period - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"duration = {duration!r} s is not a multiple of period {period!r} s")
    every = 0
    if profile_period:
        every = round(profile_period / period)
        if every < 1 or abs(every * period - profile_period) > 1e-9:
            raise ParameterError(f"profile_period = {profile_period!r} s: must be a multiple of "
                                 f"period {period!r} s")
    steps = sorted((float(a), float(b)) for a, b in wob_schedule)
    t0 = core.t
    nj = len(core.joint_names)
    pos, vel = np.empty((n + 1, nj)), np.empty((n + 1, nj))
    cols = {k: np.empty(n + 1) for k in ("t", "drive", "surf", "bit", "wob")}
    mode = np.empty(n + 1, dtype=np.int8)
    prof_t, prof_v, prof_tq = [], [], []
    for k in range(n + 1):
        t = t0 + k * period
        while steps and steps[0][0] <= t + 1e-12:
            core.set_wob(steps.pop(0)[1])
        s = core.sample()
        u = drive(t, s) if k < n else core.torque
        if not math.isfinite(u):
            raise ParameterError(f"drive returned {u!r} N·m at t = {t:.6g} s")
        core.set_torque(u)
        cols["t"][k], cols["drive"][k], cols["surf"][k] = t, u, s.surface_torque
        cols["bit"][k], cols["wob"][k], mode[k] = s.bit_torque, s.wob, s.mode
        pos[k], vel[k] = s.position, s.velocity
        if every and k % every == 0:
            p = core.profile()
            prof_t.append(t)
            prof_v.append(p.speed)
            prof_tq.append(p.torque)
        if k < n:
            core.advance(t0 + (k + 1) * period)
    m = core.mesh
    mid = 0.5 * (m.node_depth[:-1] + m.node_depth[1:])
    return WellRun(
        t=cols["t"], joint_names=core.joint_names, position=pos, velocity=vel,
        drive_torque=cols["drive"], surface_torque=cols["surf"], bit_torque=cols["bit"],
        wob=cols["wob"], mode=mode, depth=m.node_depth.copy(), mid=mid,
        profile_t=np.array(prof_t),
        profile_speed=np.array(prof_v) if prof_v else np.empty((0, m.n_nodes)),
        profile_torque=np.array(prof_tq) if prof_tq else np.empty((0, m.cells)),
        meta={"cells": m.cells, "physics_step": core.cfg.physics_step, "period": period,
              **core.counters()},
    )


def measurement(s: DistributedSample) -> Measurement:
    """The controller's view of a sample (:meth:`DistributedSample.measurement`)."""
    return s.measurement()


def controller_drive(controller: Controller, period: float) -> Drive:
    """A :class:`drillstring_control.base.Controller` as a sampled drive (``update`` every
    ``period`` s; its first call advances no state)."""
    last = [None]

    def drive(t: float, s: DistributedSample) -> float:
        dt = 0.0 if last[0] is None else t - last[0]
        last[0] = t
        return float(controller.update(t, dt, measurement(s)))

    positive("period", period)
    return drive


def torque_cycles(t: np.ndarray, torque: np.ndarray, up: float, down: float
                  ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """Maxima and minima of a torque oscillation, with hysteresis.

    A maximum is the largest value between an upward crossing of ``up`` and the next
    downward crossing of ``down`` (< ``up``); a minimum the smallest between that and the
    next upward crossing. Returns ``(maxima, minima)`` as lists of (t, value); an
    unfinished last half-cycle is left out.
    """
    if not down < up:
        raise ParameterError(f"down = {down!r} must be below up = {up!r}")
    maxima, minima = [], []
    state, best, best_t = None, 0.0, 0.0
    for ti, v in zip(t, torque):
        if state is None:
            if v > up:
                state, best, best_t = "hi", v, ti
        elif state == "hi":
            if v > best:
                best, best_t = v, ti
            if v < down:
                maxima.append((float(best_t), float(best)))
                state, best, best_t = "lo", v, ti
        else:
            if v < best:
                best, best_t = v, ti
            if v > up:
                minima.append((float(best_t), float(best)))
                state, best, best_t = "hi", v, ti
    return maxima, minima
