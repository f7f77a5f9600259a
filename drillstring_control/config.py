"""Build a controller from parameters (node ``drillstring_controller`` of the params file).

Parameter names: ``controller`` (registry name), ``vd`` (rad/s), ``u0`` (N·m),
``t_on`` (s; ``.inf`` = never), ``torque_limit`` (N·m; 0 = none), the actuator's
``actuator.slew_rate`` (N·m/s; 0 = none), ``actuator.lag`` (s; 0 = none),
``actuator.delay`` (s; 0 = none), the controller node's torque-sub model
``sensor.surface_stiffness`` (N·m/rad) and ``sensor.surface_damping`` (N·m·s/rad), and the law's own, namespaced by its name
(``pd.k1``, ``pid.ki``, ``softspeed.kp``, ``ztorque.impedance``, ...).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from drillstring_common.errors import ConfigError, DrillStringError
from drillstring_control.actuator import Actuated
from drillstring_control.base import Controller, get_controller_class
from drillstring_control.constant import ConstantTorque
from drillstring_control.pd import PDController, PDGains
from drillstring_control.pid import PIDController
from drillstring_control.softspeed import DEFAULT_I, DEFAULT_P, SoftSpeedController
from drillstring_control.ztorque import DEFAULT_TAU_F, ZTorqueController

COMMON = ("controller", "vd", "u0", "t_on", "torque_limit", "actuator.slew_rate",
          "actuator.lag", "actuator.delay", "sensor.surface_stiffness", "sensor.surface_damping")
LAW_PARAMETERS = {
    "pd": ("pd.k1", "pd.k2", "pd.k3"),
    "constant": (),
    "pid": ("pid.k1", "pid.k2", "pid.k3", "pid.ki"),
    "softspeed": ("softspeed.kp", "softspeed.ki"),
    "ztorque": ("ztorque.kp", "ztorque.ki", "ztorque.impedance", "ztorque.tau_f"),
}
CONTROLLER_PARAMETERS = frozenset(COMMON) | {k for v in LAW_PARAMETERS.values() for k in v}

DEFAULTS: dict[str, Any] = {
    "controller": "pd",
    "vd": 6.0,
    "u0": 3450.0,
    "t_on": 0.0,
    "torque_limit": 0.0,
    "actuator.slew_rate": 0.0,
    "actuator.lag": 0.0,
    "actuator.delay": 0.0,
    "sensor.surface_stiffness": 700.0,
    "sensor.surface_damping": 150.0,
    "pd.k1": 500.0,
    "pd.k2": 300.0,
    "pd.k3": 200.0,
    "pid.k1": 250.0,
    "pid.k2": 300.0,
    "pid.k3": 200.0,
    "pid.ki": 50.0,
    "softspeed.kp": DEFAULT_P,
    "softspeed.ki": DEFAULT_I,
    "ztorque.kp": ZTorqueController.kp,
    "ztorque.ki": DEFAULT_I,
    "ztorque.impedance": DEFAULT_P,
    "ztorque.tau_f": DEFAULT_TAU_F,
}


#: name -> (description with the unit, read-only): what ``ros2 param describe`` shows. The law
#: is chosen at start-up; every gain, the set-point and the limits may change while it runs.
PARAMETER_DOCS: dict[str, tuple[str, bool]] = {
    "controller": ("control law: pd, pid, softspeed, ztorque or constant (restart to change)",
                   True),
    "vd": ("desired speed Φ̇d (rad/s)", False),
    "u0": ("table torque before the law is switched on (N·m)", False),
    "t_on": ("switch-on time of the law (s; .inf = never)", False),
    "torque_limit": ("output saturation and anti-windup limit (N·m; 0 = none)", False),
    "actuator.slew_rate": ("largest rate of change of the drive torque (N·m/s; 0 = none)", False),
    "actuator.lag": ("first-order drive time constant (s; 0 = none)", False),
    "actuator.delay": ("measurement delay seen by the law (s; 0 = none)", False),
    "sensor.surface_stiffness": ("torque-sub model: first section's stiffness (N·m/rad)", False),
    "sensor.surface_damping": ("torque-sub model: first section's damping (N·m·s/rad)", False),
    "pd.k1": ("eq. 3 twist gain (N·m/rad)", False),
    "pd.k2": ("eq. 3 table-speed error gain (N·m·s/rad)", False),
    "pd.k3": ("eq. 3 bit-speed error gain (N·m·s/rad)", False),
    "pid.k1": ("twist gain (N·m/rad)", False),
    "pid.k2": ("table-speed error gain (N·m·s/rad)", False),
    "pid.k3": ("bit-speed error gain (N·m·s/rad)", False),
    "pid.ki": ("integral gain on the bit-speed error (N·m/rad)", False),
    "softspeed.kp": ("speed PI proportional gain, the pipe impedance ζ (N·m·s/rad)", False),
    "softspeed.ki": ("speed PI integral gain, Jt·ωs² (N·m/rad)", False),
    "ztorque.kp": ("speed-loop proportional gain (N·m·s/rad)", False),
    "ztorque.ki": ("speed-loop integral gain (N·m/rad)", False),
    "ztorque.impedance": ("pipe impedance ζ the torque feedback divides by (N·m·s/rad)", False),
    "ztorque.tau_f": ("time constant of the torque low-pass, the high-pass corner (s)", False),
}


def controller_parameter_specs(base: dict[str, Any] | None = None) -> list[Any]:
    """The controller node's declared ROS parameters, defaults from :data:`DEFAULTS` updated
    by ``base`` (e.g. the scenario's values)."""
    from drillstring_common.ros.parameters import ParameterSpec

    values = {**DEFAULTS, **(base or {})}
    return [ParameterSpec(name, values[name], desc, read_only=ro)
            for name, (desc, ro) in PARAMETER_DOCS.items()]


def _zero_is_none(v: Any) -> Any:
    if isinstance(v, (int, float)) and not isinstance(v, bool) and v == 0:
        return None
    return v


def surface_coupling_from_params(params: Mapping[str, Any], *, where: str = ""
                                 ) -> tuple[float, float]:
    """(k N·m/rad, c N·m·s/rad) of the surface torque sub's string section: the controller
    node computes ``surface_torque = k (φ_0 − φ_1) + c (ω_0 − ω_1)`` from joint_states."""
    from drillstring_common.checks import non_negative

    p = {**DEFAULTS, **params}
    try:
        return (non_negative("sensor.surface_stiffness", p["sensor.surface_stiffness"]),
                non_negative("sensor.surface_damping", p["sensor.surface_damping"]))
    except DrillStringError as e:
        raise ConfigError(f"{where + ': ' if where else ''}{e}") from None


def controller_from_params(params: Mapping[str, Any], *, where: str = "") -> Controller:
    """Controller described by flat parameter names (missing names take :data:`DEFAULTS`)."""
    prefix = f"{where}: " if where else ""
    unknown = sorted(set(params) - CONTROLLER_PARAMETERS)
    if unknown:
        raise ConfigError(
            f"{prefix}unknown controller parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(CONTROLLER_PARAMETERS))}"
        )
    p = {**DEFAULTS, **params}
    try:
        cls = get_controller_class(p["controller"]) if isinstance(p["controller"], str) else None
        if cls is None:
            raise ConfigError(f"controller = {p['controller']!r}: must be a string")
        ctrl = _law(cls, p)
        slew = _zero_is_none(p["actuator.slew_rate"])
        lag, delay = p["actuator.lag"], p["actuator.delay"]
        if slew is not None or lag != 0 or delay != 0:
            # The law keeps its own saturation (anti-windup); the drive has the same capacity.
            ctrl = Actuated(ctrl, torque_limit=_zero_is_none(p["torque_limit"]),
                            slew_rate=slew, lag=lag, delay=delay)
        return ctrl
    except DrillStringError as e:
        raise ConfigError(f"{prefix}{e}") from None


def _law(cls: type[Controller], p: dict[str, Any]) -> Controller:
    limit = _zero_is_none(p["torque_limit"])
    if cls is ConstantTorque:
        return ConstantTorque(u0=p["u0"])
    t_on = p["t_on"]
    if isinstance(t_on, str) and t_on.lower() in ("inf", ".inf", "never"):
        t_on = math.inf
    common = {"vd": p["vd"], "u0": p["u0"], "t_on": t_on, "torque_limit": limit}
    if cls is PDController:
        return PDController(gains=PDGains(p["pd.k1"], p["pd.k2"], p["pd.k3"]), **common)
    if cls is PIDController:
        return PIDController(gains=PDGains(p["pid.k1"], p["pid.k2"], p["pid.k3"]),
                             ki=p["pid.ki"], **common)
    if cls is SoftSpeedController:
        return SoftSpeedController(kp=p["softspeed.kp"], ki=p["softspeed.ki"], **common)
    return ZTorqueController(kp=p["ztorque.kp"], ki=p["ztorque.ki"],
                             impedance=p["ztorque.impedance"], tau_f=p["ztorque.tau_f"], **common)
