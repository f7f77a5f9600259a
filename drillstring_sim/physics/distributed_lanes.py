"""Many runs of one distributed string stepped together: lanes of the same sub-step.

A :class:`DistributedLanes` holds L independent runs (lanes) of one
:class:`~drillstring_sim.physics.distributed_mesh.StringMesh`, each with its own state, bit
mode, weight on bit and held drive torque. Every sub-step is the single run's own
:class:`~drillstring_sim.physics.distributed.SubstepKernel` over ``(L, n)`` arrays, with the
nominal step split and the sub-step count of :class:`DistributedStepper`
(:func:`~drillstring_sim.physics.distributed.split_interval`,
:meth:`StringMesh.substeps`) and the same per-node factors
(:func:`~drillstring_sim.physics.distributed.substep_ops`). The scheme decides stick and slip
of every node each sub-step without events, so there is no event path: each lane goes
through the floating-point operations of a single run of its point, in the same order.

The rock-bit law takes ``math.exp`` of each lane's float (:data:`EXP_PER_LANE`), as the
single run does: numpy's vectorised ``exp`` differs from it in the last bit for some
arguments (``drillstring_sim.physics.friction``), and stick-slip amplifies such a difference
over a long run (up to 2.5 % of a figure, steady-state error or peak torque, in a 6 x 6
Well B map of 30 s runs). It costs one Python call per
lane per sub-step, about 1 % of the sub-step of a 890-element string. (The wall's Stribeck
law is numpy's ``exp`` over the nodes in both.) So a lane equals a single run
(``DistributedStepper.advance`` over the same intervals with the same held inputs) bit for
bit.

Lanes take a held drive torque only (no prescribed top-drive speed, no torque ramp: the
observer's inputs) and keep the bit's mode and stick/slip counters, not the rock torque.
"""

from __future__ import annotations

import math

import numpy as np

from drillstring_common.checks import positive
from drillstring_common.errors import IntegrationError, ParameterError
from drillstring_sim.physics.distributed import (
    SLIP_NEG,
    SLIP_POS,
    STICK,
    SubstepKernel,
    SubstepOps,
    node_damping,
    split_interval,
    substep_ops,
    wall_ratio,
)
from drillstring_sim.physics.distributed_mesh import StringMesh

__all__ = ["EXP_PER_LANE", "DistributedLanes"]


class _ExpPerLane:
    """The elementary functions of the rock-bit law over lanes (its ``xp``): ``math.exp``
    of each lane's float, the single run's function."""

    @staticmethod
    def exp(v: np.ndarray) -> np.ndarray:
        return np.array([math.exp(a) for a in v.tolist()])


#: ``xp`` of the rock-bit law in lanes (see the module docstring).
EXP_PER_LANE = _ExpPerLane()


