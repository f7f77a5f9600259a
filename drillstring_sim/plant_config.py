"""Plant configuration: the chain, friction and the plant's run-time settings, from parameters.

Parameters use the names of the ROS 2 parameter file (``config/paper.yaml``,
node ``drillstring_plant``); nested maps there become dotted names
(``friction.mu_static``). Unknown names are errors.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from drillstring_common.checks import finite, non_negative, positive
from drillstring_common.errors import ConfigError, DrillStringError
from drillstring_sim.physics.friction import DEFAULT_FRICTION_LAW, FrictionParams, get_friction_law
from drillstring_sim.physics.model import DrillStringModel
from drillstring_sim.physics.params import ChainParams, paper_chain, paper_friction
from drillstring_sim.physics.stepper import DEFAULT_METHOD, METHODS


@dataclass(frozen=True)
class PlantConfig:
    """Everything the plant needs besides its inputs.

    Attributes
    ----------
    chain : ChainParams
    friction : FrictionParams
    friction_law : str
        Registry name (``karnopp_stribeck`` default, ``karnopp_coulomb``).
    wob : float, N
        Weight on bit at start.
    physics_step : float, s
        Largest integration step.
    publish_period : float, s
        Period of ``joint_states`` and the velocity topics.
    integrator : str
        Integration method name: ``rk4`` (the live default) or ``expo`` (exact for the linear part; see ``drillstring_sim.physics.stepper``).
    initial_torque : float, N·m
        Table torque held before the first command arrives.
    watchdog_timeout : float, s
        Node time without a torque command after which the safe torque is applied.
    safe_torque : float, N·m
        Torque applied while the watchdog has tripped.
    max_torque_command : float, N·m
        Commands with ``|u|`` above this are rejected as out of range.
    """

    chain: ChainParams = field(default_factory=paper_chain)
    friction: FrictionParams = field(default_factory=paper_friction)
    friction_law: str = DEFAULT_FRICTION_LAW
    wob: float = 30e3
    physics_step: float = 1e-3
    publish_period: float = 0.01
    integrator: str = DEFAULT_METHOD
    initial_torque: float = 0.0
    watchdog_timeout: float = 0.5
    safe_torque: float = 0.0
    max_torque_command: float = 1e6

    def __post_init__(self) -> None:
        get_friction_law(self.friction_law)
        if self.integrator not in METHODS:
            raise ConfigError(
                f"integrator = {self.integrator!r} is unknown; valid: {', '.join(sorted(METHODS))}"
            )
        object.__setattr__(self, "wob", non_negative("wob", self.wob))
        object.__setattr__(self, "physics_step", positive("physics_step", self.physics_step))
        object.__setattr__(self, "publish_period", positive("publish_period", self.publish_period))
        object.__setattr__(self, "initial_torque", finite("initial_torque", self.initial_torque))
        object.__setattr__(
            self, "watchdog_timeout", positive("watchdog_timeout", self.watchdog_timeout)
        )
        object.__setattr__(self, "safe_torque", finite("safe_torque", self.safe_torque))
        object.__setattr__(
            self, "max_torque_command", positive("max_torque_command", self.max_torque_command)
        )

    def model(self) -> DrillStringModel:
        return DrillStringModel(self.chain, self.friction, self.friction_law)


#: name -> (description with the unit, read-only): what ``ros2 param describe`` shows. Only the
#: watchdog's settings and the command limit change while the plant runs; the chain, the
#: friction and the integration are fixed at start-up (restart the plant to change them).
PARAMETER_DOCS: dict[str, tuple[str, bool]] = {
    "disk_names": ("joint names on joint_states, table first, bit last", True),
    "inertia": ("disk inertias, table first, bit last (kg·m²)", True),
    "stiffness": ("spring stiffness between neighbouring disks (N·m/rad)", True),
    "damping": ("damping between neighbouring disks (N·m·s/rad)", True),
    "table_damping": ("viscous damping of the table to ground, crt (N·m·s/rad)", True),
    "bit_damping": ("viscous damping of the bit to ground, crb (N·m·s/rad)", True),
    "bit_radius": ("bit radius Rb (m)", True),
    "friction.law": ("rock-bit friction law: karnopp_stribeck or karnopp_coulomb", True),
    "friction.mu_static": ("static rock-bit friction coefficient μs", True),
    "friction.mu_dynamic": ("dynamic rock-bit friction coefficient μd", True),
    "friction.stribeck_decay": ("Stribeck decay γ of μ(ω) = μd + (μs − μd) exp(−γ|ω|) (s/rad)",
                                True),
    "friction.stick_band": ("Karnopp stick band ζ (rad/s)", True),
    "wob": ("weight on bit at start (N); step it on the wob topic", True),
    "physics_step": ("largest integration step (s)", True),
    "publish_period": ("period of joint_states and the velocity topics (s)", True),
    "integrator": ("integration method: rk4, heun, euler or expo", True),
    "initial_torque": ("table torque held before the first command (N·m)", True),
    "watchdog_timeout": ("node time without a torque command before the safe torque (s)",
                         False),
    "safe_torque": ("table torque applied while the watchdog has tripped (N·m)", False),
    "max_torque_command": ("commands with a larger |u| are rejected (N·m)", False),
}

_CHAIN_KEYS = {f.name for f in fields(ChainParams)}
_FRICTION_KEYS = {f"friction.{f.name}" for f in fields(FrictionParams)} | {"friction.law"}
_PLANT_KEYS = {f.name for f in fields(PlantConfig)} - {"chain", "friction", "friction_law"}
PLANT_PARAMETERS: frozenset[str] = frozenset(_CHAIN_KEYS | _FRICTION_KEYS | _PLANT_KEYS)


def plant_params(cfg: PlantConfig) -> dict[str, Any]:
    """Flat parameters that rebuild ``cfg`` exactly (the inverse of
    :func:`plant_config_from_params`)."""
    out: dict[str, Any] = {}
    for f in fields(ChainParams):
        v = getattr(cfg.chain, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    out["friction.law"] = cfg.friction_law
    for f in fields(FrictionParams):
        out[f"friction.{f.name}"] = getattr(cfg.friction, f.name)
    for f in fields(PlantConfig):
        if f.name in _PLANT_KEYS:
            out[f.name] = getattr(cfg, f.name)
    return out


def plant_parameter_specs(base: PlantConfig | None = None) -> list[Any]:
    """The plant node's declared ROS parameters, defaults from ``base`` (the paper's plant)."""
    from drillstring_common.ros.parameters import ParameterSpec

    values = plant_params(base or PlantConfig())
    return [ParameterSpec(name, values[name], desc, read_only=ro)
            for name, (desc, ro) in PARAMETER_DOCS.items()]


def _as_tuple(key: str, value: Any) -> tuple:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{key} = {value!r}: must be a list")
    return tuple(value)


def plant_config_from_params(
    params: Mapping[str, Any], base: PlantConfig | None = None, *, where: str = ""
) -> PlantConfig:
    """Build a :class:`PlantConfig` from flat (dotted) parameter names over ``base``.

    Raises
    ------
    ConfigError
        Unknown parameter names, or values that break a rule (the message names the
        parameter, the value and the rule, prefixed by ``where``).
    """
    prefix = f"{where}: " if where else ""
    unknown = sorted(set(params) - PLANT_PARAMETERS)
    if unknown:
        raise ConfigError(
            f"{prefix}unknown plant parameter(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(PLANT_PARAMETERS))}"
        )
    base = base or PlantConfig()
    chain = {f.name: getattr(base.chain, f.name) for f in fields(ChainParams)}
    friction = {f.name: getattr(base.friction, f.name) for f in fields(FrictionParams)}
    top: dict[str, Any] = {
        f.name: getattr(base, f.name) for f in fields(PlantConfig) if f.name in _PLANT_KEYS
    }
    law = base.friction_law
    for key, value in params.items():
        if key in _CHAIN_KEYS:
            chain[key] = value if key in ("table_damping", "bit_damping", "bit_radius") else (
                _as_tuple(prefix + key, value)
            )
        elif key == "friction.law":
            law = value
        elif key.startswith("friction."):
            friction[key.split(".", 1)[1]] = value
        else:
            top[key] = value
    for key in ("integrator",):
        if not isinstance(top[key], str):
            raise ConfigError(f"{prefix}{key} = {top[key]!r}: must be a string")
    if not isinstance(law, str):
        raise ConfigError(f"{prefix}friction.law = {law!r}: must be a string")
    try:
        return PlantConfig(
            chain=ChainParams(**chain),
            friction=FrictionParams(**friction),
            friction_law=law,
            **top,
        )
    except ConfigError as e:
        raise ConfigError(f"{prefix}{e}") from None
    except DrillStringError as e:
        raise ConfigError(f"{prefix}{e}") from None
