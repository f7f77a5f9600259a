"""Bit-speed observer from surface signals: the string model fed the measured surface wave.

No sensor sits at the bit of a field string; the rig sees the top-drive speed ``ω_s`` and
the torque ``τ_s`` in the pipe just below it (a torque sub). :class:`BitSpeedObserver`
turns those into an estimate of the bit speed with the distributed string model of
:mod:`drillstring_sim.physics.distributed`.

Design. A copy of the string (model, wall friction, rock law at the known WOB) runs
alongside the well. Its top is not the top drive but a *characteristic* boundary: the
measured pair defines the torsional wave going down the pipe, ``d = ½ (ω_s + τ_s / ζ)``
(ζ the top section's impedance), and the copy's top node is driven by a semi-infinite pipe
carrying exactly that wave: torque ``ζ (2 d − ω_0) = τ_s + ζ (ω_s − ω_0)`` on the copy's
top node. If the copy agrees with the well, this is just the measured torque; if it does
not, the error leaves the copy as an up-going wave through a boundary that does not reflect
it (the matched damper ζ). Driving the copy by the speed alone (a stiff top) or the torque
alone (a free top) makes its error dynamics those of a stick-slipping string, which never
settle; the characteristic boundary absorbs them. Both signals are used, and the drive, its
inertia and its controller need not be known.

The residual ``ζ (ω_0 − ω_s)`` (N·m: the up-going wave the copy makes that the well does not),
averaged over ``tau``, trims a scale ``θ`` on the copy's rock torque (the least-known part of
the model: bit coefficients, WOB at the bit); with the right model it stays 1.

The copy starts from the first sample: at rest if the top drive is still, else in steady
rotation at the measured speed with the twist that carries the measured torque down the
string against the sliding wall friction.

The class knows no transport and reads no clock: each :meth:`update` takes the sample's
time, so a node is a thin adapter (subscribe ``joint_states`` and the surface torque, call
``update``, publish ``bit_velocity_estimate``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from drillstring_common.checks import finite, non_negative, positive
from drillstring_common.errors import ParameterError
from drillstring_sim.physics.distributed import DistributedStepper
from drillstring_sim.physics.distributed_mesh import StringMesh
from drillstring_sim.physics.distributed_params import DistributedString, TopDrive


class BitEstimate(NamedTuple):
    """One estimate.

    Attributes
    ----------
    t : float, s
    bit_speed : float, rad/s
    bit_angle : float, rad (from the first sample's top-drive angle taken as 0)
    model_surface_speed : float, rad/s, the copy's top speed
    torque_residual : float, N·m, ``ζ (ω_0 − ω_s)`` low-passed over ``tau``
    rock_scale : float, the rock-torque trim θ
    """

    t: float
    bit_speed: float
    bit_angle: float
    model_surface_speed: float
    torque_residual: float
    rock_scale: float


class BitSpeedObserver:
    """Estimate the bit speed from surface speed and surface torque samples.

    Parameters
    ----------
    string : DistributedString
        The string model (a well preset's ``cfg.string``); its top drive is not used.
    cells : int, optional
        Elements of the copy's chain; default: the grid of ``cell_time``.
    cell_time : float, s, optional
        Build the copy's grid by travel time (default ``physics_step``: the leapfrog's
        exact step).
    physics_step : float, s
        Nominal step of the copy (each sample interval is split into steps of at most this).
    wob : float, N
        Weight on bit known at the surface (hook load); 0 off bottom. :meth:`set_wob`
        changes it.
    tau : float, s
        Time constant of the torque-residual average (default 3 travel times).
    adapt_gain : float, 1/s
        Rate of the rock-torque trim per unit of relative residual (0 switches it off).
    scale_limits : (float, float)
        Bounds of the trim θ.
    """

    def __init__(self, string: DistributedString, *, cells: int | None = None,
                 cell_time: float | None = None, physics_step: float = 1e-3, wob: float = 0.0,
                 tau: float | None = None, adapt_gain: float = 0.5,
                 scale_limits: tuple[float, float] = (0.25, 4.0)) -> None:
        if not isinstance(string, DistributedString):
            raise ParameterError(f"string = {string!r}: must be a DistributedString")
        self.physics_step = positive("physics_step", physics_step)
        self.impedance = string.sections[0].impedance
        # the copy's top: a node of (almost) no inertia of its own, held by the matched
        # damper ζ (implicit in the stepper: stable at any step) and driven by τ_s + ζ ω_s
        top = TopDrive(inertia=1e-9 * string.sections[0].inertia_per_length
                       * string.sections[0].length, damping=self.impedance)
        copy = replace(string, top_drive=top)
        if cells is not None and cell_time is not None:
            raise ParameterError("give cells or cell_time, not both")
        mesh = (StringMesh(copy, cells) if cells is not None else
                StringMesh.at_cell_time(copy, physics_step if cell_time is None else cell_time))
        self.mesh = mesh
        self.wob = non_negative("wob", wob)
        self.tau = positive("tau", 3.0 * mesh.string.travel_time if tau is None else tau)
        self.adapt_gain = non_negative("adapt_gain", adapt_gain)
        lo, hi = (positive("scale_limits[0]", scale_limits[0]),
                  positive("scale_limits[1]", scale_limits[1]))
        if not lo <= 1.0 <= hi:
            raise ParameterError(f"scale_limits = {scale_limits!r}: need low <= 1 <= high")
        self.scale_limits = (lo, hi)
        self.stepper: DistributedStepper | None = None
        self.estimate: BitEstimate | None = None
        self._last_drive = 0.0
        self.scale = 1.0
        self.residual = 0.0
        self.n_updates = 0

    def set_wob(self, wob: float) -> None:
        """Weight on bit (N) from the next update on."""
        self.wob = non_negative("wob", wob)

    def reset(self) -> None:
        """Forget the copy; the next sample starts it again."""
        self.stepper = None
        self.estimate = None
        self.scale, self.residual = 1.0, 0.0

    # ------------------------------------------------------------------ start-up
    def _start(self, t: float, speed: float, torque: float) -> None:
        m = self.mesh
        n = m.n_nodes
        x = np.zeros(2 * n)
        if speed != 0.0:
            # steady rotation: every node at `speed`, each element carrying the measured
            # torque less the sliding wall torque and viscous drag of the nodes above it
            st = m.string
            mu = st.wall.coefficient(abs(speed))
            ratio = mu / st.wall.mu_static if st.wall.mu_static > 0 else 0.0
            load = (ratio * m.wall_static * math.copysign(1.0, speed)
                    + st.damping_rate * m.string_mass * speed)
            tau_e = torque - np.cumsum(load[1:-1])
            tau_e = np.concatenate([[torque], tau_e])
            x[1:n] = -np.cumsum(tau_e / m.stiffness)
            x[n:] = speed
        self.stepper = DistributedStepper(m, x, t0=t, max_step=self.physics_step)
        self._last_drive = torque + self.impedance * speed

    # ------------------------------------------------------------------ the update
    def update(self, t: float, surface_speed: float, surface_torque: float) -> BitEstimate:
        """Take one sample (time s, top-drive speed rad/s, surface torque N·m) and return
        the estimate at ``t``. ``t`` equal to the last sample's returns the last estimate;
        an earlier ``t`` is an error."""
        t = finite("t", t)
        w = finite("surface_speed", surface_speed)
        q = finite("surface_torque", surface_torque)
        s = self.stepper
        if s is None:
            self._start(t, w, q)
            s = self.stepper
        elif t < s.t:
            raise ParameterError(f"t = {t!r} s is before the observer's time {s.t!r} s")
        elif t == s.t and self.estimate is not None:
            return self.estimate
        else:
            dt = t - s.t
            lo, hi = self.scale_limits
            drive = q + self.impedance * w  # 2 ζ d: the measured down-going wave
            s.advance(t, (self._last_drive, drive), self.wob * self.scale)
            # the up-going wave the copy makes and the well does not, averaged (exact for a
            # residual held over dt)
            r = self.impedance * (float(s.omega[0]) - w)
            self.residual += (1.0 - math.exp(-dt / self.tau)) * (r - self.residual)
            ref = self.mesh.string.bit.static_torque(self.wob)
            if self.adapt_gain and ref > 0.0:
                # more measured torque than modelled: the rock holds more than the copy thinks
                self.scale = min(hi, max(lo, self.scale * math.exp(
                    self.adapt_gain * dt * self.residual / ref)))
            self._last_drive = drive
        self.n_updates += 1
        self.estimate = BitEstimate(s.t, float(s.omega[-1]), float(s.phi[-1]),
                                    float(s.omega[0]), self.residual, self.scale)
        return self.estimate