class DistributedLanes:
    """L lanes of the distributed string from rest, stepped together.

    Parameters
    ----------
    mesh : StringMesh
    wob : (L,) array, N
        Weight on bit of each lane, constant over the run (finite, >= 0; 0 is off bottom).
    t0 : float, s
    max_step : float, s
        Nominal step (the plant's physics step), as :class:`DistributedStepper`.

    Attributes
    ----------
    t : float, s
    phi, omega : (L, N+1) arrays, rad and rad/s (views of the state; do not write)
    bit_mode : (L,) int8 array, STICK / SLIP_POS / SLIP_NEG
    status : "running" or "failed"
    n_steps, n_substeps : int (each one for all lanes)
    n_bit_sticks, n_bit_slips : (L,) int64 arrays
    """

    def __init__(self, mesh: StringMesh, *, wob, t0: float = 0.0,
                 max_step: float = 1e-3) -> None:
        if not isinstance(mesh, StringMesh):
            raise ParameterError(f"mesh = {mesh!r}: must be a StringMesh")
        wob = np.array(wob, dtype=float)
        if wob.ndim != 1 or wob.size < 1 or not np.all(np.isfinite(wob) & (wob >= 0.0)):
            raise ParameterError(f"wob = {wob!r}: need one finite WOB >= 0 (N) per lane, "
                                 "at least one lane")
        self.mesh = mesh
        self.max_step = positive("max_step", max_step)
        self.lanes = lanes = wob.size
        n = mesh.n_nodes
        self.wob = wob
        self._ts = mesh.string.bit.static_torque(wob)
        self._on_bottom = bool(np.any(wob > 0.0))
        self.t = float(t0)
        self.status = "running"
        self.n_steps = self.n_substeps = 0
        self.bit_mode = np.full(lanes, STICK, dtype=np.int8)  # at rest: stuck
        self.n_bit_sticks = np.zeros(lanes, dtype=np.int64)
        self.n_bit_slips = np.zeros(lanes, dtype=np.int64)
        self._c = node_damping(mesh)
        self._ratio = wall_ratio(mesh)
        self._ops: dict[float, SubstepOps] = {}
        self._phi = np.zeros((lanes, n))
        self._omega = np.zeros((lanes, n))
        self.phi, self.omega = self._phi, self._omega
        self._kernel = SubstepKernel(mesh, self._phi, self._omega)

    @property
    def x(self) -> np.ndarray:
        """States ``(φ_0..φ_N, ω_0..ω_N)`` per lane, (L, 2(N+1)) (a copy)."""
        return np.concatenate([self._phi, self._omega], axis=1)

    def surface_torque(self) -> np.ndarray:
        """Torque just below the top drive ``k_0 (φ_0 − φ_1)`` of each lane, (L,) N·m."""
        return self.mesh.stiffness[0] * (self._phi[:, 0] - self._phi[:, 1])

    def advance(self, t_end: float, u) -> None:
        """Integrate every lane from ``self.t`` to ``t_end`` with the drive torque held.

        Parameters
        ----------
        t_end : float, s
            ``>= self.t``; equal does nothing.
        u : float or (L,) array, N·m
            Drive torque of each lane over the interval (finite).
        """
        span = t_end - self.t
        if not span >= 0.0:
            raise ParameterError(
                f"t_end = {t_end!r} s is before the lanes' time {self.t!r} s: time only advances"
            )
        u = np.asarray(u, dtype=float)
        if u.shape not in ((), (self.lanes,)) or not np.isfinite(u).all():
            raise ParameterError(f"u has shape {u.shape}: need a finite torque (N·m), one or "
                                 f"one per lane ({self.lanes})")
        if span == 0.0:
            return
        nb, h = split_interval(span, self.max_step)
        n_sub = self.mesh.substeps(h)
        o = self._ops.get(h / n_sub)
        if o is None:
            o = self._ops[h / n_sub] = substep_ops(self.mesh, self._c, self._ratio, h / n_sub)
        t0 = self.t
        kernel, mask = self._kernel, self._kernel.mask
        for i in range(nb):
            for _ in range(n_sub):
                kernel(o, u, self.wob, self._ts, self._on_bottom, EXP_PER_LANE)
                self._bookkeeping(~mask[:, -1])
            self.n_steps += 1
            self.t = t0 + (i + 1) * h if i + 1 < nb else t_end
        self.n_substeps += nb * n_sub
        if not np.isfinite(self._omega.sum() + self._phi.sum()):
            self.status = "failed"
            bad = np.flatnonzero(~(np.isfinite(self._phi).all(axis=1)
                                   & np.isfinite(self._omega).all(axis=1)))
            raise IntegrationError(
                f"state became non-finite at t = {self.t:.9g} s in lane(s) {bad.tolist()}")

    def _bookkeeping(self, stuck: np.ndarray) -> None:
        """Bit modes and transitions after a sub-step (as DistributedStepper's)."""
        was_stuck = self.bit_mode == STICK
        self.n_bit_sticks += stuck & ~was_stuck
        self.n_bit_slips += ~stuck & was_stuck
        self.bit_mode = np.where(stuck, STICK, np.where(self._omega[:, -1] < 0.0, SLIP_NEG,
                                                        SLIP_POS)).astype(np.int8)
