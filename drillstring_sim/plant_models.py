"""The plant's string models behind one interface: the 4-disk chain and the distributed string.

A plant's parameters select its model with ``string_model``: ``lumped`` (the default: the
paper's 4-disk chain, :mod:`drillstring_sim.plant_config`, stepped by
:class:`~drillstring_sim.plant.Plant`) or ``distributed`` (a field-scale string,
:mod:`drillstring_sim.wells.config`, stepped by
:class:`~drillstring_sim.wells.plant.DistributedPlantCore`). Whatever steps a plant
(the plant node's core, the offline simulator, the launcher) goes through this module and
the :class:`PlantModel` interface, never through a model's own classes, so a third model is
one more entry in :data:`MODELS`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from drillstring_common.errors import ConfigError
from drillstring_common.measurement import Measurement
from drillstring_sim.plant import Plant
from drillstring_sim.plant_config import (
    PARAMETER_DOCS,
    PlantConfig,
    plant_config_from_params,
)
from drillstring_sim.plant_config import plant_parameter_specs as lumped_parameter_specs
from drillstring_sim.plant_config import plant_params as lumped_params
from drillstring_sim.wells.config import (
    PARAMETER_DOCS as DISTRIBUTED_DOCS,
)
from drillstring_sim.wells.config import (
    DistributedPlantConfig,
    distributed_config_from_params,
    distributed_plant_params,
)
from drillstring_sim.wells.plant import DistributedPlantCore

#: Either model's configuration (both carry physics_step, publish_period, wob,
#: initial_torque and the watchdog's and command limit's settings).
PlantSettings = PlantConfig | DistributedPlantConfig
STRING_MODEL = "string_model"
DEFAULT_MODEL = "lumped"
#: Settings that change while a plant node runs; the rest is fixed at start-up.
LIVE_PARAMETERS = frozenset({"watchdog_timeout", "safe_torque", "max_torque_command"})


class PlantSample(Protocol):
    """What a plant's ``sample()`` returns: one value per joint (``joint_names`` order),
    rad, rad/s and N·m; the drive and rock torques; WOB (N); the bit's mode."""

    t: float
    position: Sequence[float]
    velocity: Sequence[float]
    drive_torque: float
    bit_torque: float
    wob: float
    mode: int

    @property
    def effort(self) -> Sequence[float]: ...


class PlantModel(Protocol):
    """A plant with a held drive torque and WOB: what the node core and simulate() step."""

    cfg: PlantSettings
    torque: float
    wob: float
    joint_names: tuple[str, ...]

    @property
    def t(self) -> float: ...

    @property
    def mode(self) -> int: ...

    def set_torque(self, u: float) -> None: ...

    def set_wob(self, wob: float) -> None: ...

    def advance(self, t_end: float) -> None: ...

    def sample(self) -> PlantSample: ...

    def measurement(self) -> Measurement: ...

    def describe(self) -> dict[str, Any]: ...

    def counters(self) -> dict[str, int]: ...


@dataclass(frozen=True)
class StringModel:
    """One model: its configuration, its plant, and the parameter rules both ways.

    Attributes
    ----------
    name : str
        The ``string_model`` value.
    config_type, plant_type : type
    from_params : callable
        ``(flat params without string_model, *, where) -> config``.
    to_params : callable
        ``config -> flat params`` that rebuild it exactly.
    docs : dict
        Parameter name -> description with the unit (names not listed: a section's or a
        probe's, described by their prefix).
    control_modes : tuple of str
        The scenario control modes the model runs under, the default first (continuous
        control needs the 4-disk stepper's interval and affine-law interface).
    """

    name: str
    config_type: type
    plant_type: type
    from_params: Callable[..., Any]
    to_params: Callable[[Any], dict[str, Any]]
    docs: Mapping[str, Any]
    control_modes: tuple[str, ...]


