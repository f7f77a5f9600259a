"""The distributed-string plant as a transport-free object: held inputs in, samples out.

Mirrors :class:`drillstring_sim.plant.Plant` (``set_torque``, ``set_wob``,
``advance(t_end)``, ``sample()``, ``counters()``) so a plant node or the offline simulator can
hold either model. The joints it publishes are the top drive, the configured probe depths
and the bit (:attr:`DistributedString.joint_names`), and its sample carries the surface
torque (the torque in the pipe just below the top drive, what a torque sub and the
Z-Torque law read).

Effort per joint (what ``joint_states`` carries): the drive torque on the top drive, the rock
torque on the bit (as the 4-disk plant), and at a probe the torque the pipe carries there
(that of the element the probe lies in; the element below for a probe on a node). A probe at
depth 0 is thus a torque sub: its effort is the surface torque.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from drillstring_common.checks import finite, non_negative
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_sim.physics.distributed import DistributedStepper
from drillstring_sim.physics.model import MODE_NAMES
from drillstring_sim.wells.config import DistributedPlantConfig


@dataclass(frozen=True)
class DistributedSample:
    """The plant's outputs at one instant.

    Attributes
    ----------
    t : float, s
    position, velocity : tuple of float, rad and rad/s, one per joint (top drive first,
        then the probes in depth order, the bit last)
    joint_names : tuple of str
    effort : tuple of float, N·m, one per joint: drive torque, pipe torque at each probe,
        rock torque on the bit
    drive_torque : float, N·m     torque the drive applies to the top drive
    surface_torque : float, N·m   torque in the pipe just below the top drive
    bit_torque : float, N·m       rock torque on the bit (0 off bottom)
    wob : float, N
    mode : int                    bit STICK / SLIP_POS / SLIP_NEG
    """

    t: float
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    joint_names: tuple[str, ...]
    effort: tuple[float, ...]
    drive_torque: float
    surface_torque: float
    bit_torque: float
    wob: float
    mode: int

    @property
    def mode_name(self) -> str:
        return MODE_NAMES[self.mode]

    @property
    def top_drive_speed(self) -> float:
        return self.velocity[0]

    @property
    def bit_speed(self) -> float:
        return self.velocity[-1]

    def measurement(self) -> Measurement:
        """The controller's view: top drive as the table, the bit as the bit, and the
        surface torque (what a probe at 0 m, the torque sub, reads: the same float)."""
        return Measurement(self.position[0], self.position[-1], self.velocity[0],
                           self.velocity[-1], self.surface_torque)


class Profile(NamedTuple):
    """The string along its length at one instant (for depth-time pictures).

    Attributes
    ----------
    depth : (N+1,) m, node depths
    angle : (N+1,) rad
    speed : (N+1,) rad/s
    torque : (N,) N·m, torque in each element (at the element middles ``mid``)
    mid : (N,) m
    """

    depth: np.ndarray
    angle: np.ndarray
    speed: np.ndarray
    torque: np.ndarray
    mid: np.ndarray


def at_depths(v: np.ndarray, i: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Node values ``v`` (nodes on the last axis: one run ``(N+1,)`` or lanes
    ``(L, N+1)``) at the depths of :meth:`StringMesh.interpolation`'s ``(i, w)``: linear
    along the chain, ``(1 − w) v[i] + w v[i + 1]``; shape ``(J,)`` or ``(L, J)``."""
    return (1.0 - w) * v[..., i] + w * v[..., i + 1]


class DistributedPlantCore:
    """Distributed drill string with a held drive torque and weight on bit.

    Parameters
    ----------
    cfg : DistributedPlantConfig
    x0 : sequence of float, optional
        Initial state ``(φ_0..φ_N, ω_0..ω_N)``, at rest by default.
    t0 : float, s
    """

    def __init__(self, cfg: DistributedPlantConfig, x0: Sequence[float] | None = None,
                 t0: float = 0.0) -> None:
        if not isinstance(cfg, DistributedPlantConfig):
            raise ParameterError(f"cfg = {cfg!r}: must be a DistributedPlantConfig")
        self.cfg = cfg
        self.mesh = cfg.mesh
        self.torque = cfg.initial_torque
        self.wob = cfg.wob
        self.stepper = DistributedStepper(self.mesh, x0, t0=t0, max_step=cfg.physics_step)
        st = cfg.string
        self.joint_names = st.joint_names
        self._ji, self._jw = self.mesh.interpolation(st.joint_depths)
        # element carrying each probe's torque: the one the depth lies in (below, on a node)
        probe_depths = np.array([d for _, d in st.probes])
        self._pe = np.clip(np.searchsorted(self.mesh.node_depth, probe_depths, side="right") - 1,
                           0, self.mesh.cells - 1)

    @property
    def t(self) -> float:
        return self.stepper.t

    @property
    def state(self) -> np.ndarray:
        return self.stepper.x

    @property
    def mode(self) -> int:
        """Bit STICK / SLIP_POS / SLIP_NEG now."""
        return self.stepper.bit_mode

    def set_torque(self, u: float) -> None:
        """Hold drive torque ``u`` (N·m) from now on."""
        self.torque = finite("drive_torque", u)

    def set_wob(self, wob: float) -> None:
        """Weight on bit ``wob`` (N) from now on; 0 lifts the bit off bottom."""
        self.wob = non_negative("wob", wob)

    def advance(self, t_end: float) -> None:
        """Integrate to ``t_end`` (s) with the held torque and WOB."""
        if t_end < self.stepper.t:
            raise ParameterError(f"t_end = {t_end!r} s is before the plant's time {self.t!r} s")
        self.stepper.advance(t_end, self.torque, self.wob)

    def _at_joints(self, v: np.ndarray) -> tuple[float, ...]:
        return tuple(float(a) for a in at_depths(v, self._ji, self._jw))

    def sample(self) -> DistributedSample:
        s = self.stepper
        bit = s.bit_torque if self.wob > 0.0 else 0.0
        e = self._pe
        pipe = self.mesh.stiffness[e] * (s.phi[e] - s.phi[e + 1])
        return DistributedSample(
            t=s.t,
            position=self._at_joints(s.phi),
            velocity=self._at_joints(s.omega),
            joint_names=self.joint_names,
            effort=(self.torque, *(float(v) for v in pipe), bit),
            drive_torque=self.torque,
            surface_torque=s.surface_torque,
            bit_torque=bit,
            wob=self.wob,
            mode=s.bit_mode,
        )

    def measurement(self) -> Measurement:
        """What a controller sees now (:meth:`DistributedSample.measurement`)."""
        return self.sample().measurement()

    def describe(self) -> dict[str, object]:
        """The model's settings for a result's ``meta``."""
        return {"string_model": "distributed", "cells": self.mesh.cells}

    def profile(self) -> Profile:
        """Angle, speed and torque along the string now (copies)."""
        s, m = self.stepper, self.mesh
        torque = m.stiffness * (s.phi[:-1] - s.phi[1:])
        mid = 0.5 * (m.node_depth[:-1] + m.node_depth[1:])
        return Profile(m.node_depth.copy(), s.phi.copy(), s.omega.copy(), torque, mid)

    def counters(self) -> dict[str, int]:
        s = self.stepper
        return {
            "n_steps": s.n_steps,
            "n_substeps": s.n_substeps,
            "n_bit_sticks": s.n_bit_sticks,
            "n_bit_slips": s.n_bit_slips,
            "n_stuck_nodes": int(s.stuck.sum()),
        }
