"""Stepper of the distributed string: leapfrog with implicit friction, sub-stepped for stability.

The scheme
----------
The chain of :class:`~drillstring_sim.physics.distributed_mesh.StringMesh` is integrated by
the symplectic (kick-drift) leapfrog, with every dissipative term implicit::

    m ω⁺ = m ω + Δt (τ_above − τ_below + u δ_0)  − Δt c ω⁺  − Δt F ∈ ∂|ω⁺|     (kick)
    φ⁺   = φ + Δt ω⁺                                                          (drift)

* the elastic torques are explicit: stable while ``ω_max Δt < 2`` (the CFL condition of the
  chain, ``Δt <≈ Δx / c``). A nominal step ``h`` (the plant's 1 ms) is split into
  ``n = ceil(h ω_max / 2)`` equal sub-steps, so the model is stable at any resolution;
  a finer grid costs more sub-steps, never a blow-up. With no friction and no damping the
  scheme conserves ``E = ½ ω⁺ᵀ M ω + ½ φᵀ K φ`` exactly (``ω`` and ``ω⁺`` the speeds
  before and after the kick at ``φ``);
* viscous damping (the distributed ``k ρJ``, the top drive's ``c_td``) is backward Euler:
  unconditionally stable, dissipative;
* wall friction and the rock-bit torque are set-valued Coulomb laws solved exactly per node
  at each sub-step (Moreau's time stepping): a node whose predicted speed the static torque
  can stop within the sub-step sticks (``ω⁺ = 0``, the wall or the rock holds it); any
  other node slides with the law's torque ``μ(|ω|) · load`` against its motion. Stick and
  slip of every segment and of the bit is thus decided each sub-step without events, and
  no node can chatter through zero. The sliding coefficient is taken at the speed before
  the kick (explicit in the Stribeck curve).

Inputs are held over a call: the drive torque ``u`` (N·m) or, for an observer, a prescribed
top-drive speed ramp; the weight on bit. Same inputs, same numbers (no adaptive steps).

State (labelled as in the 4-disk chain)::

    x = (φ_0 .. φ_N, ω_0 .. ω_N)     rad, rad/s; node 0 = top drive, node N = bit

The speeds are the leapfrog's kick speeds, half a sub-step behind the angles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from drillstring_common.checks import finite, non_negative, positive
from drillstring_common.errors import IntegrationError, ParameterError
from drillstring_sim.physics.distributed_mesh import StringMesh
from drillstring_sim.physics.friction import get_friction_law
from drillstring_sim.physics.model import SLIP_NEG, SLIP_POS, STICK

__all__ = ["SLIP_NEG", "SLIP_POS", "STICK", "DistributedStepper", "SubstepOps"]


class SubstepOps(NamedTuple):
    """Per-node factors of one sub-step length ``dt`` (s), computed once per length."""

    dt: float
    b: np.ndarray          # Δt / m, rad/s per N·m
    a: np.ndarray          # 1 / (1 + Δt c / m): backward-Euler viscous factor
    cap: np.ndarray        # Δt F_s / m, rad/s: speed the static wall torque stops in Δt
    slide_hi: np.ndarray   # Δt F_s / m (= cap): sliding impulse at the static level
    slide_lo: np.ndarray   # Δt F_s (μd / μs) / m: sliding impulse at the dynamic level
    slide_d: np.ndarray    # slide_hi − slide_lo


def split_interval(span: float, max_step: float) -> tuple[int, float]:
    """``(nb, h)``: an interval of ``span`` s (> 0) cut into ``nb`` steps of ``h`` s (at most
    ``max_step``).

    A whole number of nominal steps (the live plant's 1 ms calls) takes exactly the nominal
    step, so the numbers do not depend on how a run is cut into calls; any other span is
    split evenly.
    """
    nb = max(1, round(span / max_step))
    if abs(span - nb * max_step) <= 1e-9 * max_step:
        return nb, max_step
    nb = max(1, math.ceil(span / max_step - 1e-9))
    return nb, span / nb


class SubstepKernel:
    """One leapfrog sub-step (kick with implicit friction, then drift) of the string, in
    place, for one run or for L lanes of the same mesh.

    The state arrays carry the nodes on their last axis: ``phi``, ``omega`` of shape
    ``(n,)`` for one run (:class:`DistributedStepper`) or ``(L, n)`` for lanes
    (:class:`~drillstring_sim.physics.distributed_lanes.DistributedLanes`); the drive torque,
    WOB and static bit torque are then floats or ``(L,)`` arrays. Every operation is
    elementwise along the lanes, so a lane goes through the floating-point operations of a
    single run in the same order. The bit's slip coefficient is the friction law's formula
    with ``xp`` (``math`` for one run; for lanes an ``xp`` over arrays).

    Parameters
    ----------
    mesh : StringMesh
    phi, omega : (n,) or (L, n) arrays, rad and rad/s
        The state, advanced in place by each call (``n = mesh.n_nodes``). The kernel keeps
        views of them and of its work buffers, so the hot loop slices nothing.
    """

    def __init__(self, mesh: StringMesh, phi: np.ndarray, omega: np.ndarray) -> None:
        if phi.shape != omega.shape or phi.shape[-1] != mesh.n_nodes or phi.ndim > 2:
            raise ParameterError(f"phi, omega have shapes {phi.shape}, {omega.shape}: need "
                                 f"({mesh.n_nodes},) or (lanes, {mesh.n_nodes}) both")
        self.mesh = mesh
        st = mesh.string
        wall = st.wall
        self.law = wall.law if wall.mu_static > 0.0 else "none"
        self.bit = st.bit
        self.bit_mu = get_friction_law(st.bit.law)
        self.phi, self.omega = phi, omega
        shape = phi.shape
        # the first and last node: a float of one run, a column of lanes
        self._first, self._last = (0, -1) if phi.ndim == 1 else ((slice(None), 0),
                                                                 (slice(None), -1))
        # work buffers: the hot loop allocates nothing
        self._tw = np.empty((*shape[:-1], shape[-1] - 1))
        self._net = np.empty(shape)
        self._vs = np.empty(shape)
        self._imp = np.empty(shape)
        self._sp = np.empty(shape)
        self.mask = np.empty(shape, dtype=bool)
        self._phi_up, self._phi_down = phi[..., :-1], phi[..., 1:]
        self._net_up, self._net_down = self._net[..., :-1], self._net[..., 1:]

    def __call__(self, o: SubstepOps, u, wob, ts, on_bottom: bool, xp,
                 v_top: float | None = None):
        """Advance the state by one sub-step ``o.dt`` in place.

        ``on_bottom``: whether any WOB is > 0 (a lane at 0 WOB then gets a zero rock
        torque from the formula itself: ``μ · 0 · Rb``). ``v_top`` prescribes the top
        drive's speed (one run only). Returns ``(v_bit_pred, slide_bit)``: the bit's speed
        before friction and damping, and its sliding impulse (rad/s); :attr:`mask` marks
        the nodes that slide.
        """
        phi, omega, first, last = self.phi, self.omega, self._first, self._last
        tw, net, vs, imp, sp, mask = self._tw, self._net, self._vs, self._imp, self._sp, self.mask
        # elastic torques, explicit: net torque on every node
        np.subtract(self._phi_up, self._phi_down, out=tw)
        tw *= self.mesh.stiffness
        np.negative(tw, out=self._net_up)
        net[last] = 0.0
        self._net_down += tw
        net[first] += u
        np.multiply(net, o.b, out=vs)
        vs += omega  # predicted speed, before friction and damping
        # sliding impulse per node (speed units), from the speed before the kick
        np.abs(omega, out=sp)
        law = self.law
        if law == "threshold":  # static level below the threshold speed, dynamic above
            np.less(sp, self.mesh.string.wall.threshold_speed, out=mask)
            np.multiply(o.slide_d, mask, out=imp)
            imp += o.slide_lo
        elif law == "karnopp_stribeck":
            sp *= -self.mesh.string.wall.stribeck_decay
            np.exp(sp, out=sp)
            np.multiply(o.slide_d, sp, out=imp)
            imp += o.slide_lo
        elif law == "karnopp_coulomb":
            np.copyto(imp, o.slide_lo)
        else:
            imp.fill(0.0)
        cap_bit = o.cap[-1]
        slide_bit = 0.0
        if on_bottom:
            bit = self.bit
            bn = o.b[-1]
            slide_bit = bn * self.bit_mu(abs(omega[last]), bit.friction, xp) * wob * bit.radius
            imp[last] += slide_bit
            cap_bit = cap_bit + bn * ts
        # Moreau: stick where the static level stops the node within the sub-step (`mask`
        # now marks the nodes that slide)
        np.abs(vs, out=sp)
        np.greater(sp, o.cap, out=mask)
        mask[last] = sp[last] > cap_bit
        v_bit_pred = vs[last].copy()
        np.sign(vs, out=sp)
        sp *= imp
        vs -= sp
        vs *= o.a
        vs *= mask
        if v_top is not None:
            vs[0] = v_top
            mask[0] = True
        np.copyto(omega, vs)
        np.multiply(vs, o.dt, out=vs)
        phi += vs
        return v_bit_pred, slide_bit


def substep_ops(mesh: StringMesh, damping: np.ndarray, ratio: float, dt: float) -> SubstepOps:
    """The per-node factors of a sub-step of ``dt`` s (read-only arrays).

    ``damping``: viscous coefficient per node, N·m·s/rad; ``ratio``: the wall's μd / μs.
    """
    b = dt / mesh.mass
    cap = b * mesh.wall_static
    lo = cap * ratio
    o = SubstepOps(dt, b, 1.0 / (1.0 + dt * damping / mesh.mass), cap, cap, lo, cap - lo)
    for arr in o[1:]:
        arr.setflags(write=False)
    return o


def node_damping(mesh: StringMesh) -> np.ndarray:
    """Viscous coefficient per node, N·m·s/rad: the distributed ``k ρJ`` and the top
    drive's ``c_td``."""
    st = mesh.string
    c = st.damping_rate * mesh.string_mass
    c[0] += st.top_drive.damping
    return c


def wall_ratio(mesh: StringMesh) -> float:
    """The wall's μd / μs (0 for a wall without friction)."""
    wall = mesh.string.wall
    return wall.mu_dynamic / wall.mu_static if wall.mu_static > 0.0 else 0.0


class DistributedStepper:
    """Integrate the distributed string with held inputs.

    Parameters
    ----------
    mesh : StringMesh
    x0 : sequence of float, optional
        Initial state ``(φ_0..φ_N, ω_0..ω_N)``; at rest (zeros) by default.
    t0 : float, s
    max_step : float, s
        Nominal step (the plant's physics step): ``advance`` splits an interval into steps
        of at most this length, each into the stable number of leapfrog sub-steps.

    Attributes
    ----------
    t : float, s
    phi, omega : (N+1,) arrays, rad and rad/s (views of the state; do not write)
    stuck : (N+1,) bool array, nodes held by the wall or the rock at the last sub-step
    bit_mode : int, STICK / SLIP_POS / SLIP_NEG
    bit_torque : float, N·m, rock torque on the bit over the last sub-step (against +ω)
    drive_torque : float, N·m, torque the drive applied over the last sub-step
    status : "running" or "failed"
    n_steps, n_substeps, n_bit_sticks, n_bit_slips : counters
    """

    def __init__(self, mesh: StringMesh, x0: Sequence[float] | None = None, *,
                 t0: float = 0.0, max_step: float = 1e-3) -> None:
        if not isinstance(mesh, StringMesh):
            raise ParameterError(f"mesh = {mesh!r}: must be a StringMesh")
        max_step = positive("max_step", max_step)
        n = mesh.n_nodes
        x = np.zeros(2 * n) if x0 is None else np.array(x0, dtype=float)
        if x.shape != (2 * n,):
            raise ParameterError(
                f"x0 has {x.size} values: a chain of {n} nodes has {2 * n} states"
            )
        if not np.all(np.isfinite(x)):
            raise ParameterError("x0: all states must be finite")
        self.mesh = mesh
        self.max_step = max_step
        self.t = finite("t0", t0)
        self._x = x
        self.phi = x[:n]
        self.omega = x[n:]
        self.stuck = np.zeros(n, dtype=bool)
        self.bit_mode = STICK if x[-1] == 0.0 else (SLIP_POS if x[-1] > 0 else SLIP_NEG)
        self.bit_torque = 0.0
        self.drive_torque = 0.0
        self.status = "running"
        self.n_steps = self.n_substeps = self.n_bit_sticks = self.n_bit_slips = 0
        self._ops: dict[float, SubstepOps] = {}
        self._c = node_damping(mesh)
        self._ratio = wall_ratio(mesh)
        self._kernel = SubstepKernel(mesh, self.phi, self.omega)

    # ------------------------------------------------------------------ views
    @property
    def x(self) -> np.ndarray:
        """The state vector (a copy), ``(φ_0..φ_N, ω_0..ω_N)``."""
        return self._x.copy()

    @property
    def surface_torque(self) -> float:
        """Torque in the first element, just below the top drive ``k_0 (φ_0 − φ_1)``, N·m."""
        return float(self.mesh.stiffness[0] * (self.phi[0] - self.phi[1]))

    def ops(self, dt: float) -> SubstepOps:
        """The per-node factors of a sub-step of ``dt`` s (cached)."""
        o = self._ops.get(dt)
        if o is None:
            o = substep_ops(self.mesh, self._c, self._ratio, dt)
            if len(self._ops) > 8:  # a caller varying its step: keep the cache bounded
                self._ops.clear()
            self._ops[dt] = o
        return o

    # ------------------------------------------------------------------ stepping
    def advance(self, t_end: float, torque: float | tuple[float, float], wob: float,
                top_speed: tuple[float, float] | None = None) -> None:
        """Integrate from ``self.t`` to ``t_end`` with the inputs held.

        Parameters
        ----------
        t_end : float, s
            ``>= self.t``; equal does nothing.
        torque : float or (float, float), N·m
            Drive torque on the top drive, held; or a pair: linear from the first value at
            ``self.t`` to the second at ``t_end`` (an observer fed sampled torques).
            Ignored when ``top_speed`` is given.
        wob : float, N
            Weight on bit; 0 is a bit off bottom (no rock torque).
        top_speed : (float, float), optional, rad/s
            Prescribe the top drive's speed instead of driving it with a torque: it goes
            linearly from the first value at ``self.t`` to the second at ``t_end`` (an
            observer fed measured surface speeds).
        """
        span = t_end - self.t
        if not span >= 0.0:
            raise ParameterError(
                f"t_end = {t_end!r} s is before the stepper's time {self.t!r} s: time only advances"
            )
        if isinstance(torque, tuple):
            u0, u1 = finite("torque[0]", torque[0]), finite("torque[1]", torque[1])
        else:
            u0 = u1 = finite("torque", torque)
        wob = non_negative("wob", wob)
        if span == 0.0:
            return
        nb, h = split_interval(span, self.max_step)
        n_sub = self.mesh.substeps(h)
        ops = self.ops(h / n_sub)
        t0 = self.t
        ts = self.mesh.string.bit.static_torque(wob)
        ramp = u1 != u0 or top_speed is not None
        u, v_top = u0, None
        for i in range(nb):
            for j in range(n_sub):
                if ramp:  # inputs at the middle of the sub-step
                    s = (i * n_sub + j + 0.5) / (nb * n_sub)
                    u = u0 + s * (u1 - u0)
                    if top_speed is not None:
                        v_top = top_speed[0] + s * (top_speed[1] - top_speed[0])
                self._substep(ops, u, wob, ts, v_top)
            self.n_steps += 1
            self.t = t0 + (i + 1) * h if i + 1 < nb else t_end
        self.n_substeps += nb * n_sub
        if not math.isfinite(float(self._x.sum())):
            self.status = "failed"
            raise IntegrationError(f"state became non-finite at t = {self.t:.9g} s")

    def _substep(self, o: SubstepOps, u: float, wob: float, ts: float,
                 v_top: float | None) -> None:
        v_bit_pred, slide_bit = self._kernel(o, u, wob, ts, wob > 0.0, math, v_top)
        np.logical_not(self._kernel.mask, out=self.stuck)
        self._bit_bookkeeping(bool(self.stuck[-1]), float(v_bit_pred), o, ts, slide_bit, wob)
        self.drive_torque = u

    def _bit_bookkeeping(self, stuck: bool, v_pred: float, o: SubstepOps, ts: float,
                         slide_bit: float, wob: float) -> None:
        """Bit mode, transitions and the rock torque of the sub-step just taken."""
        if stuck:
            # the holding torque m v*/Δt, shared by rock and wall in proportion to the static
            # torques they can hold
            hold = v_pred / o.b[-1]
            wall = self.mesh.wall_static[-1]
            self.bit_torque = hold * ts / (ts + wall) if ts > 0.0 else 0.0
            if self.bit_mode != STICK:
                self.n_bit_sticks += 1
            self.bit_mode = STICK
        else:
            w = float(self.omega[-1])
            if self.bit_mode == STICK:
                self.n_bit_slips += 1
            self.bit_mode = SLIP_NEG if w < 0.0 else SLIP_POS
            self.bit_torque = math.copysign(slide_bit / o.b[-1], w) if wob > 0.0 else 0.0