MODELS: dict[str, StringModel] = {
    "lumped": StringModel("lumped", PlantConfig, Plant,
                          lambda p, *, where="": plant_config_from_params(p, where=where),
                          lumped_params, {k: d for k, (d, _ro) in PARAMETER_DOCS.items()},
                          ("continuous", "sampled")),
    "distributed": StringModel(
        "distributed", DistributedPlantConfig, DistributedPlantCore,
        lambda p, *, where="": distributed_config_from_params(
            {**p, STRING_MODEL: "distributed"}, where=where),
        distributed_plant_params, DISTRIBUTED_DOCS, ("sampled",)),
}


def model_named(name: object, *, where: str = "") -> StringModel:
    """The model registered as ``name``; an unknown one lists the valid names."""
    if not isinstance(name, str) or name not in MODELS:
        prefix = f"{where}: " if where else ""
        raise ConfigError(f"{prefix}{STRING_MODEL} = {name!r} is unknown; valid: "
                          f"{', '.join(MODELS)}")
    return MODELS[name]


def model_of(cfg: PlantSettings) -> StringModel:
    """The model a configuration belongs to."""
    for m in MODELS.values():
        if isinstance(cfg, m.config_type):
            return m
    raise ConfigError(f"plant configuration {cfg!r}: not one of {', '.join(MODELS)}")


def plant_config_for(params: Mapping[str, Any], *, where: str = "") -> PlantSettings:
    """The configuration of the model ``params`` select with ``string_model`` (default
    ``lumped``), from flat (dotted) parameter names.

    Raises
    ------
    ConfigError
        An unknown model, unknown names, or values that break a rule.
    """
    model = model_named(params.get(STRING_MODEL, DEFAULT_MODEL), where=where)
    rest = {k: v for k, v in params.items() if k != STRING_MODEL}
    return model.from_params(rest, where=where)


def plant_params(cfg: PlantSettings) -> dict[str, Any]:
    """Flat parameters that rebuild ``cfg`` (``string_model`` included for any model but
    the default one, so a 4-disk params file reads as it always did)."""
    model = model_of(cfg)
    out = dict(model.to_params(cfg))
    if model.name == DEFAULT_MODEL:
        out.pop(STRING_MODEL, None)
    else:
        out[STRING_MODEL] = model.name
    return out


def make_plant(cfg: PlantSettings, x0: Sequence[float] | None = None,
               t0: float = 0.0) -> PlantModel:
    """The plant of ``cfg``'s model, at rest (or at ``x0``) at ``t0`` (s)."""
    return model_of(cfg).plant_type(cfg, x0, t0)


def plant_parameter_specs(params: Mapping[str, Any] | None = None, *,
                          where: str = "") -> list[Any]:
    """The plant node's declared ROS parameters for the model ``params`` (the node's
    overrides) select.

    The 4-disk plant declares its fixed table (defaults: the paper's plant). A distributed
    plant's names depend on its sections and probes, so it declares those of the
    configuration the overrides build (defaults: the override values themselves, so their
    types match). Only :data:`LIVE_PARAMETERS` are writable while running.
    """
    from drillstring_common.ros.parameters import ParameterSpec

    params = dict(params or {})
    model = model_named(params.get(STRING_MODEL, DEFAULT_MODEL), where=where)
    specs = [ParameterSpec(STRING_MODEL, model.name,
                           f"string model: {' or '.join(MODELS)} (restart to change)",
                           read_only=True)]
    if model.name == DEFAULT_MODEL:
        return specs + lumped_parameter_specs()
    values = {**plant_params(plant_config_for(params, where=where)),
              **{k: v for k, v in params.items() if k != STRING_MODEL}}
    for name, value in values.items():
        if name == STRING_MODEL:
            continue
        doc = model.docs.get(name) or model.docs.get(name.split(".", 1)[0] + ".*", "")
        specs.append(ParameterSpec(name, list(value) if isinstance(value, tuple) else value,
                                   doc, read_only=name not in LIVE_PARAMETERS))
    return specs
