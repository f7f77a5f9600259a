"""The registry of control laws, and controllers as data (:class:`ControllerSpec`).

Every law registers here by name (:data:`LAWS`); adding one is a module with the law (its
parameters, ``from_params``, ``to_params``, ``reference``) and its entry below. The flat
parameter names are those of the controller node ``drillstring_controller`` and of a
scenario's ``controller:`` block:

* ``controller``: the law's registry name (read-only on the node: restart to change);
* ``start_law``: ``none``, or a law that runs until ``t_on`` and hands over to the
  controller bumplessly (:class:`~drillstring_control.handover.HandOver`; e.g.
  ``speed_loop``, the drive's speed loop that brings a well up to speed), read-only;
* the shared ``vd``, ``u0``, ``t_on``, ``torque_limit`` (:data:`~drillstring_control.base.SHARED`),
  for the laws that take them;
* the drive's ``actuator.slew_rate``, ``actuator.lag``, ``actuator.delay`` (any non-zero
  one puts the law behind :class:`~drillstring_control.actuator.Actuated`);
* the controller node's torque-sub model ``sensor.surface_stiffness`` and
  ``sensor.surface_damping`` (what the node computes ``surface_torque`` with when
  joint_states has no ``torque_sub`` joint), and ``sensor.bit_speed_source`` (the bit speed
  the law reads: ``measured``, the bit joint, or ``estimate``, drillstring-observer's
  ``bit_velocity_estimate``);
* each law's own, under its name (``pd.k1``, ``pid.ki``, ``softspeed.kp``, ...).

A :class:`ControllerSpec` holds validated values, not a controller: each run builds a fresh
law from it, so no state carries over from one run to the next. A batch of runs that differ
only in the desired speed (the lanes of a stick-slip map) builds one law for all of them with
:meth:`ControllerSpec.build_lanes`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from drillstring_common.checks import non_negative
from drillstring_common.errors import ConfigError, DrillStringError, UnknownNameError
from drillstring_control import actuator
from drillstring_control.actuator import Actuated
from drillstring_control.base import (
    SHARED,
    T_ON,
    U0,
    VD,
    Controller,
    LawParameter,
    StatefulController,
)
from drillstring_control.constant import ConstantTorque
from drillstring_control.handover import START_LAW, HandOver
from drillstring_control.pd import PDController
from drillstring_control.pid import PIDController
from drillstring_control.softspeed import SoftSpeedController
from drillstring_control.speedloop import SpeedLoopController
from drillstring_control.ztorque import ZTorqueController

#: Every law, by registry name.
LAWS: dict[str, type[Controller]] = {
    cls.name: cls
    for cls in (PDController, ConstantTorque, PIDController, SoftSpeedController,
                ZTorqueController, SpeedLoopController)
}
#: ``start_law``'s values: none, or a law's name.
NO_START_LAW = "none"

CONTROLLER = LawParameter("controller", "pd",
                          f"control law: {', '.join(LAWS)} (restart to change)", read_only=True)
#: The controller node's torque-sub model: the first section's spring-damper.
SURFACE_STIFFNESS = LawParameter("sensor.surface_stiffness", 700.0,
                                 "torque-sub model: first section's stiffness (N·m/rad)")
SURFACE_DAMPING = LawParameter("sensor.surface_damping", 150.0,
                               "torque-sub model: first section's damping (N·m·s/rad)")

#: Where the controller node takes the bit speed from.
BIT_SPEED_SOURCES = ("measured", "estimate")
BIT_SPEED_SOURCE = LawParameter(
    "sensor.bit_speed_source", "measured",
    "bit speed the law reads: measured (joint_states' bit joint) or estimate "
    "(bit_velocity_estimate from drillstring-observer; the bit angle is its integral) "
    "(restart to change)", read_only=True)

#: Every parameter, in the order the controller node declares them.
PARAMETERS: tuple[LawParameter, ...] = (
    CONTROLLER, START_LAW, *SHARED, *actuator.PARAMETERS, SURFACE_STIFFNESS, SURFACE_DAMPING,
    BIT_SPEED_SOURCE,
    *(q for cls in LAWS.values() for q in cls.own),
)
#: Default value of every parameter, by name.
DEFAULTS: dict[str, Any] = {q.name: q.default for q in PARAMETERS}


def law_class(name: object) -> type[Controller]:
    """The law registered as ``name``; an unknown name lists the valid ones."""
    if not isinstance(name, str):
        raise ConfigError(f"controller = {name!r}: must be a law's name ({', '.join(LAWS)})")
    if name not in LAWS:
        raise UnknownNameError(f"controller {name!r} is unknown; valid: {', '.join(LAWS)}")
    return LAWS[name]


def complete(params: Mapping[str, Any], *, where: str = "") -> dict[str, Any]:
    """``params`` over :data:`DEFAULTS`; an unknown name is an error naming the valid ones."""
    unknown = sorted(set(params) - set(DEFAULTS))
    if unknown:
        raise ConfigError(f"{where + ': ' if where else ''}unknown controller parameter(s) "
                          f"{', '.join(unknown)}; valid: {', '.join(sorted(DEFAULTS))}")
    return {**DEFAULTS, **params}


def build(params: Mapping[str, Any], *, where: str = "") -> Controller:
    """A fresh controller from flat parameter values (missing names take their defaults).

    Raises
    ------
    ConfigError
        An unknown parameter name or law, or a value the law refuses; the message starts
        with ``where`` (e.g. the file or node) when given.
    """
    p = complete(params, where=where)
    try:
        cls = law_class(p["controller"])
        law = cls.from_params(p)
        start = p[START_LAW.name]
        if start != NO_START_LAW:
            if not isinstance(start, str) or start not in LAWS:
                raise UnknownNameError(f"{START_LAW.name} = {start!r}: must be "
                                       f"{NO_START_LAW} or a law ({', '.join(LAWS)})")
            # the start law runs from the first sample; the law, rebuilt at the hand-over,
            # starts from the start law's last torque
            law = HandOver(LAWS[start].from_params({**p, T_ON.name: 0.0}), law,
                           lambda u0: cls.from_params({**p, U0.name: u0}))
        return Actuated.around(law, p) if actuator.needs_drive(p) else law
    except DrillStringError as e:
        raise ConfigError(f"{where + ': ' if where else ''}{e}") from None


def to_params(ctrl: Controller) -> dict[str, Any]:
    """Complete flat parameter values that :func:`build` turns back into an equal controller
    (the torque-sub model at its defaults)."""
    return {**DEFAULTS, CONTROLLER.name: ctrl.name, **ctrl.to_params()}


def surface_coupling(params: Mapping[str, Any], *, where: str = "") -> tuple[float, float]:
    """(k N·m/rad, c N·m·s/rad) of the torque sub's section: the controller node computes
    ``surface_torque = k (φ_0 − φ_1) + c (ω_0 − ω_1)`` from joint_states."""
    p = complete(params, where=where)
    try:
        return (non_negative(SURFACE_STIFFNESS.name, p[SURFACE_STIFFNESS.name]),
                non_negative(SURFACE_DAMPING.name, p[SURFACE_DAMPING.name]))
    except DrillStringError as e:
        raise ConfigError(f"{where + ': ' if where else ''}{e}") from None


def bit_speed_source(params: Mapping[str, Any], *, where: str = "") -> str:
    """``measured`` or ``estimate``: where the controller node takes the bit speed from."""
    v = complete(params, where=where)[BIT_SPEED_SOURCE.name]
    if v not in BIT_SPEED_SOURCES:
        raise ConfigError(f"{where + ': ' if where else ''}{BIT_SPEED_SOURCE.name} = {v!r}: "
                          f"must be one of {', '.join(BIT_SPEED_SOURCES)}")
    return v


@dataclass(frozen=True)
class ControllerSpec:
    """A controller as data: complete, validated parameter values.

    Build one with :meth:`from_params` (a scenario's ``controller:`` block, a node's
    parameters) or :meth:`of` (a law object); :meth:`build` makes a fresh law each call.

    Attributes
    ----------
    items : tuple of (str, value)
        Every parameter of :data:`PARAMETERS` with its value, sorted by name.
    """

    items: tuple[tuple[str, Any], ...]

    @classmethod
    def from_params(cls, params: Mapping[str, Any] | None = None, *,
                    where: str = "") -> ControllerSpec:
        """Checked by building the law once (errors as :func:`build`)."""
        p = complete(params or {}, where=where)
        if isinstance(p[VD.name], np.ndarray):
            raise ConfigError(f"{where + ': ' if where else ''}vd = {p[VD.name]!r}: a "
                              "ControllerSpec holds one desired speed (build_lanes(vd) makes a "
                              "law with one per lane)")
        build(p, where=where)
        bit_speed_source(p, where=where)
        return cls(tuple(sorted(p.items())))

    @classmethod
    def of(cls, ctrl: Controller) -> ControllerSpec:
        """The values a law object was made with (its state, if any, is not data)."""
        if not isinstance(ctrl, Controller):
            raise ConfigError(f"controller = {ctrl!r}: must be a Controller or parameters")
        return cls.from_params(to_params(ctrl))

    def values(self) -> dict[str, Any]:
        """The parameter values, by name (a new dict)."""
        return dict(self.items)

    def with_values(self, changes: Mapping[str, Any], *, where: str = "") -> ControllerSpec:
        """The same values with ``changes`` applied (checked again)."""
        return ControllerSpec.from_params({**self.values(), **changes}, where=where)

    def build(self) -> Controller:
        """A fresh law, in its initial state."""
        return build(self.values())

    def build_lanes(self, vd) -> Controller:
        """A fresh law for L lanes run together: these values with one desired speed per lane.

        The laws' arithmetic is elementwise, so the one law takes measurements whose fields
        are (L,) arrays and returns one command per lane, each lane with its own state
        (integral, filter, drive); lane ``i`` computes what ``with_values({"vd": vd[i]})
        .build()`` computes for it alone. A law without a desired speed (``constant``)
        ignores ``vd``.

        Parameters
        ----------
        vd : (L,) array, rad/s
            Desired speed of each lane (1-D, finite).

        Raises
        ------
        ConfigError
            ``vd`` is not a 1-D array of finite numbers.
        """
        if not isinstance(vd, np.ndarray):
            raise ConfigError(f"vd = {vd!r}: build_lanes needs a 1-D numpy array, one desired "
                              "speed per lane (build() makes a law for one run)")
        return build({**self.values(), VD.name: vd})

    @property
    def law(self) -> str:
        return self.values()[CONTROLLER.name]

    @property
    def stateless(self) -> bool:
        """Whether the law keeps no state (continuous control can evaluate it)."""
        return self.build().stateless

    @property
    def reference(self) -> float | None:
        """The speed the law steers to (rad/s), None for laws without one."""
        return self.build().reference

    @property
    def t_on(self) -> float | None:
        """The law's switch-on time (s), None for laws that have none (``constant``)."""
        ctrl = self.build()
        if isinstance(ctrl, Actuated):
            ctrl = ctrl.inner
        return float(ctrl.t_on) if "t_on" in type(ctrl).shared else None

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which the law switches (``Controller.breakpoints``)."""
        return self.build().breakpoints()

    def __repr__(self) -> str:
        v = self.values()
        own = {k: x for k, x in v.items() if x != DEFAULTS[k] and k != CONTROLLER.name}
        return f"ControllerSpec({v[CONTROLLER.name]!r}, {own})"


def is_stateful(ctrl: Controller) -> bool:
    """Whether ``ctrl`` has a run-time enable switch of its own (``force``)."""
    return isinstance(ctrl, StatefulController)
