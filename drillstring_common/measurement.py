"""What a controller sees at one instant: the measurement types every law and plant share."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

#: Name of the joint whose ``joint_states`` effort is the surface torque sub's reading (N·m):
#: a distributed-string plant's probe at 0 m. The controller and observer nodes read it.
TORQUE_SUB_JOINT = "torque_sub"


class Measurement(NamedTuple):
    """What a controller sees at one instant (a NamedTuple: cheap to build per RK stage).

    The fields may also be numpy arrays of equal shape, one value per lane of a batched
    run (``drillstring_sim.maps``); the laws use elementwise arithmetic only.

    Attributes
    ----------
    table_angle, bit_angle : float, rad
    table_speed, bit_speed : float, rad/s
    surface_torque : float, N·m
        Torque in the string just below the table, as a surface torque sub measures it:
        the first spring-damper's ``k_0 (φ_0 − φ_1) + c_0 (ω_0 − ω_1)``. NaN when the
        source does not provide it.
    """

    table_angle: float
    bit_angle: float
    table_speed: float
    bit_speed: float
    surface_torque: float = math.nan

    @classmethod
    def from_state(cls, x: Sequence[float], coupling: tuple[float, float] | None = None
                   ) -> Measurement:
        """From a chain state vector ``(φ..., ω...)`` (table first, bit last).

        ``coupling`` = (k_0 N·m/rad, c_0 N·m·s/rad) of the first spring-damper gives the
        surface torque; without it the field is NaN. ``x`` may be a (lanes, 2N) array.
        """
        if getattr(x, "ndim", 1) == 2:
            n = x.shape[1] >> 1
            tq = (math.nan if coupling is None else
                  coupling[0] * (x[:, 0] - x[:, 1]) + coupling[1] * (x[:, n] - x[:, n + 1]))
            return cls(x[:, 0], x[:, n - 1], x[:, n], x[:, -1], tq)
        n = len(x) >> 1
        if coupling is None:
            return cls(x[0], x[n - 1], x[n], x[-1])
        tq = coupling[0] * (x[0] - x[1]) + coupling[1] * (x[n] - x[n + 1])
        return cls(x[0], x[n - 1], x[n], x[-1], tq)


class SurfaceMeasurement(NamedTuple):
    """The part of a :class:`Measurement` available at the surface: what surface-only laws
    (``softspeed``, ``ztorque``) are given. It has no bit fields, so such a law cannot read
    them.

    Attributes
    ----------
    table_angle : float, rad
    table_speed : float, rad/s
    surface_torque : float, N·m
    """

    table_angle: float
    table_speed: float
    surface_torque: float

    @classmethod
    def of(cls, m: Measurement) -> SurfaceMeasurement:
        return cls(m.table_angle, m.table_speed, m.surface_torque)
