"""Equations of motion of the torsional chain (paper eq. 1) with Karnopp rock-bit friction.

State layout (labelled, see :func:`pack` / :func:`unpack`)::

    x = (φ_0, ..., φ_{N-1}, ω_0, ..., ω_{N-1})     rad, rad/s; disk 0 = table, N-1 = bit

Inputs: table drive torque ``u`` (N·m) and weight on bit ``wob`` (N). The bit's
mode is explicit integrator state: ``STICK`` (bit held, ω_b = 0) or
``SLIP_POS`` / ``SLIP_NEG`` (sliding in the + / − direction).

Everything here is a pure function of its arguments.

Lanes: :func:`rhs`, :func:`reaction_torque`, :func:`event_value` and
:func:`event_happened` also take many independent runs of one chain at once
(``drillstring_sim.physics.batched``): the state as 2N components each an (L,) array (a
(2N, L) array, or a list of 2N arrays), the mode an (L,) array, the inputs floats or (L,)
arrays. Each lane goes through the same floating-point operations, in the same order, as
a single run; the friction law's ``exp`` is numpy's there (see
``drillstring_sim.physics.friction``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from drillstring_common.errors import ParameterError
from drillstring_sim.physics.friction import (
    DEFAULT_FRICTION_LAW,
    FrictionParams,
    SlipCoefficient,
    get_friction_law,
)
from drillstring_sim.physics.params import ChainParams

STICK, SLIP_POS, SLIP_NEG = 0, 1, -1
MODE_NAMES = {STICK: "stick", SLIP_POS: "slip+", SLIP_NEG: "slip-"}

State = Sequence[float]


@dataclass(frozen=True)
class DrillStringModel:
    """Chain, friction coefficients and friction law: everything ``rhs`` needs.

    Derived tuples (inverse inertias etc.) are computed once at construction so
    the hot path does no lookups; the object stays immutable.
    """

    chain: ChainParams
    friction: FrictionParams = field(default_factory=FrictionParams)
    friction_law: str = DEFAULT_FRICTION_LAW
    slip_coefficient: SlipCoefficient = field(init=False, repr=False, compare=False)
    inv_inertia: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "slip_coefficient", get_friction_law(self.friction_law))
        object.__setattr__(self, "inv_inertia", tuple(1.0 / j for j in self.chain.inertia))

    @property
    def n(self) -> int:
        """Number of disks."""
        return self.chain.n_disks

    def static_torque(self, wob: float) -> float:
        """Break-away torque ``T_s = μs · WOB · Rb``, N·m."""
        return self.friction.mu_static * wob * self.chain.bit_radius

    def slip_torque(self, omega_bit: float, wob: float, xp=math) -> float:
        """Magnitude of the sliding friction torque ``μ(|ω_b|) · WOB · Rb``, N·m (arrays of
        lanes with ``xp`` = numpy, see ``drillstring_sim.physics.friction``)."""
        return (self.slip_coefficient(abs(omega_bit), self.friction, xp) * wob
                * self.chain.bit_radius)


def pack(phi: Sequence[float], omega: Sequence[float]) -> list[float]:
    """Angles (rad) and speeds (rad/s), table first, into a state vector."""
    if len(phi) != len(omega):
        raise ParameterError(f"phi has {len(phi)} values, omega {len(omega)}: must be equal")
    return [float(v) for v in phi] + [float(v) for v in omega]


def unpack(x: State) -> tuple[list[float], list[float]]:
    """State vector into (angles rad, speeds rad/s)."""
    n = len(x) // 2
    return list(x[:n]), list(x[n:])


def reaction_torque(x: State, model: DrillStringModel) -> float:
    """Torque of the string on the bit ``T_r = c_b (ω_r − ω_b) + k_b (φ_r − φ_b)``, N·m
    (one value per lane for lanes, see the module docstring)."""
    n = model.n
    c = model.chain
    return c.stiffness[-1] * (x[n - 2] - x[n - 1]) + c.damping[-1] * (x[2 * n - 2] - x[2 * n - 1])


def bit_torque(x: State, wob: float, mode: int, model: DrillStringModel) -> float:
    """Rock-bit torque ``T_b`` acting against the bit (paper eq. 2), N·m.

    Stuck: the rock holds the bit, ``T_b = T_r``. Sliding: ``μ(|ω_b|) WOB Rb`` in the
    mode's direction (at the instant of break-away ω_b = 0 and this is ``T_s``). Lanes
    (``mode`` an array, see the module docstring): one torque per lane.
    """
    if isinstance(mode, np.ndarray):
        return np.where(mode == STICK, reaction_torque(x, model),
                        mode * model.slip_torque(x[-1], wob, np))
    if mode == STICK:
        return reaction_torque(x, model)
    return mode * model.slip_torque(x[-1], wob)


def bit_torques(x: np.ndarray, wob, mode: np.ndarray, model: DrillStringModel) -> np.ndarray:
    """:func:`bit_torque` on many samples at once (its lanes form), N·m.

    Parameters
    ----------
    x : (k, 2N) array
        States, one row per sample.
    wob : float or (k,) array, N
    mode : (k,) int array
    model : DrillStringModel
    """
    return bit_torque(np.asarray(x, dtype=float).T, np.asarray(wob, dtype=float),
                      np.asarray(mode), model)


def classify_mode(x: State, wob: float, model: DrillStringModel) -> int:
    """Mode of a state with no history (initial state, a state read from a bag)."""
    w = x[-1]
    if abs(w) >= model.friction.stick_band:
        return SLIP_POS if w > 0.0 else SLIP_NEG
    tr = reaction_torque(x, model)
    if abs(tr) <= model.static_torque(wob):
        return STICK
    return SLIP_POS if tr > 0.0 else SLIP_NEG


def rhs(t: float, x: State, u: float, wob: float, mode: int,
        model: DrillStringModel) -> list[float]:
    """Time derivative of the state, ``dx/dt``.

    Parameters
    ----------
    t : float, s
        Time (the chain is time-invariant; kept for the ``f(t, x, ...)`` signature).
    x : sequence of float
        State (see module docstring); for lanes, 2N components of shape (L,).
    u : float, N·m
        Table drive torque (lanes: a float or an (L,) array).
    wob : float, N
        Weight on bit (lanes: a float or an (L,) array).
    mode : int
        ``STICK`` holds the bit (its speed and acceleration are zero); otherwise the
        sliding direction. An (L,) array of modes (float or int) means lanes.
    model : DrillStringModel

    Returns
    -------
    list of float
        ``(ω_0, ..., ω_{N-1}, α_0, ..., α_{N-1})``; for lanes, 2N arrays of shape (L,).
    """
    c = model.chain
    n = len(c.inertia)
    k = c.stiffness
    d = c.damping
    inv_j = model.inv_inertia
    acc = [0.0] * n
    # tau: torque carried by spring-damper i, positive when disk i leads disk i+1; disk i
    # takes the torque from above (the drive at the table) minus tau.
    above = u - c.table_damping * x[n]
    for i in range(n - 1):
        tau = k[i] * (x[i] - x[i + 1]) + d[i] * (x[n + i] - x[n + i + 1])
        acc[i] = (above - tau) * inv_j[i]
        above = tau
    lanes = isinstance(mode, np.ndarray)
    if not lanes and mode == STICK:
        # Bit held by the rock: no motion (the rock supplies T_b = T_r, see bit_torque).
        return [*x[n:2 * n - 1], 0.0, *acc[:-1], 0.0]
    wb = x[2 * n - 1]
    mu = model.slip_coefficient(abs(wb), model.friction, np if lanes else math)
    friction = mode * mu * wob * c.bit_radius
    acc[n - 1] = (above - c.bit_damping * wb - friction) * inv_j[n - 1]
    if not lanes:
        return [*x[n:], *acc]
    # Lanes: the stuck ones get the STICK branch's zeros (their friction term is 0 · μ).
    stuck = mode == STICK
    return [*x[n:2 * n - 1], np.where(stuck, 0.0, wb), *acc[:-1],
            np.where(stuck, 0.0, acc[n - 1])]


def event_value(x: State, mode: int, ts: float, model: DrillStringModel) -> float:
    """The stick/slip event function of ``mode``: negative before the event, >= 0 once it
    has happened.

    Stuck: ``|T_r| − T_s`` (break-away when the string's torque reaches the static
    torque ``ts`` N·m). Sliding in direction d: ``−d · ω_b`` (the bit has stopped). Lanes
    (``mode`` an array, ``ts`` a float or (L,) array): one value per lane.
    """
    if isinstance(mode, np.ndarray):
        return np.where(mode == STICK, abs(reaction_torque(x, model)) - ts, -mode * x[-1])
    if mode == STICK:
        return abs(reaction_torque(x, model)) - ts
    return -mode * x[-1]


def event_free(g: float, mode: int) -> bool:
    """Whether a step in ``mode`` that ends with event value ``g`` (:func:`event_value`)
    holds no event, so that it is taken as it is.

    ``g < 0``: before the event. ``g == 0`` for a stuck bit: ``|T_r| = T_s`` still holds,
    stuck; for a sliding bit the speed has reached zero: an event. NaN: not event-free (the
    event path then meets it). Lanes (arrays): a bool array.
    """
    return (g < 0.0) | ((g == 0.0) & (mode == STICK))


def kinetic_energy(x: State, model: DrillStringModel) -> float:
    """Σ ½ J ω², J."""
    n = model.n
    return 0.5 * sum(j * w * w for j, w in zip(model.chain.inertia, x[n:]))


def potential_energy(x: State, model: DrillStringModel) -> float:
    """Σ ½ k (φ_i − φ_{i+1})², J."""
    return 0.5 * sum(k * (x[i] - x[i + 1]) ** 2 for i, k in enumerate(model.chain.stiffness))


def energy(x: State, model: DrillStringModel) -> float:
    """Mechanical energy stored in the chain, J."""
    return kinetic_energy(x, model) + potential_energy(x, model)


def is_finite(x: State) -> bool:
    return all(math.isfinite(v) for v in x)
