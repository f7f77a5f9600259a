"""Physical parameters of the lumped torsional chain, in SI units.

The paper's rig (Lin & Liu, Table 1) is four disks: rotary table, drill pipe,
drill collar and bit, joined by three spring-dampers, with viscous damping to
ground at the table and at the bit. :class:`ChainParams` generalises this to
N >= 2 disks; :func:`paper_chain` is the paper's preset.
"""

from __future__ import annotations

from dataclasses import dataclass

from drillstring_common.checks import non_negative, positive
from drillstring_common.errors import ParameterError

#: Joint names the rig publishes, table first, bit last.
PAPER_DISK_NAMES = ("rotary_table", "drill_pipe", "drill_collar", "bit")


@dataclass(frozen=True)
class ChainParams:
    """A chain of N disks joined by N-1 torsional spring-dampers.

    Attributes
    ----------
    inertia : tuple of float, kg·m²
        Disk inertias, table first, bit last (N values, each > 0).
    stiffness : tuple of float, N·m/rad
        Spring stiffness between disk i and i+1 (N-1 values, each > 0).
    damping : tuple of float, N·m·s/rad
        Damper between disk i and i+1 (N-1 values, each >= 0).
    table_damping : float, N·m·s/rad
        Viscous damping of the table to ground (the paper's crt).
    bit_damping : float, N·m·s/rad
        Viscous damping of the bit to ground (the paper's crb).
    bit_radius : float, m
        Bit radius Rb; rock-bit torque = coefficient · WOB · Rb.
    disk_names : tuple of str
        One name per disk (joint names on ``joint_states``).
    """

    inertia: tuple[float, ...]
    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    table_damping: float
    bit_damping: float
    bit_radius: float
    disk_names: tuple[str, ...]

    def __post_init__(self) -> None:
        n = len(self.inertia)
        if n < 2:
            raise ParameterError(f"inertia has {n} value(s): a chain needs at least 2 disks")
        for key, values, want in (
            ("stiffness", self.stiffness, n - 1),
            ("damping", self.damping, n - 1),
            ("disk_names", self.disk_names, n),
        ):
            if len(values) != want:
                raise ParameterError(
                    f"{key} has {len(values)} value(s): {n} disks need {want}"
                )
        # Normalise to float tuples so equal parameters compare and hash equal.
        object.__setattr__(
            self, "inertia", tuple(positive(f"inertia[{i}]", v) for i, v in enumerate(self.inertia))
        )
        object.__setattr__(
            self,
            "stiffness",
            tuple(positive(f"stiffness[{i}]", v) for i, v in enumerate(self.stiffness)),
        )
        object.__setattr__(
            self,
            "damping",
            tuple(non_negative(f"damping[{i}]", v) for i, v in enumerate(self.damping)),
        )
        object.__setattr__(self, "table_damping", non_negative("table_damping", self.table_damping))
        object.__setattr__(self, "bit_damping", non_negative("bit_damping", self.bit_damping))
        object.__setattr__(self, "bit_radius", positive("bit_radius", self.bit_radius))
        names = tuple(self.disk_names)
        if any(not isinstance(s, str) or not s for s in names) or len(set(names)) != n:
            raise ParameterError(f"disk_names = {names!r}: must be {n} distinct non-empty strings")
        object.__setattr__(self, "disk_names", names)

    @property
    def n_disks(self) -> int:
        return len(self.inertia)

    @property
    def compliance(self) -> float:
        """Series compliance S = Σ 1/k_i of the whole string, rad/(N·m)."""
        return sum(1.0 / k for k in self.stiffness)


def paper_chain() -> ChainParams:
    """Table 1 of Lin & Liu: the 4-disk chain (table, pipe, collar, bit)."""
    return ChainParams(
        inertia=(910.0, 2800.0, 750.0, 450.0),  # Jt, J1, Jr, Jb
        stiffness=(700.0, 1080.0, 910.0),  # kp, kr, kb
        damping=(150.0, 190.0, 180.0),  # cp, cr, cb
        table_damping=410.0,  # crt
        bit_damping=80.0,  # crb
        bit_radius=0.15,  # Rb
        disk_names=PAPER_DISK_NAMES,
    )


def paper_friction():
    """Table 1's friction coefficients with the Stribeck decay of paper.md (γ = 0.9 s/rad)."""
    from drillstring_sim.physics.friction import FrictionParams

    return FrictionParams(mu_static=0.8, mu_dynamic=0.45, stribeck_decay=0.9, stick_band=1e-6)
