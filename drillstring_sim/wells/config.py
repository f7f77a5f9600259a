"""Configuration of the distributed-string plant, from the same flat parameters as the 4-disk one.

A plant parameter file selects its string model with ``string_model``: ``lumped`` (the
default, the paper's 4-disk chain, :func:`drillstring_sim.plant_config.plant_config_from_params`)
or ``distributed`` (this module); :mod:`drillstring_sim.plant_models` dispatches. A distributed plant's parameters (node
``drillstring_plant``; nested maps become dotted names)::

    string_model: distributed
    cells: 1000                      # elements of the lumped chain, or
    cell_time: 0.001                 # s: elements by travel time (then cells is ignored)
    section_names: [drill_pipe, bha] # surface first; each section's numbers under its name
    sections:
      drill_pipe: {length: 2270.0, od: 0.146529, id: 0.123024, density: 7850.0,
                   shear_modulus: 61.0e9}
      bha: {length: 230.0, od: ..., id: ..., density: ..., shear_modulus: ...,
            contact_od: ...}         # optional: diameter touching the wall
    top_drive: {inertia: 2900.0, damping: 0.0}
    wall: {law: threshold, mu_static: 0.3, mu_dynamic: 0.195, threshold_speed: 1.5,
           stribeck_decay: 0.9, gravity: 9.81, mud_density: 0.0}
    inclination: {md: [0.0, 500.0, 1600.0], angle: [0.0, 0.0, 1.0472]}   # m, rad
    bit: {radius: 0.108, inertia: 0.0, law: karnopp_stribeck, mu_static: 0.8,
          mu_dynamic: 0.45, stribeck_decay: 0.9, stick_band: 1.0e-6}
    damping_rate: 0.0833             # 1/s
    probes: {bha_top: 2270.0}        # named depths published between top drive and bit
    wob: 0.0                         # N; 0 = bit off bottom
    physics_step: 0.001              # and the plant's run-time settings as for lumped

The sections are named maps, not a list of maps: a ROS 2 parameter list holds scalars only
(rcl's rule, :mod:`drillstring_common.ros.params_file`), so ``section_names`` gives the order
and ``sections.<name>.<key>`` the numbers; the file loads as it is into rclpy.

Unknown names are errors, and every value is checked when the dataclasses are built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from drillstring_common.checks import finite, non_negative, positive
from drillstring_common.errors import ConfigError, DrillStringError
from drillstring_common.ros.params_file import load_params
from drillstring_common.ros.topics import PLANT_FQN
from drillstring_sim.physics.distributed_mesh import StringMesh
from drillstring_sim.physics.distributed_params import (
    Bit,
    DistributedString,
    InclinationProfile,
    Section,
    TopDrive,
    WallFriction,
)
from drillstring_sim.physics.friction import FrictionParams


@dataclass(frozen=True)
class DistributedPlantConfig:
    """Everything a distributed-string plant needs besides its inputs.

    Attributes
    ----------
    string : DistributedString
    cells : int
        Elements of the chain (resolution), shared out between sections by travel time.
    cell_time : float, s
        If > 0, build the grid by travel time instead (:meth:`StringMesh.at_cell_time`;
        ``cells`` is then ignored): ``physics_step / n`` gives the leapfrog its exact step.
    wob : float, N
        Weight on bit at start; 0 is a bit off bottom.
    physics_step, publish_period, initial_torque, watchdog_timeout, safe_torque,
    max_torque_command : as :class:`~drillstring_sim.plant_config.PlantConfig`
    """

    string: DistributedString
    cells: int = 1000
    cell_time: float = 0.0
    wob: float = 0.0
    physics_step: float = 1e-3
    publish_period: float = 0.01
    initial_torque: float = 0.0
    watchdog_timeout: float = 0.5
    safe_torque: float = 0.0
    max_torque_command: float = 1e6
    mesh: StringMesh = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.string, DistributedString):
            raise ConfigError(f"string = {self.string!r}: must be a DistributedString")
        for key, check in (("wob", non_negative), ("cell_time", non_negative),
                           ("physics_step", positive),
                           ("publish_period", positive), ("initial_torque", finite),
                           ("watchdog_timeout", positive), ("safe_torque", finite),
                           ("max_torque_command", positive)):
            object.__setattr__(self, key, check(key, getattr(self, key)))
        mesh = (StringMesh.at_cell_time(self.string, self.cell_time) if self.cell_time
                else StringMesh(self.string, self.cells))
        object.__setattr__(self, "mesh", mesh)

    @property
    def string_model(self) -> str:
        return "distributed"


_SECTION_KEYS = {f.name for f in fields(Section)}
_TOP_KEYS = {f"top_drive.{f.name}" for f in fields(TopDrive)}
_WALL_KEYS = {f"wall.{f.name}" for f in fields(WallFriction)}
_BIT_KEYS = ({f"bit.{k}" for k in ("radius", "inertia", "law")}
             | {f"bit.{f.name}" for f in fields(FrictionParams)})
_RUN_KEYS = {f.name for f in fields(DistributedPlantConfig)} - {"string", "mesh"}
DISTRIBUTED_PARAMETERS: frozenset[str] = frozenset(
    {"string_model", "section_names", "inclination.md", "inclination.angle",
     "damping_rate"} | _TOP_KEYS | _WALL_KEYS | _BIT_KEYS | _RUN_KEYS
)


#: name (or ``head.*``) -> description with the unit: what ``ros2 param describe`` shows.
PARAMETER_DOCS: dict[str, str] = {
    "section_names": "the string's sections, surface first (numbers under sections.<name>)",
    "sections.*": "a section's length, od, id (m), density (kg/m³), shear_modulus (Pa), "
                  "contact_od (m)",
    "probes.*": "depth of a joint published between top drive and bit (m); 0 m = torque sub",
    "top_drive.inertia": "top-drive inertia (kg·m²)",
    "top_drive.damping": "top-drive viscous damping to ground (N·m·s/rad)",
    "wall.law": "wall friction law: threshold, karnopp_stribeck or karnopp_coulomb",
    "wall.mu_static": "static wall friction coefficient",
    "wall.mu_dynamic": "dynamic wall friction coefficient",
    "wall.stribeck_decay": "Stribeck decay of the wall law (s/rad)",
    "wall.threshold_speed": "threshold law: speed below which the static level holds (rad/s)",
    "wall.gravity": "gravity (m/s²)",
    "wall.mud_density": "mud density for buoyancy (kg/m³)",
    "inclination.md": "survey stations, measured depth (m)",
    "inclination.angle": "inclination at the stations (rad)",
    "damping_rate": "distributed viscous damping rate (1/s)",
    "bit.radius": "bit radius (m)",
    "bit.inertia": "inertia lumped at the bit (kg·m²)",
    "bit.law": "rock-bit friction law: karnopp_stribeck or karnopp_coulomb",
    "bit.mu_static": "static rock-bit friction coefficient",
    "bit.mu_dynamic": "dynamic rock-bit friction coefficient",
    "bit.stribeck_decay": "rock-bit Stribeck decay (s/rad)",
    "bit.stick_band": "rock-bit Karnopp stick band (rad/s)",
    "cells": "elements of the chain (when cell_time is 0)",
    "cell_time": "grid by wave travel: one element per cell_time s (0: use cells)",
    "wob": "weight on bit at start (N); 0 = off bottom; step it on the wob topic",
    "physics_step": "largest integration step (s)",
    "publish_period": "period of joint_states and the velocity topics (s)",
    "initial_torque": "drive torque held before the first command (N·m)",
    "watchdog_timeout": "node time without a torque command before the safe torque (s)",
    "safe_torque": "drive torque applied while the watchdog has tripped (N·m)",
    "max_torque_command": "commands with a larger |u| are rejected (N·m)",
}


def distributed_config_from_params(params: Mapping[str, Any], *, where: str = ""
                                   ) -> DistributedPlantConfig:
    """Build a :class:`DistributedPlantConfig` from flat (dotted) parameter names.

    Raises
    ------
    ConfigError
        Unknown names, a missing string, or values that break a rule (the message names the
        parameter, the value and the rule, prefixed by ``where``).
    """
    prefix = f"{where}: " if where else ""
    names = set(params)
    named_sections = {k for k in names if k.startswith("sections.")}
    probes = {k for k in names if k.startswith("probes.") and k.count(".") == 1}
    unknown = sorted(names - DISTRIBUTED_PARAMETERS - probes - {
        k for k in named_sections if k.count(".") == 2 and k.split(".")[-1] in _SECTION_KEYS})
    if unknown:
        raise ConfigError(
            f"{prefix}unknown distributed-plant parameter(s) {', '.join(unknown)}; valid: "
            f"{', '.join(sorted(DISTRIBUTED_PARAMETERS))} and sections.<name>.<"
            f"{'|'.join(sorted(_SECTION_KEYS - {'name'}))}>, probes.<name>"
        )
    if params.get("string_model", "distributed") != "distributed":
        raise ConfigError(f"{prefix}string_model = {params['string_model']!r}: expected "
                          "'distributed' here")
    try:
        string = DistributedString(
            sections=_sections(params, named_sections, prefix),
            top_drive=TopDrive(**_group(params, "top_drive.")),
            wall=WallFriction(**_group(params, "wall.")),
            inclination=_inclination(params, prefix),
            bit=_bit(params),
            damping_rate=params.get("damping_rate", 0.0),
            probes=tuple((k[len("probes."):], params[k]) for k in sorted(probes)),
        )
        run = {k: params[k] for k in _RUN_KEYS if k in params}
        return DistributedPlantConfig(string=string, **run)
    except ConfigError as e:
        raise ConfigError(f"{prefix}{e}") from None
    except (DrillStringError, TypeError) as e:
        raise ConfigError(f"{prefix}{e}") from None


def distributed_plant_params(cfg: DistributedPlantConfig) -> dict[str, Any]:
    """Flat parameters that rebuild ``cfg`` exactly (the inverse of
    :func:`distributed_config_from_params`; a section's absent ``contact_od`` stays absent)."""
    st = cfg.string
    out: dict[str, Any] = {"string_model": "distributed",
                           "section_names": [sec.name for sec in st.sections]}
    for sec in st.sections:
        for f in fields(sec):
            v = getattr(sec, f.name)
            if f.name != "name" and v is not None:
                out[f"sections.{sec.name}.{f.name}"] = v
    for head, obj in (("top_drive", st.top_drive), ("wall", st.wall)):
        out.update((f"{head}.{f.name}", getattr(obj, f.name)) for f in fields(obj))
    out["inclination.md"] = list(st.inclination.md)
    out["inclination.angle"] = list(st.inclination.inclination)
    out.update({"bit.radius": st.bit.radius, "bit.inertia": st.bit.inertia,
                "bit.law": st.bit.law})
    out.update((f"bit.{f.name}", getattr(st.bit.friction, f.name))
               for f in fields(FrictionParams))
    out["damping_rate"] = st.damping_rate
    out.update((f"probes.{name}", depth) for name, depth in st.probes)
    out.update((k, getattr(cfg, k)) for k in sorted(_RUN_KEYS))
    return out


def load_well(path, *, fqn: str = PLANT_FQN) -> DistributedPlantConfig:
    """Read a well preset (a ROS 2 parameter file, ``config/wells/*.yaml``): the parameters
    it gives the plant node ``fqn`` (rcl's node matching)."""
    from drillstring_sim.scenario import node_values  # the scenario loader reads presets too

    values = node_values(load_params(path), fqn)
    if values.get("string_model") != "distributed":
        raise ConfigError(f"{path}: string_model is not 'distributed': not a well preset")
    return distributed_config_from_params(values, where=str(path))


# ---------------------------------------------------------------------------- helpers
def _group(params: Mapping[str, Any], head: str) -> dict[str, Any]:
    return {k[len(head):]: v for k, v in params.items() if k.startswith(head)}


def _sections(params, named: set[str], prefix: str) -> tuple[Section, ...]:
    order = params.get("section_names")
    if order is None:
        raise ConfigError(f"{prefix}no sections: give section_names with sections.<name>.*")
    if not isinstance(order, list) or not all(isinstance(n, str) for n in order):
        raise ConfigError(f"{prefix}section_names = {order!r}: must be a list of strings")
    listed = {k.split(".")[1] for k in named}
    stray = sorted(listed - set(order))
    if stray:
        raise ConfigError(f"{prefix}sections.{stray[0]}.*: {stray[0]!r} is not in section_names")
    return tuple(
        _section({"name": n, **_group(params, f"sections.{n}.")}, f"sections.{n}", prefix)
        for n in order
    )


def _section(raw: Mapping[str, Any], where: str, prefix: str) -> Section:
    missing = sorted(_SECTION_KEYS - {"contact_od"} - set(raw))
    if missing:
        raise ConfigError(f"{prefix}{where}: missing key(s) {', '.join(missing)}")
    return Section(**raw)


def _inclination(params, prefix: str) -> InclinationProfile:
    """Survey stations; an absent profile is a vertical well."""
    md = params.get("inclination.md", [0.0])
    ang = params.get("inclination.angle", [0.0])
    for key, v in (("inclination.md", md), ("inclination.angle", ang)):
        if not isinstance(v, list):
            raise ConfigError(f"{prefix}{key} = {v!r}: must be a list")
    return InclinationProfile(tuple(md), tuple(ang))


def _bit(params) -> Bit:
    g = _group(params, "bit.")
    fr = {k: g.pop(k) for k in [f.name for f in fields(FrictionParams)] if k in g}
    return Bit(friction=FrictionParams(**fr), **g)

