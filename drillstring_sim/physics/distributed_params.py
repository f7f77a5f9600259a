"""Parameters of the distributed torsional string: sections, top drive, wall friction, bit.

The continuous model (what :mod:`drillstring_sim.physics.distributed` discretises)::

    ρJ ∂ω/∂t = ∂τ/∂x − k ρJ ω − f_w(x, ω)         0 < x < L   (x measured depth, down)
    ∂τ/∂t    = −G J ∂ω/∂x                                       (τ torque carried downwards)
    I_td dΩ/dt = u − c_td Ω − τ(0),   ω(0) = Ω                   top drive
    τ(L) = T_b(ω(L), WOB)                                        bit (0 off bottom)

with ``k`` the distributed viscous damping rate (the ``k_t`` of Aarsnes & Shor 2018), and
``f_w`` the wall friction per metre of a soft string lying on the low side of the hole:
normal force ``w_b(x) sin θ(x)`` (buoyed weight per metre times the sine of the
inclination), friction ``μ(|ω|) · w_b sin θ · r_c`` per metre with stick and slip of every
segment (Coulomb, held by the wall up to the static level ``μs``). The bit law is the
4-disk model's rock-bit law (:mod:`drillstring_sim.physics.friction`, ``μ · WOB · Rb``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from drillstring_common.checks import non_negative, positive
from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_sim.physics.friction import (
    DEFAULT_FRICTION_LAW,
    FrictionParams,
    get_friction_law,
    slip_coefficients,
)
from drillstring_sim.physics.params import paper_friction
from drillstring_sim.physics.sections import (
    InclinationProfile,
    Section,
    check_sections,
    string_length,
)

#: Wall-friction laws: ``threshold`` is Aarsnes & Shor's (static level below a speed
#: threshold, dynamic above); the other two are the rock-bit laws of
#: :mod:`drillstring_sim.physics.friction` applied per segment.
WALL_LAWS = ("threshold", "karnopp_stribeck", "karnopp_coulomb")
#: Joint names of the two ends (``joint_states``), probes in between.
TOP_DRIVE_NAME = "top_drive"
BIT_NAME = "bit"


@dataclass(frozen=True)
class TopDrive:
    """The drive at the top of the string.

    Attributes
    ----------
    inertia : float, kg·m²
        Rotating inertia of the top drive (motor, gearbox, quill); > 0.
    damping : float, N·m·s/rad
        Viscous damping of the drive to ground (the paper's table damping ``crt``).
    """

    inertia: float = 2900.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", positive("top_drive.inertia", self.inertia))
        object.__setattr__(self, "damping", non_negative("top_drive.damping", self.damping))


@dataclass(frozen=True)
class WallFriction:
    """String-borehole friction (soft string, contact on the low side).

    Attributes
    ----------
    law : str
        ``threshold`` (default; Aarsnes & Shor: ``μs`` while ``|ω| < threshold_speed``,
        ``μd`` above), ``karnopp_stribeck`` (``μd + (μs − μd) exp(−γ |ω|)``) or
        ``karnopp_coulomb`` (``μd`` once sliding). Every law holds a segment at rest up to
        the static level ``μs``.
    mu_static : float, dimensionless
        Static coefficient (>= 0; 0 is a frictionless string).
    mu_dynamic : float, dimensionless
        Sliding coefficient, 0 <= μd <= μs.
    stribeck_decay : float, s/rad
        γ of ``karnopp_stribeck``.
    threshold_speed : float, rad/s
        Speed below which ``threshold`` applies the static level (> 0).
    gravity : float, m/s²
    mud_density : float, kg/m³
        Density of the fluid in the hole; the contact force uses the buoyed weight
        ``g (ρ − ρ_mud) A``. 0 (default) is the anchor's choice (no buoyancy).
    """

    law: str = "threshold"
    mu_static: float = 0.3
    mu_dynamic: float = 0.195
    stribeck_decay: float = 0.9
    threshold_speed: float = 1.5
    gravity: float = 9.81
    mud_density: float = 0.0

    def __post_init__(self) -> None:
        if self.law not in WALL_LAWS:
            raise UnknownNameError(
                f"wall.law = {self.law!r} is unknown; valid: {', '.join(WALL_LAWS)}"
            )
        mus = non_negative("wall.mu_static", self.mu_static)
        mud = non_negative("wall.mu_dynamic", self.mu_dynamic)
        if mud > mus:
            raise ParameterError(
                f"wall.mu_dynamic = {mud!r} > wall.mu_static = {mus!r}: need mu_dynamic <= "
                "mu_static"
            )
        object.__setattr__(self, "mu_static", mus)
        object.__setattr__(self, "mu_dynamic", mud)
        object.__setattr__(
            self, "stribeck_decay", non_negative("wall.stribeck_decay", self.stribeck_decay)
        )
        object.__setattr__(
            self, "threshold_speed", positive("wall.threshold_speed", self.threshold_speed)
        )
        object.__setattr__(self, "gravity", non_negative("wall.gravity", self.gravity))
        object.__setattr__(self, "mud_density", non_negative("wall.mud_density", self.mud_density))
        if self.law != "threshold" and mus > 0.0 and mud == 0.0:
            raise ParameterError(
                f"wall.mu_dynamic = {mud!r} with law {self.law!r}: the rock-bit laws need "
                "mu_dynamic > 0 (use law threshold for a zero dynamic level)"
            )

    def coefficient(self, speed: np.ndarray) -> np.ndarray:
        """Sliding coefficient ``μ(|ω|)`` on an array of speeds ``|ω|`` (rad/s)."""
        speed = np.asarray(speed, dtype=float)
        if self.mu_static == 0.0:
            return np.zeros(speed.shape)
        if self.law == "threshold":
            return np.where(speed < self.threshold_speed, self.mu_static, self.mu_dynamic)
        p = FrictionParams(self.mu_static, self.mu_dynamic, self.stribeck_decay)
        return slip_coefficients(self.law, speed, p)


@dataclass(frozen=True)
class Bit:
    """The bit and its rock law (used when ``WOB > 0``; a bit off bottom carries no torque).

    Attributes
    ----------
    radius : float, m
        Bit radius Rb: rock torque = coefficient · WOB · Rb.
    inertia : float, kg·m²
        Extra inertia lumped at the bit (bit, motor rotor ...), >= 0; the BHA's own inertia
        comes from its sections.
    friction : FrictionParams
        Rock-bit coefficients (the paper's μs, μd, γ).
    law : str
        Rock-bit law name in :data:`drillstring_sim.physics.friction.FRICTION_LAWS`.
    """

    radius: float = 0.108
    inertia: float = 0.0
    friction: FrictionParams = field(default_factory=paper_friction)
    law: str = DEFAULT_FRICTION_LAW

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("bit.radius", self.radius))
        object.__setattr__(self, "inertia", non_negative("bit.inertia", self.inertia))
        if not isinstance(self.friction, FrictionParams):
            raise ParameterError(f"bit.friction = {self.friction!r}: must be FrictionParams")
        get_friction_law(self.law)

    def static_torque(self, wob: float) -> float:
        """Break-away torque ``μs · WOB · Rb``, N·m."""
        return self.friction.mu_static * wob * self.radius

    def slip_torque(self, speed: np.ndarray, wob: float) -> np.ndarray:
        """Sliding torque magnitude ``μ(|ω|) · WOB · Rb`` on speeds ``|ω|`` (rad/s), N·m."""
        mu = slip_coefficients(self.law, np.abs(np.asarray(speed, dtype=float)), self.friction)
        return mu * (wob * self.radius)


@dataclass(frozen=True)
class DistributedString:
    """A field string in its well: everything the distributed model needs but the grid.

    Attributes
    ----------
    sections : tuple of Section
        From the surface down; the last one ends at the bit.
    top_drive : TopDrive
    wall : WallFriction
    inclination : InclinationProfile
    bit : Bit
    damping_rate : float, 1/s
        Distributed viscous damping ``k``: a viscous torque ``k ρJ ω`` per metre (mud and
        material damping lumped, as Aarsnes & Shor's ``k_t``).
    probes : tuple of (str, float)
        Named depths (m, in [0, L]) whose speed and angle the plant publishes between the
        top drive and the bit, e.g. ``(("bha_top", 2270.0),)``.
    """

    sections: tuple[Section, ...]
    top_drive: TopDrive = field(default_factory=TopDrive)
    wall: WallFriction = field(default_factory=WallFriction)
    inclination: InclinationProfile = field(default_factory=InclinationProfile)
    bit: Bit = field(default_factory=Bit)
    damping_rate: float = 0.0
    probes: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "sections", check_sections(self.sections))
        for key, cls in (("top_drive", TopDrive), ("wall", WallFriction),
                         ("inclination", InclinationProfile), ("bit", Bit)):
            if not isinstance(getattr(self, key), cls):
                raise ParameterError(f"{key} = {getattr(self, key)!r}: must be {cls.__name__}")
        object.__setattr__(self, "damping_rate", non_negative("damping_rate", self.damping_rate))
        object.__setattr__(self, "probes", _check_probes(self.probes, self.length))

    @property
    def length(self) -> float:
        """Measured length of the string, m."""
        return string_length(self.sections)

    @property
    def travel_time(self) -> float:
        """Torsional travel time surface to bit ``Σ L_i sqrt(ρ_i / G_i)``, s."""
        return sum(s.travel_time for s in self.sections)

    @property
    def compliance(self) -> float:
        """Series compliance ``Σ L_i / (G_i J_i)`` of the string, rad/(N·m)."""
        return sum(s.compliance for s in self.sections)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the published joints: top drive, probes (in depth order), bit."""
        return (TOP_DRIVE_NAME, *(name for name, _ in self.probes), BIT_NAME)

    @property
    def joint_depths(self) -> tuple[float, ...]:
        """Depths of :attr:`joint_names`, m."""
        return (0.0, *(d for _, d in self.probes), self.length)

    def section_bounds(self) -> np.ndarray:
        """Depths of the section boundaries, surface first, bit last (n + 1 values), m."""
        return np.concatenate([[0.0], np.cumsum([s.length for s in self.sections])])

    def wall_load(self, depth) -> np.ndarray:
        """Static wall-friction torque per metre ``μs g (ρ − ρ_mud) A r_c sin θ`` at
        depth(s) (m), N·m/m. Depths on a section boundary take the lower section."""
        depth = np.asarray(depth, dtype=float)
        k = np.clip(np.searchsorted(self.section_bounds(), depth, side="right") - 1,
                    0, len(self.sections) - 1)
        return self.section_wall_load()[k] * np.sin(self.inclination.at(depth))

    def section_wall_load(self) -> np.ndarray:
        """Static wall-friction torque per metre of each section lying horizontal,
        ``μs g (ρ − ρ_mud) A r_c``, N·m/m (times ``sin θ`` in an inclined hole)."""
        w = self.wall
        return np.array([
            w.mu_static * w.gravity * max(s.density - w.mud_density, 0.0) * s.area
            * s.contact_radius for s in self.sections
        ])


def _check_probes(probes: Sequence, length: float) -> tuple[tuple[str, float], ...]:
    out = []
    for i, p in enumerate(probes):
        try:
            name, depth = p
        except (TypeError, ValueError):
            raise ParameterError(f"probes[{i}] = {p!r}: must be a (name, depth m) pair") from None
        if not isinstance(name, str) or not name or name in (TOP_DRIVE_NAME, BIT_NAME):
            raise ParameterError(
                f"probes[{i}] name = {name!r}: must be a non-empty string other than "
                f"{TOP_DRIVE_NAME!r} and {BIT_NAME!r}"
            )
        d = non_negative(f"probes[{i}] depth", depth)
        if d > length * (1.0 + 1e-12):
            raise ParameterError(
                f"probes[{i}] depth = {d!r} m: beyond the string's length {length!r} m"
            )
        out.append((name, min(d, length)))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ParameterError(f"probes: names {names!r} must be unique")
    return tuple(sorted(out, key=lambda p: p[1]))

