"""The plant as a transport-free object: held inputs in, samples out.

The offline simulator and the plant node both step this, with the nominal
period as the time argument, so a live run and an offline run with the same
inputs give the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from drillstring_common.checks import finite, non_negative
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_sim.joint_states import efforts
from drillstring_sim.physics.model import MODE_NAMES, bit_torque
from drillstring_sim.physics.stepper import GridSamples, HybridStepper, TorqueInput, held
from drillstring_sim.plant_config import PlantConfig


@dataclass(frozen=True)
class PlantSample:
    """The plant's outputs at one instant.

    Attributes
    ----------
    t : float, s
    position, velocity : tuple of float, rad and rad/s (table first)
    drive_torque : float, N·m   torque the drive applies to the table
    bit_torque : float, N·m     rock-bit torque T_b
    wob : float, N
    mode : int                  STICK / SLIP_POS / SLIP_NEG
    """

    t: float
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    drive_torque: float
    bit_torque: float
    wob: float
    mode: int

    @property
    def mode_name(self) -> str:
        return MODE_NAMES[self.mode]

    @property
    def effort(self) -> list[float]:
        """``joint_states`` effort: drive torque on the table, rock-bit torque on the bit,
        0 on the disks between (N·m)."""
        return efforts(self.drive_torque, self.bit_torque, len(self.position))


class Plant:
    """Drill string with a held table torque and weight on bit.

    Parameters
    ----------
    cfg : PlantConfig
    x0 : sequence of float, optional
        Initial state, default at rest.
    t0 : float, s
    """

    def __init__(self, cfg: PlantConfig, x0: Sequence[float] | None = None, t0: float = 0.0):
        self.cfg = cfg
        self.model = cfg.model()
        self.joint_names = cfg.chain.disk_names
        # the torque sub below the table reads the first spring-damper (surface-only laws)
        self._coupling = (cfg.chain.stiffness[0], cfg.chain.damping[0])
        n = self.model.n
        self.torque = cfg.initial_torque
        self.wob = cfg.wob
        self._held = self._hold(self.torque)
        self.stepper = HybridStepper(
            self.model,
            [0.0] * (2 * n) if x0 is None else x0,
            t0=t0,
            wob=self.wob,
            max_step=cfg.physics_step,
            method=cfg.integrator,
        )

    @staticmethod
    def _hold(u: float) -> TorqueInput:
        # An AffineTorque with no gain: a constant to Runge-Kutta, an input expo can fold in.
        return held(u)

    @property
    def t(self) -> float:
        return self.stepper.t

    @property
    def state(self) -> list[float]:
        return self.stepper.x

    @property
    def mode(self) -> int:
        """Bit STICK / SLIP_POS / SLIP_NEG now."""
        return self.stepper.mode

    def set_torque(self, u: float) -> None:
        """Hold table torque ``u`` (N·m) from now on."""
        self.torque = finite("table_torque", u)
        self._held = self._hold(self.torque)

    def set_wob(self, wob: float) -> None:
        """Weight on bit ``wob`` (N) from now on; a stuck bit may break away at once."""
        self.wob = non_negative("wob", wob)
        self.stepper.check_inputs(self.wob)

    def advance(self, t_end: float, law: TorqueInput | None = None) -> None:
        """Integrate to ``t_end`` (s) with the held torque, or with ``law(t, x)`` if given."""
        if t_end < self.stepper.t:
            raise ParameterError(f"t_end = {t_end!r} s is before the plant's time {self.t!r} s")
        self.stepper.advance(t_end, law or self._held, self.wob)

    def advance_grid(self, t_end: float, n: int, law: TorqueInput | None = None,
                     out: GridSamples | None = None) -> GridSamples:
        """Integrate to ``t_end`` (s) as :meth:`advance`, returning the states at ``n``
        equally spaced times up to ``t_end`` (see :meth:`HybridStepper.advance_grid`)."""
        if t_end < self.stepper.t:
            raise ParameterError(f"t_end = {t_end!r} s is before the plant's time {self.t!r} s")
        return self.stepper.advance_grid(t_end, law or self._held, self.wob, n, out)

    def sample(self) -> PlantSample:
        x = self.stepper.x
        n = self.model.n
        return PlantSample(
            t=self.stepper.t,
            position=tuple(x[:n]),
            velocity=tuple(x[n:]),
            drive_torque=self.torque,
            bit_torque=bit_torque(x, self.wob, self.stepper.mode, self.model),
            wob=self.wob,
            mode=self.stepper.mode,
        )

    def measurement(self) -> Measurement:
        """What a controller sees now: table and bit, and the torque sub's reading."""
        return Measurement.from_state(self.stepper.x, self._coupling)

    def describe(self) -> dict[str, str]:
        """The model's settings for a result's ``meta``."""
        return {"integrator": self.cfg.integrator, "friction_law": self.cfg.friction_law}

    def counters(self) -> dict[str, int]:
        s = self.stepper
        return {
            "n_steps": s.n_steps,
            "n_rhs": s.n_rhs,
            "n_events": s.n_events,
            "n_sticks": s.n_sticks,
            "n_slips": s.n_slips,
            "n_rejected": s.n_rejected,
            "n_fallback": s.n_fallback,
        }
