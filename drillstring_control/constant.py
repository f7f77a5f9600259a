"""Open loop: a constant table torque (the paper's u0 before the PD law is switched on)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drillstring_common.checks import finite
from drillstring_common.measurement import Measurement
from drillstring_common.torque import AffineTorque
from drillstring_control.base import U0, Controller, number


@dataclass(frozen=True)
class ConstantTorque(Controller):
    """``u = u0``.

    Attributes
    ----------
    u0 : float, N·m
        Table torque.
    """

    u0: float = U0.default
    name = "constant"
    shared = ("u0",)

    def __post_init__(self) -> None:
        finite("u0", self.u0)

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> ConstantTorque:
        return cls(u0=number(p, U0))

    def to_params(self) -> dict[str, Any]:
        return {U0.name: float(self.u0)}

    def command(self, t: float, m: Measurement) -> float:
        return self.u0

    def affine_law(self, t_start: float, n_disks: int) -> AffineTorque:
        return AffineTorque((), self.u0)
