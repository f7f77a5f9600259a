"""The one controller interface every law implements, and the parameters a law declares.

A law is a small closed class: it declares its parameters once (:class:`LawParameter`: name,
default, description with the unit), builds itself from parameter values
(:meth:`Controller.from_params`) and turns itself back into them (:meth:`Controller.to_params`),
and states its reference speed (:attr:`Controller.reference`). The registry of laws by name
is :mod:`drillstring_control.registry`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from drillstring_common.checks import finite, finite_lanes
from drillstring_common.errors import ParameterError
from drillstring_common.measurement import Measurement
from drillstring_common.torque import AffineTorque


@dataclass(frozen=True)
class LawParameter:
    """One parameter of a law, by the name the controller node declares and a params file or a
    scenario's ``controller:`` block uses.

    Attributes
    ----------
    name : str
        Flat name: a shared one (``vd``), or the law's own under its name (``pd.k1``).
    default : float or str
    description : str
        What ``ros2 param describe`` shows, with the unit.
    read_only : bool
        Fixed at start-up (the law itself); everything else may change while it runs.
    """

    name: str
    default: float | str
    description: str
    read_only: bool = False


#: The parameters several laws share; a law lists those it takes in ``Controller.shared``.
VD = LawParameter("vd", 6.0, "desired speed Φ̇d (rad/s)")
U0 = LawParameter("u0", 3450.0, "table torque before the law is switched on (N·m)")
T_ON = LawParameter("t_on", 0.0, "switch-on time of the law (s; .inf = never)")
TORQUE_LIMIT = LawParameter("torque_limit", 0.0,
                            "output saturation and anti-windup limit (N·m; 0 = none)")
SHARED: tuple[LawParameter, ...] = (VD, U0, T_ON, TORQUE_LIMIT)


def number(p: Mapping[str, Any], q: LawParameter) -> float:
    """The value of parameter ``q`` in ``p`` as a float; not a finite number: an error naming
    the parameter (a law's own range checks follow in its constructor)."""
    return finite(q.name, p[q.name])


def switch_time(value: Any) -> float:
    """``t_on`` from a parameter value: a number, or ``inf`` / ``.inf`` / ``never``."""
    if isinstance(value, str) and value.strip().lower() in ("inf", ".inf", "never"):
        return math.inf
    return check_switch_time("t_on", value)


def limit_from_param(value: Any) -> float | None:
    """``torque_limit`` from a parameter value: 0 (or inf) means none."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value) \
            or value < 0:
        raise ParameterError(f"torque_limit = {value!r}: must be a number >= 0 (N·m; 0 = none)")
    return None if value == 0 or math.isinf(value) else float(value)


def shared_values(p: Mapping[str, Any]) -> dict[str, Any]:
    """The shared parameters as the laws' constructor arguments (vd, u0, t_on, torque_limit).

    ``vd`` may be a 1-D numpy array, one desired speed per lane of a batched run
    (:meth:`~drillstring_control.registry.ControllerSpec.build_lanes`): the laws' arithmetic
    is elementwise, so one law object serves all lanes, each with its own state.
    """
    return {"vd": finite_lanes(VD.name, p[VD.name]), "u0": number(p, U0),
            "t_on": switch_time(p["t_on"]), "torque_limit": limit_from_param(p["torque_limit"])}


def shared_params(law: Any) -> dict[str, Any]:
    """The inverse of :func:`shared_values` for a law with those four attributes (a law for
    lanes, with one ``vd`` per lane, is not one set of parameters: an error)."""
    if isinstance(law.vd, np.ndarray):
        raise ParameterError(f"vd = {law.vd!r}: a law for lanes (one vd per lane) has no "
                             "parameter values; its ControllerSpec has them")
    return {"vd": float(law.vd), "u0": float(law.u0), "t_on": float(law.t_on),
            "torque_limit": 0.0 if law.torque_limit is None else float(law.torque_limit)}


class Controller(ABC):
    """A table-torque law ``u = law(t, measurement)``.

    ``command(t, m)`` is a pure function of its arguments for stateless laws, so
    the law can be evaluated inside the integration (continuous control).
    ``update(t, dt, m)`` is the sampled-control entry point: it may advance internal
    state by ``dt`` (s) and returns the command; ``dt == 0`` recomputes the
    command without advancing state, ``dt < 0`` is an error.
    """

    #: Registry name (``pd``, ``constant``, ...).
    name: ClassVar[str] = ""
    #: True if ``command`` depends on no internal state (usable in continuous mode).
    stateless: ClassVar[bool] = True
    #: The shared parameters (:data:`SHARED` names) the law takes.
    shared: ClassVar[tuple[str, ...]] = ("vd", "u0", "t_on", "torque_limit")
    #: The law's own parameters, named ``<name>.<key>``.
    own: ClassVar[tuple[LawParameter, ...]] = ()

    @classmethod
    @abstractmethod
    def from_params(cls, p: Mapping[str, Any]) -> Controller:
        """The law from flat parameter values holding every name it takes (shared and own).

        Raises
        ------
        ParameterError
            A value of the wrong type or out of range, naming the parameter.
        """

    @abstractmethod
    def to_params(self) -> dict[str, Any]:
        """The values of the parameters the law takes; ``from_params`` of them is an equal law."""

    @property
    def reference(self) -> float | None:
        """The speed the law steers to (rad/s), None for laws without one."""
        return None

    @abstractmethod
    def command(self, t: float, m: Measurement) -> float:
        """Table torque in N·m at time ``t`` (s) for measurement ``m``."""

    def breakpoints(self) -> tuple[float, ...]:
        """Times (s) at which the law switches discontinuously (e.g. ``t_on``)."""
        return ()

    def on_interval(self, t_start: float) -> Callable[[float, Measurement], float]:
        """The law as it applies on an interval that starts at ``t_start`` (s).

        Continuous control integrates between breakpoints; a Runge-Kutta stage at
        the end of an interval must still see the interval's branch of a switched
        law, not the one after the switch. Laws without breakpoints return
        :meth:`command`.
        """
        return self.command

    def affine_law(self, t_start: float, n_disks: int) -> AffineTorque | None:
        """The law on the interval starting at ``t_start`` (s) as ``u = gain · x + offset``.

        ``x`` is the chain state ``(φ_0..φ_{N-1}, ω_0..ω_{N-1})`` of an ``n_disks`` chain
        (table first, bit last). Returns None when the law is not affine there (e.g. a
        saturating law), in which case integrators call :meth:`on_interval` instead. The
        default is None; laws that are affine say so, which lets the exponential
        integrator fold the feedback into the chain's linear dynamics.
        """
        return None

    def update(self, t: float, dt: float, m: Measurement) -> float:
        if not dt >= 0.0:
            raise ParameterError(f"dt = {dt!r} s: a controller update needs dt >= 0")
        return self.command(t, m)

    def reset(self) -> None:
        """Forget internal state (nothing for stateless laws)."""


def saturate(u: float, limit: float | None) -> float:
    """Clip ``u`` to ``[-limit, limit]`` N·m; ``None`` means no limit (arrays elementwise)."""
    if limit is None:
        return u
    if isinstance(u, np.ndarray):
        return np.clip(u, -limit, limit)
    return max(-limit, min(limit, u))


def where(cond, a, b):
    """``a if cond else b``, elementwise when ``cond`` is an array (batched lanes)."""
    if isinstance(cond, np.ndarray):
        return np.where(cond, a, b)
    return a if cond else b


class StatefulController(Controller):
    """Base of the laws with internal state (integrators, filters): sampled mode only.

    State advances in :meth:`update` only; :meth:`command` evaluates the law with the state
    as it is. ``force`` (None, True, False) overrides the ``t_on`` switch (the controller
    node's ``controller/enable``): True runs the law, False holds ``u0``.
    """

    stateless = False

    def __init__(self) -> None:
        self.force: bool | None = None
        self.reset()

    def active(self, t: float) -> bool:
        if self.force is not None:
            return self.force
        return t >= self.t_on

    def breakpoints(self) -> tuple[float, ...]:
        return (self.t_on,) if math.isfinite(self.t_on) else ()

    def update(self, t: float, dt: float, m: Measurement) -> float:
        if not dt >= 0.0:
            raise ParameterError(f"dt = {dt!r} s: a controller update needs dt >= 0")
        return self.advance(t, dt, m)

    @abstractmethod
    def advance(self, t: float, dt: float, m: Measurement) -> float:
        """Advance the state by ``dt`` (s; >= 0, checked) and return the command, N·m."""


def check_switch_time(name: str, value: object) -> float:
    """A switch-on time in s: any number but NaN (``inf`` = never); bools are refused."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ParameterError(f"{name} = {value!r}: must be a number of seconds (inf = never)")
    return float(value)


def check_limit(limit: float | None) -> float | None:
    """A torque limit as a law holds it: None (no limit) or a finite number > 0, N·m."""
    if limit is None:
        return None
    if isinstance(limit, bool) or not isinstance(limit, (int, float)) or not limit > 0 \
            or not math.isfinite(limit):
        raise ParameterError(f"torque_limit = {limit!r}: must be a finite number > 0 (N·m) "
                             "or None for none")
    return float(limit)
