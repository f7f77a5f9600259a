"""Table-torque inputs of the stepper: any callable ``u(t, x)``, or an affine law that says so.

The Runge-Kutta methods only call ``u(t, x)``. The exponential method (``expo``) needs
the law's affine form ``u = gain · x + offset`` so that it can fold the feedback into
the chain's linear dynamics; :class:`AffineTorque` is both: callable like any input,
and carrying its gain and offset. A held (sampled) command is an affine law with no
gain.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from drillstring_common.errors import ParameterError

#: Torque input ``u(t, x)`` in N·m: a constant for a held command, the control law for
#: continuous control.
TorqueInput = Callable[[float, Sequence[float]], float]


@dataclass(frozen=True)
class AffineTorque:
    """``u(t, x) = Σ gain[i] · x[i] + offset``, N·m, time-invariant on its interval.

    Attributes
    ----------
    gain : tuple of float
        Coefficients over the state vector ``(φ_0..φ_{N-1}, ω_0..ω_{N-1})``: N·m/rad for
        the angles, N·m·s/rad for the speeds. Empty (default) means no state feedback;
        otherwise one value per state.
    offset : float, N·m
        Torque at ``x = 0``.
    """

    gain: tuple[float, ...] = ()
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not math.isfinite(self.offset):
            raise ParameterError(f"offset = {self.offset!r}: must be finite (N·m)")
        object.__setattr__(self, "offset", float(self.offset))
        if not self.gain:  # a held command, made once per control period: keep it cheap
            object.__setattr__(self, "gain", ())
            return
        gain = tuple(float(g) for g in self.gain)
        if not all(math.isfinite(g) for g in gain):
            raise ParameterError(f"gain = {gain!r}: all values must be finite")
        # All zero gains are no feedback: normalise so equal laws compare (and cache) equal.
        object.__setattr__(self, "gain", gain if any(gain) else ())

    def __call__(self, t: float, x: Sequence[float]) -> float:
        u = self.offset
        for g, v in zip(self.gain, x):
            u += g * v
        return u

    def gain_for(self, n_states: int) -> tuple[float, ...]:
        """The gain as exactly ``n_states`` values (zeros when there is no feedback)."""
        if not self.gain:
            return (0.0,) * n_states
        if len(self.gain) != n_states:
            raise ParameterError(
                f"gain has {len(self.gain)} values: a state vector here has {n_states}"
            )
        return self.gain


def held(torque: float) -> AffineTorque:
    """A torque input that holds one value (a sampled command), N·m."""
    return AffineTorque((), float(torque))
