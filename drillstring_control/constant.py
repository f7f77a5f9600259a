"""Open loop: a constant table torque (the paper's u0 before the PD law is switched on)."""

from __future__ import annotations

from dataclasses import dataclass

from drillstring_common.checks import finite
from drillstring_common.measurement import Measurement
from drillstring_common.torque import AffineTorque
from drillstring_control.base import Controller


@dataclass(frozen=True)
class ConstantTorque(Controller):
    """``u = u0``.

    Attributes
    ----------
    u0 : float, N·m
        Table torque.
    """

    u0: float = 3450.0
    name = "constant"

    def __post_init__(self) -> None:
        object.__setattr__(self, "u0", finite("u0", self.u0))

    def command(self, t: float, m: Measurement) -> float:
        return self.u0

    def affine_law(self, t_start: float, n_disks: int) -> AffineTorque:
        return AffineTorque((), self.u0)
