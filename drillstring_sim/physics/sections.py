"""Geometry of a field drill string: pipe and BHA sections and the well's inclination.

A string is a list of :class:`Section` from the surface down (drill pipe first, the bit
sub last). Each section is a uniform steel tube; what the torsional model needs from it
follows from its five numbers (see the properties): the polar moment ``J = π (OD⁴ − ID⁴)
/ 32``, the torsional wave speed ``c = sqrt(G / ρ)``, the characteristic impedance
``ζ = J sqrt(G ρ)`` and the series compliance ``L / (G J)``.

:class:`InclinationProfile` is the well path as inclination against measured depth
(piecewise linear, as a survey is read); the soft-string contact force of the distributed
friction follows from it (``drillstring_sim.physics.distributed_params``).

Everything here is a frozen dataclass with SI units, validated at construction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drillstring_common.checks import finite, non_negative, positive
from drillstring_common.errors import ParameterError


@dataclass(frozen=True)
class Section:
    """One uniform tube of the string.

    Attributes
    ----------
    name : str
        Label (``drill_pipe``, ``hwdp``, ``collar_1`` ...), unique in a string.
    length : float, m
    od : float, m
        Outer diameter of the tube body.
    id : float, m
        Inner diameter (0 <= id < od; 0 for a solid bar).
    density : float, kg/m³
        Density of the tube material (steel 7850).
    shear_modulus : float, Pa
        Shear modulus G (steel about 80e9; the anchor uses 61e9 for pipe, 67e9 for collars).
    contact_od : float or None, m
        Diameter that touches the borehole (tool joints, stabilisers); the lever arm of
        the wall friction is ``contact_od / 2``. None (default) means ``od``.
    """

    name: str
    length: float
    od: float
    id: float
    density: float
    shear_modulus: float
    contact_od: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ParameterError(f"section name = {self.name!r}: must be a non-empty string")
        where = f"section {self.name!r}: "
        try:
            length = positive("length", self.length)
            od = positive("od", self.od)
            idd = non_negative("id", self.id)
            rho = positive("density", self.density)
            g = positive("shear_modulus", self.shear_modulus)
            contact = None if self.contact_od is None else positive("contact_od", self.contact_od)
        except ParameterError as e:
            raise ParameterError(where + str(e)) from None
        if idd >= od:
            raise ParameterError(f"{where}id = {idd!r} m >= od = {od!r} m: need id < od")
        for key, v in (("length", length), ("od", od), ("id", idd), ("density", rho),
                       ("shear_modulus", g), ("contact_od", contact)):
            object.__setattr__(self, key, v)

    @property
    def area(self) -> float:
        """Steel cross-section ``π (OD² − ID²) / 4``, m²."""
        return math.pi * (self.od**2 - self.id**2) / 4.0

    @property
    def polar_moment(self) -> float:
        """Polar second moment of area ``π (OD⁴ − ID⁴) / 32``, m⁴."""
        return math.pi * (self.od**4 - self.id**4) / 32.0

    @property
    def wave_speed(self) -> float:
        """Torsional wave speed ``sqrt(G / ρ)``, m/s."""
        return math.sqrt(self.shear_modulus / self.density)

    @property
    def travel_time(self) -> float:
        """Time a torsional wave takes through the section, ``L sqrt(ρ / G)``, s."""
        return self.length / self.wave_speed

    @property
    def impedance(self) -> float:
        """Characteristic torsional impedance ``J sqrt(G ρ)``, N·m·s/rad."""
        return self.polar_moment * math.sqrt(self.shear_modulus * self.density)

    @property
    def inertia_per_length(self) -> float:
        """Rotational inertia per metre ``ρ J``, kg·m²/m."""
        return self.density * self.polar_moment

    @property
    def torsional_rigidity(self) -> float:
        """``G J``, N·m²/rad (torque per unit twist rate)."""
        return self.shear_modulus * self.polar_moment

    @property
    def contact_radius(self) -> float:
        """Lever arm of the wall friction, m."""
        return 0.5 * (self.od if self.contact_od is None else self.contact_od)

    @property
    def compliance(self) -> float:
        """Twist per unit torque of the whole section ``L / (G J)``, rad/(N·m)."""
        return self.length / self.torsional_rigidity


@dataclass(frozen=True)
class InclinationProfile:
    """Inclination of the well against measured depth, piecewise linear.

    Attributes
    ----------
    md : tuple of float, m
        Measured depths of the survey stations, strictly increasing, the first one 0.
        Beyond the last station the inclination stays at its last value.
    inclination : tuple of float, rad
        Inclination from vertical at each station (0 vertical, π/2 horizontal).
    """

    md: tuple[float, ...] = (0.0,)
    inclination: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        md = tuple(non_negative(f"inclination md[{i}]", v) for i, v in enumerate(self.md))
        inc = tuple(finite(f"inclination[{i}]", v) for i, v in enumerate(self.inclination))
        if not md or len(md) != len(inc):
            raise ParameterError(
                f"inclination profile has {len(md)} depths and {len(inc)} angles: "
                "need as many angles as depths, at least one"
            )
        if md[0] != 0.0:
            raise ParameterError(f"inclination md[0] = {md[0]!r} m: the first station is at 0 m")
        for i in range(1, len(md)):
            if not md[i] > md[i - 1]:
                raise ParameterError(
                    f"inclination md[{i}] = {md[i]!r} m: depths must increase strictly"
                )
        for i, a in enumerate(inc):
            if not 0.0 <= a <= math.pi:
                raise ParameterError(f"inclination[{i}] = {a!r} rad: must be in [0, π]")
        object.__setattr__(self, "md", md)
        object.__setattr__(self, "inclination", inc)

    def at(self, depth) -> np.ndarray:
        """Inclination (rad) at measured depth(s) ``depth`` (m), linear between stations."""
        return np.interp(np.asarray(depth, dtype=float), self.md, self.inclination)


def string_length(sections: Sequence[Section]) -> float:
    """Measured length of the string (bit depth for a string on bottom), m."""
    return sum(s.length for s in sections)


def check_sections(sections: Sequence[Section]) -> tuple[Section, ...]:
    """The sections as a tuple, or :class:`ParameterError` for an empty list or a
    repeated name."""
    secs = tuple(sections)
    if not secs:
        raise ParameterError("sections = (): a string needs at least one section")
    for s in secs:
        if not isinstance(s, Section):
            raise ParameterError(f"sections: {s!r} is not a Section")
    names = [s.name for s in secs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"sections: name(s) {', '.join(dup)} repeated: names must be unique")
    return secs
