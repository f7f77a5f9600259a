"""Results as data: what an offline run returns and what a recorded bag reads back as.

A :class:`SimResult` is checked once, when it is made (:func:`check_result`).

Metrics (``drillstring_sim.metrics``) and figures (``drillstring_sim.plotting``)
take a :class:`SimResult`, so they apply equally to an offline run and to a
bag recorded from the live rig.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drillstring_common.errors import ParameterError
from drillstring_sim.physics.model import SLIP_NEG, SLIP_POS, STICK

__all__ = ["SLIP_NEG", "SLIP_POS", "STICK", "SimResult", "check_result", "check_times"]


@dataclass(frozen=True)
class SimResult:
    """Time histories on the publish grid.

    Attributes
    ----------
    t : (n,) float array, s
        Sample times (exact multiples of the publish period for offline runs).
    position : (n, N) float array, rad
        Disk angles, table first, bit last.
    velocity : (n, N) float array, rad/s
        Disk angular velocities.
    table_torque : (n,) float array, N·m
        Drive torque applied to the table at ``t`` (the command).
    bit_torque : (n,) float array, N·m
        Rock-bit torque ``T_b`` acting on the bit at ``t``.
    wob : (n,) float array, N
        Weight on bit in force at ``t``.
    mode : (n,) int8 array
        Bit mode at ``t``: ``STICK`` (0), ``SLIP_POS`` (1), ``SLIP_NEG`` (-1); all
        ``SLIP_POS``-or-``SLIP_NEG`` guesses from speed when read back from a bag.
    disk_names : tuple of str
        Joint names, e.g. ``("rotary_table", "drill_pipe", "drill_collar", "bit")``.
    vd : float or None, rad/s
        Desired speed of the controller, if one ran (for steady-state error).
    meta : dict
        Free-form description (scenario name, step sizes, counters).
    drive_torque : (n,) float array or None, N·m
        Torque the drive was applying just before ``t`` (``joint_states`` effort of the
        table). Equals ``table_torque`` under continuous control; under sampled control
        it is the previous sample's command. None: same as ``table_torque``.
    effort : (n, N) float array or None, N·m
        ``joint_states`` effort of every joint (a distributed string's probes carry the pipe
        torque there). None: the drive torque on the first joint, the rock-bit torque on the
        last, 0 between (:meth:`joint_efforts`).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    table_torque: np.ndarray
    bit_torque: np.ndarray
    wob: np.ndarray
    mode: np.ndarray
    disk_names: tuple[str, ...]
    vd: float | None = None
    meta: dict = field(default_factory=dict)
    drive_torque: np.ndarray | None = None
    effort: np.ndarray | None = None

    def __post_init__(self) -> None:
        check_result(self)

    @property
    def table_speed(self) -> np.ndarray:
        """Rotary-table angular velocity, rad/s."""
        return self.velocity[:, 0]

    @property
    def bit_speed(self) -> np.ndarray:
        """Bit angular velocity, rad/s."""
        return self.velocity[:, -1]

    def joint_efforts(self) -> np.ndarray:
        """The ``joint_states`` effort of every sample, ``(n, N)`` N·m: :attr:`effort`, or
        built from the drive and rock torques when it is None."""
        if self.effort is not None:
            return np.asarray(self.effort, dtype=float)
        from drillstring_sim.joint_states import efforts_array

        drive = self.table_torque if self.drive_torque is None else self.drive_torque
        return efforts_array(drive, self.bit_torque, len(self.disk_names))

    @property
    def twist(self) -> np.ndarray:
        """Bit minus table angle ``φb − φt``, rad (the paper's phase-plane abscissa)."""
        return self.position[:, -1] - self.position[:, 0]


def check_result(r: SimResult) -> None:
    """Check that ``r`` is a usable, self-consistent result.

    Parameters
    ----------
    r : SimResult
        The result to check.

    Raises
    ------
    ParameterError
        If ``r.t`` is empty, not 1-D, not finite or not strictly increasing; if an array's length
        differs from ``len(r.t)``; if ``velocity``/``position`` are not ``(n, N)`` with the same
        shape and ``N == len(disk_names)``; or if ``velocity`` is not finite.
    """
    n = check_times(r.t, "r.t").shape[0]
    vel = np.asarray(r.velocity)
    pos = np.asarray(r.position)
    if vel.ndim != 2 or vel.shape[0] != n or vel.shape[1] < 1:
        raise ParameterError(f"r.velocity must have shape ({n}, N) with N >= 1, got {vel.shape}")
    if pos.shape != vel.shape:
        raise ParameterError(
            f"r.position has shape {pos.shape} but r.velocity has shape {vel.shape}"
        )
    if len(r.disk_names) != vel.shape[1]:
        raise ParameterError(
            f"r.disk_names has {len(r.disk_names)} names but r.velocity has {vel.shape[1]} columns"
        )
    for name in ("table_torque", "bit_torque", "wob", "mode", "drive_torque"):
        value = getattr(r, name, None)
        if value is None and name == "drive_torque":  # optional field
            continue
        a = np.asarray(value)
        if a.shape != (n,):
            raise ParameterError(f"r.{name} must have shape ({n},) like r.t, got {a.shape}")
    if r.effort is not None and np.shape(r.effort) != vel.shape:
        raise ParameterError(f"r.effort must have shape {vel.shape} like r.velocity, got "
                             f"{np.shape(r.effort)}")
    if not np.all(np.isfinite(vel)):
        raise ParameterError("r.velocity contains non-finite values")


def check_times(t, name: str = "t") -> np.ndarray:
    """``t`` as a 1-D float array of sample times, s: non-empty, finite, strictly increasing.

    The time-grid rule of a result (:func:`check_result`), also applied by the metrics' array
    forms to a bare grid.

    Raises
    ------
    ParameterError
        Naming ``name``, if ``t`` breaks the rule.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise ParameterError(f"{name} must be 1-D, got shape {t.shape}")
    if t.shape[0] == 0:
        raise ParameterError(f"{name} is empty: a result needs at least one sample")
    if not np.all(np.isfinite(t)):
        raise ParameterError(f"{name} contains non-finite sample times")
    if t.shape[0] > 1 and not np.all(np.diff(t) > 0):
        raise ParameterError(f"{name} must be strictly increasing")
    return t
