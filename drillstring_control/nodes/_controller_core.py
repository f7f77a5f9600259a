"""The controller node's logic without a transport: measurement and time in, command out.

:class:`ControllerCore` evaluates a :class:`~drillstring_control.base.Controller` once per
measurement, with the measurement's own time stamp as ``t`` (so a lockstep run computes
exactly what the offline sampled simulator computes), and handles the run-time switch of
``controller/enable``:

- no enable message yet: the law as configured (the PD law switches itself on at ``t_on``);
- ``true``: the law on, from the next command;
- ``false``: open loop, the constant ``u0`` (saturated as the law would be).

Both switched branches use :meth:`Controller.on_interval`, the same code path the offline
simulator evaluates on either side of ``t_on``, so the floats are identical.

Bit speed source (``sensor.bit_speed_source``): ``measured`` reads the bit joint of
``joint_states``; ``estimate`` replaces it by the last ``bit_velocity_estimate``
(:meth:`ControllerCore.on_estimate`: drillstring-observer's, from surface signals only) and
the bit angle by the estimate's integral from the table angle of the first measurement (the
string taken untwisted there), so a law such as PD runs on surface measurements only. A
measurement before any estimate is rejected (the last command held).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

from drillstring_common.errors import ParameterError
from drillstring_common.measurement import TORQUE_SUB_JOINT, Measurement
from drillstring_common.timebase import ns_to_s, s_to_ns
from drillstring_control.base import Controller, StatefulController

#: Labels of the ``controller/state`` entries, in order.
STATE_FIELDS = ("stamp", "reference", "feedback", "error", "command", "enabled")


@dataclass(frozen=True)
class ControlOutput:
    """One command and the state that explains it.

    Attributes
    ----------
    t : float, s            measurement time stamp
    reference : float, rad/s   desired speed vd (NaN for laws without one)
    feedback : float, rad/s    measured bit speed
    error : float, rad/s       reference - feedback
    command : float, N·m       table torque
    enabled : bool             whether the closed-loop law produced the command
    """

    t: float
    reference: float
    feedback: float
    error: float
    command: float
    enabled: bool

    def as_array(self) -> list[float]:
        """Values in :data:`STATE_FIELDS` order (enabled as 1.0 / 0.0)."""
        return [self.t, self.reference, self.feedback, self.error, self.command,
                1.0 if self.enabled else 0.0]


def measurement_from_joint_state(position: Sequence[float], velocity: Sequence[float],
                                 coupling: tuple[float, float] | None = None, *,
                                 names: Sequence[str] = (),
                                 effort: Sequence[float] = ()) -> Measurement:
    """Table (first joint) and bit (last joint) angle and speed from JointState arrays.

    The surface torque: the effort of the joint ``torque_sub`` if ``names`` has one (a
    distributed string's probe at 0 m measures it); else, with ``coupling`` = (k N·m/rad,
    c N·m·s/rad), the first section's ``k (φ_0 − φ_1) + c (ω_0 − ω_1)`` (what a torque sub
    below the table of the 4-disk chain reads); else NaN.

    Raises
    ------
    ValueError
        If the arrays have fewer than 2 joints, different lengths, or non-finite values.
    """
    if len(position) < 2 or len(position) != len(velocity):
        raise ParameterError(
            f"joint_states needs >= 2 joints with as many velocities, got {len(position)} "
            f"positions and {len(velocity)} velocities"
        )
    m = Measurement(position[0], position[-1], velocity[0], velocity[-1])
    if not all(math.isfinite(v) for v in m[:4]):
        raise ParameterError(f"joint_states has non-finite table/bit values {tuple(m[:4])}")
    if TORQUE_SUB_JOINT in names:
        i = list(names).index(TORQUE_SUB_JOINT)
        if len(effort) <= i:
            raise ParameterError(f"joint_states has {len(effort)} efforts: none for joint "
                                 f"{TORQUE_SUB_JOINT!r} (number {i})")
        tq = effort[i]
        if not math.isfinite(tq):
            raise ParameterError(f"joint_states gives a non-finite surface torque {tq!r}")
        m = m._replace(surface_torque=tq)
    elif coupling is not None:
        tq = coupling[0] * (position[0] - position[1]) + coupling[1] * (velocity[0] - velocity[1])
        if not math.isfinite(tq):
            raise ParameterError(f"joint_states gives a non-finite surface torque {tq!r}")
        m = m._replace(surface_torque=tq)
    return m


class EstimatePairing:
    """Estimate source: each measurement waits for the estimate computed from it.

    The observer answers every ``joint_states`` sample with one ``bit_velocity_estimate``,
    which has no stamp; a measurement is therefore used once an estimate has arrived after
    it (in lockstep exactly its own), or once it has waited ``wait_s`` (then with the last
    estimate: counted in :attr:`stale`). Time (monotonic s) is an argument, so the rule is
    tested without a transport.

    Parameters
    ----------
    wait_s : float, s
        Longest wait of a measurement for its estimate (>= 0).
    """

    def __init__(self, wait_s: float) -> None:
        if isinstance(wait_s, bool) or not isinstance(wait_s, (int, float)) or not wait_s >= 0:
            raise ParameterError(f"estimate wait {wait_s!r}: must be a number of seconds >= 0")
        self.wait_s = float(wait_s)
        self.measurements: list[tuple[float, object]] = []
        self.estimates: list[object] = []
        self.stale = 0

    def on_measurement(self, now: float, item: object) -> None:
        self.measurements.append((now, item))

    def on_estimate(self, value: object) -> None:
        self.estimates.append(value)

    def ready(self, now: float) -> list[tuple[object, list[object]]]:
        """The measurements to use now, oldest first, each with the estimates that arrived
        for it (hand them to :meth:`ControllerCore.on_estimate` in order before its step;
        empty for one whose wait ran out)."""
        out: list[tuple[object, list[object]]] = []
        while self.measurements:
            arrived, item = self.measurements[0]
            if not self.estimates:
                if now - arrived < self.wait_s:
                    break
                self.stale += 1
            self.measurements.pop(0)
            out.append((item, self.estimates))
            self.estimates = []
        return out


class ControllerCore:
    """A controller with the enable switch, evaluated once per measurement.

    Parameters
    ----------
    controller : Controller
    coupling : (float, float), optional
        Torque-sub model (N·m/rad, N·m·s/rad) the adapter uses to fill ``surface_torque``.
    bit_speed_source : "measured" or "estimate"
        Where the bit speed comes from (see the module docstring).

    Attributes
    ----------
    enabled : bool or None
        The last ``controller/enable`` value, None before any.
    counts : dict of str to int
        ``measurements``, ``rejected_measurements``, ``enable_messages``, ``estimates``,
        ``rejected_estimates``.
    logs : list of (int, str)
        Log records for the adapter (once per incident).
    """

    def __init__(self, controller: Controller,
                 coupling: tuple[float, float] | None = None, *,
                 bit_speed_source: str = "measured") -> None:
        if bit_speed_source not in ("measured", "estimate"):
            raise ParameterError(f"bit_speed_source = {bit_speed_source!r}: must be measured "
                                 "or estimate")
        self.bit_speed_source = bit_speed_source
        #: the last valid bit_velocity_estimate (rad/s), None before any
        self.estimate: float | None = None
        self._bit_angle: float | None = None  # integral of the estimate, rad
        self._t_angle: float | None = None    # its time, s
        self._speed_used = 0.0                # the estimate used at that time, rad/s
        self.ctrl = controller
        #: (k, c) of the surface torque sub's section, for measurement_from_joint_state.
        self.coupling = coupling
        self.enabled: bool | None = None
        self.t_prev: float | None = None
        self.last: ControlOutput | None = None
        self.counts = {"measurements": 0, "rejected_measurements": 0, "enable_messages": 0,
                       "estimates": 0, "rejected_estimates": 0}
        self.logs: list[tuple[int, str]] = []
        self._bad_run = 0
        self._on = controller.on_interval(math.inf)
        self._off = controller.on_interval(-math.inf)

    def retune(self, controller: Controller, coupling: tuple[float, float] | None = None) -> None:
        """Use ``controller`` (new gains, set-point, limits) from the next command on.

        The enable switch carries over; a law with internal state (pid's integral, the
        filters of softspeed and ztorque) starts from a fresh state, since its state belongs
        to the gains it was built with.
        """
        if not controller.stateless:
            self._log(logging.INFO, f"{controller.name}: new parameters, internal state reset")
        self.ctrl = controller
        self.coupling = coupling
        self._on = controller.on_interval(math.inf)
        self._off = controller.on_interval(-math.inf)
        if self.enabled is not None and isinstance(controller, StatefulController):
            controller.force = self.enabled

    @property
    def reference(self) -> float:
        vd = self.ctrl.reference
        return math.nan if vd is None else float(vd)

    def on_enable(self, flag: bool) -> None:
        """``controller/enable``: applies from the next command."""
        self.counts["enable_messages"] += 1
        flag = bool(flag)
        if flag != self.enabled:
            self._log(logging.INFO, "controller enabled" if flag
                      else "controller disabled (open loop, u0)")
        self.enabled = flag
        if isinstance(self.ctrl, StatefulController):
            self.ctrl.force = flag  # a stateful law keeps its state and switches itself

    @property
    def uses_estimate(self) -> bool:
        return self.bit_speed_source == "estimate"

    def on_estimate(self, value: object) -> bool:
        """A ``bit_velocity_estimate`` (rad/s) received now; the next measurement uses it.
        Returns whether it was accepted (a finite number)."""
        v = None if isinstance(value, bool) or not isinstance(value, (int, float)) else value
        if v is None or not math.isfinite(v):
            self.counts["rejected_estimates"] += 1
            self._log(logging.WARNING, f"rejected bit_velocity_estimate {value!r}: must be a "
                      "finite number; keeping the last one")
            return False
        self.counts["estimates"] += 1
        self.estimate = float(v)
        return True

    def with_estimate(self, t: float, m: Measurement) -> Measurement:
        """``m`` with the bit speed and angle from the estimate (``estimate`` source).

        Raises
        ------
        ValueError
            No estimate has arrived yet.
        """
        if self.estimate is None:
            raise ParameterError("no bit_velocity_estimate yet (sensor.bit_speed_source = "
                                 "estimate)")
        if self._bit_angle is None or self._t_angle is None or t < self._t_angle:
            self._bit_angle = float(m.table_angle)  # untwisted at the start (or a restart)
        else:  # the speed used last held over the interval since (causal, as a sampled run)
            self._bit_angle += (t - self._t_angle) * self._speed_used
        self._t_angle, self._speed_used = t, self.estimate
        return m._replace(bit_speed=self.estimate, bit_angle=self._bit_angle)

    def _active(self, t: float) -> bool:
        if self.enabled is not None:
            return self.enabled
        if isinstance(self.ctrl, StatefulController):
            return bool(self.ctrl.active(t))
        bps = self.ctrl.breakpoints()
        return bool(bps) and t >= bps[0]

    def step(self, t: float, m: Measurement) -> ControlOutput:
        """The command for measurement ``m`` taken at time ``t`` (s)."""
        self.counts["measurements"] += 1
        if self._bad_run:
            self._log(logging.INFO, f"measurements valid again after {self._bad_run} rejected")
            self._bad_run = 0
        if self.enabled is None or not self.ctrl.stateless:
            # Stamp difference via integer ns: exact multiples of the period give exactly the
            # period (0.01, not 0.010000000000002), so stateful laws match the offline run.
            dt = 0.0 if self.t_prev is None else ns_to_s(s_to_ns(t) - s_to_ns(self.t_prev))
            if dt < 0:  # the plant restarted: start afresh
                self.ctrl.reset()
                dt = 0.0
            u = self.ctrl.update(t, dt, m)
        elif self.enabled:
            u = self._on(t, m)
        else:
            u = self._off(t, m)
        self.t_prev = t
        ref = self.reference
        self.last = ControlOutput(t, ref, m.bit_speed, ref - m.bit_speed, u, self._active(t))
        return self.last

    def reject(self, t: float, reason: str) -> ControlOutput:
        """A measurement that could not be used: hold the last command (u0 before any)."""
        self.counts["rejected_measurements"] += 1
        self._bad_run += 1
        if self._bad_run == 1:
            self._log(logging.WARNING, f"rejected measurement at t = {t:.3f} s: {reason}; "
                      "holding the last command")
        if self.last is not None:
            u = self.last.command
        else:
            u = self._off(t, Measurement(0.0, 0.0, 0.0, 0.0))
        return ControlOutput(t, self.reference, math.nan, math.nan, u, self._active(t))

    def _log(self, level: int, text: str) -> None:
        self.logs.append((level, text))

    def drain_logs(self) -> list[tuple[int, str]]:
        out, self.logs = self.logs, []
        return out
