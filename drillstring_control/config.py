"""Build a controller from parameters (node ``drillstring_controller`` of the params file).

Parameter names: ``controller`` (registry name), ``vd`` (rad/s), ``u0`` (N·m),
``t_on`` (s; ``.inf`` = never), ``torque_limit`` (N·m; 0 = none) and the
law's own, namespaced by its name (``pd.k1``, ``pd.k2``, ``pd.k3``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from drillstring_control.base import Controller, get_controller_class
from drillstring_control.constant import ConstantTorque
from drillstring_control.pd import PDController, PDGains
from drillstring_sim.errors import ConfigError, DrillStringError

COMMON = ("controller", "vd", "u0", "t_on", "torque_limit")
LAW_PARAMETERS = {"pd": ("pd.k1", "pd.k2", "pd.k3"), "constant": ()}
CONTROLLER_PARAMETERS = frozenset(COMMON) | {k for v in LAW_PARAMETERS.values() for k in v}

DEFAULTS: dict[str, Any] = {
    "controller": "pd",
    "vd": 6.0,
    "u0": 3450.0,
    "t_on": 0.0,
    "torque_limit": 0.0,
    "pd.k1": 500.0,
    "pd.k2": 300.0,
    "pd.k3": 200.0,
}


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
        limit = p["torque_limit"]
        if isinstance(limit, (int, float)) and not isinstance(limit, bool) and limit == 0:
            limit = None
        if cls is ConstantTorque:
            return ConstantTorque(u0=p["u0"])
        t_on = p["t_on"]
        if isinstance(t_on, str) and t_on.lower() in ("inf", ".inf", "never"):
            t_on = math.inf
        return PDController(
            gains=PDGains(p["pd.k1"], p["pd.k2"], p["pd.k3"]),
            vd=p["vd"],
            u0=p["u0"],
            t_on=t_on,
            torque_limit=limit,
        )
    except DrillStringError as e:
        raise ConfigError(f"{prefix}{e}") from None
