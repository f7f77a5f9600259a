"""Scenarios: a run of the rig described as data (``config/scenarios/*.yaml``).

A scenario file names a ROS 2 parameter file for the plant and controller
(default: the packaged paper parameters) and adds what a run needs::

    name: fig3_pd
    description: PD switched on at 33 s
    params_file: ../paper.yaml        # relative to the scenario file; optional
    duration: 500.0                   # s
    physics_step: 0.01                # s, overrides the plant's (base step)
    integrator: expo                  # overrides the plant's (stepper method)
    control_mode: continuous          # or sampled (the default, and the only mode, for a
                                      # distributed string: string_model: distributed)
    control_period: 0.01              # s (sampled mode)
    controller: {controller: pd, t_on: 33.0}     # overrides of drillstring_controller params
    plant: {}                                    # overrides of drillstring_plant params
    wob_schedule: [[200.0, 20000.0], [350.0, 10000.0]]   # [t s, WOB N] steps after t = 0

``params_file`` may be a well preset (``config/wells/*.yaml``, ``string_model: distributed``):
the plant is then the distributed string (:mod:`drillstring_sim.plant_models`), run with any
registered controller, the start-up drive included (MAIN.m's speed loop ``speed_loop``, and
``start_law`` for its hand-over to a law at ``t_on``: :mod:`drillstring_sim.wells.scenarios`).

The paper's scenarios are also embedded (:data:`PRESETS`), so the main job
runs with no files at all; tests check the YAML files equal the presets.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from drillstring_common.checks import positive
from drillstring_common.errors import ConfigError
from drillstring_common.ros.params_file import ParamOverrides, load_params
from drillstring_common.ros.topics import CONTROLLER_FQN, PLANT_FQN
from drillstring_control.base import Controller
from drillstring_control.registry import ControllerSpec
from drillstring_sim.plant_config import PlantConfig
from drillstring_sim.plant_models import PlantSettings, model_of, plant_config_for

#: Parameters every ROS node has; not part of the plant's or the controller's configuration.
GENERIC_PARAMETERS = frozenset({"use_sim_time"})
CONTROL_MODES = ("continuous", "sampled")
SCENARIO_KEYS = frozenset(
    {
        "name",
        "description",
        "params_file",
        "duration",
        "physics_step",
        "integrator",
        "control_mode",
        "control_period",
        "controller",
        "plant",
        "wob_schedule",
    }
)


@dataclass(frozen=True)
class Scenario:
    """One run.

    Attributes
    ----------
    name : str
    plant : PlantConfig or DistributedPlantConfig
        The string (either model), initial WOB, physics step, publish period.
    controller : ControllerSpec
        The law as data (a law object given here is turned into its parameters); every run
        builds a fresh law from it (``controller.build()``), so a scenario carries no state.
    duration : float, s
    control_mode : "continuous" or "sampled"
        Continuous evaluates the law inside the integration (the paper's own
        simulation); sampled evaluates it every ``control_period`` and holds it.
    control_period : float, s
    wob_schedule : tuple of (t s, WOB N)
        Steps after t = 0, strictly increasing in time.
    description : str
    """

    name: str
    plant: PlantSettings = field(default_factory=PlantConfig)
    controller: ControllerSpec = field(default_factory=ControllerSpec.from_params)
    duration: float = 500.0
    control_mode: str = "continuous"
    control_period: float = 0.01
    wob_schedule: tuple[tuple[float, float], ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        if isinstance(self.controller, Controller):  # a law object: keep its parameters only
            object.__setattr__(self, "controller", ControllerSpec.of(self.controller))
        elif not isinstance(self.controller, ControllerSpec):
            raise ConfigError(f"controller = {self.controller!r}: must be a ControllerSpec "
                              "(or a Controller, taken as its parameters)")
        object.__setattr__(self, "duration", positive("duration", self.duration))
        object.__setattr__(self, "control_period", positive("control_period", self.control_period))
        if self.control_mode not in CONTROL_MODES:
            raise ConfigError(
                f"control_mode = {self.control_mode!r}: must be one of {', '.join(CONTROL_MODES)}"
            )
        model = model_of(self.plant)
        if self.control_mode not in model.control_modes:
            raise ConfigError(f"control_mode = {self.control_mode}: the {model.name} string "
                              f"runs under {' or '.join(model.control_modes)} control only")
        if self.control_mode == "continuous" and not self.controller.stateless:
            raise ConfigError(
                f"controller {self.controller.law!r} has internal state: use control_mode sampled"
            )
        object.__setattr__(self, "wob_schedule", _check_schedule(self.wob_schedule))

    def wob_at(self, t: float) -> float:
        """Weight on bit in effect at ``t`` (s), N."""
        wob = self.plant.wob
        for ts, w in self.wob_schedule:
            if t >= ts:
                wob = w
        return wob

    def with_overrides(self, **changes: Any) -> Scenario:
        return replace(self, **changes)


def _check_schedule(raw: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(raw, (list, tuple)):
        raise ConfigError(f"wob_schedule = {raw!r}: must be a list of [t, wob] pairs")
    out: list[tuple[float, float]] = []
    for i, item in enumerate(raw):
        if not isinstance(item, (list, tuple)) or len(item) != 2:
            raise ConfigError(f"wob_schedule[{i}] = {item!r}: must be a [t (s), wob (N)] pair")
        t, w = item
        for what, v in (("t", t), ("wob", w)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"wob_schedule[{i}].{what} = {v!r}: must be a finite number")
        if t < 0 or w < 0:
            raise ConfigError(f"wob_schedule[{i}] = {item!r}: t and wob must be >= 0")
        if out and t <= out[-1][0]:
            raise ConfigError(f"wob_schedule[{i}].t = {t!r}: times must strictly increase")
        out.append((float(t), float(w)))
    return tuple(out)


def packaged_params() -> ParamOverrides:
    """The paper's parameters as a parsed parameter file (embedded defaults)."""
    from drillstring_common.ros.params_file import parse_params

    return parse_params(PAPER_PARAMS_YAML, "<embedded paper.yaml>")


def node_values(params: ParamOverrides, fqn: str) -> dict[str, Any]:
    """The parameters a file gives the node ``fqn``, without the generic ones."""
    return {k: v for k, v in params.values_for(fqn).items() if k not in GENERIC_PARAMETERS}


def scenario_from_mapping(
    doc: Mapping[str, Any], *, where: str = "<scenario>", base_dir: Path | None = None
) -> Scenario:
    """Build a :class:`Scenario` from a parsed scenario file."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: a scenario must be a map of keys")
    if "drive" in doc:
        raise ConfigError(f"{where}: drive = {doc['drive']!r}: the start-up drive is a law, "
                          "set in the controller block: controller: speed_loop (MAIN.m's speed "
                          "loop throughout), or start_law: speed_loop (until the law's t_on, "
                          "then the law)")
    unknown = sorted(set(doc) - SCENARIO_KEYS)
    if unknown:
        raise ConfigError(
            f"{where}: unknown scenario key(s) {', '.join(unknown)}; "
            f"valid: {', '.join(sorted(SCENARIO_KEYS))}"
        )
    if "name" not in doc or not isinstance(doc["name"], str) or not doc["name"]:
        raise ConfigError(f"{where}: name is required and must be a non-empty string")
    if "params_file" in doc:
        pf = Path(doc["params_file"])
        if not pf.is_absolute() and base_dir is not None:
            pf = base_dir / pf
        params = load_params(pf)
    else:
        params = packaged_params()
    for key in ("plant", "controller"):
        if key in doc and not isinstance(doc[key], Mapping):
            raise ConfigError(f"{where}: {key} must be a map of parameter overrides")
    plant_p = {**node_values(params, PLANT_FQN), **dict(doc.get("plant") or {})}
    for key in ("physics_step", "integrator"):
        if key in doc:
            plant_p[key] = doc[key]
    ctrl_p = {**node_values(params, CONTROLLER_FQN), **dict(doc.get("controller") or {})}
    plant = plant_config_for(plant_p, where=f"{where}: plant")
    controller = ControllerSpec.from_params(ctrl_p, where=f"{where}: controller")
    # the 4-disk chain's default is the paper's continuous law; a distributed string's sampled
    default_mode = model_of(plant).control_modes[0]
    if doc.get("control_mode", default_mode) == "continuous" and "control_period" in doc:
        raise ConfigError(f"{where}: control_period = {doc['control_period']!r} has no effect "
                          "in continuous control mode: set control_mode: sampled, or drop it")
    kwargs: dict[str, Any] = {"control_mode": default_mode}
    for key in ("duration", "control_mode", "control_period", "description"):
        if key in doc:
            kwargs[key] = doc[key]
    try:
        return Scenario(
            name=doc["name"],
            plant=plant,
            controller=controller,
            wob_schedule=doc.get("wob_schedule") or (),
            **kwargs,
        )
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    except ValueError as e:
        raise ConfigError(f"{where}: {e}") from None


def load_scenario(path_or_name: str | Path) -> Scenario:
    """A scenario from a YAML file, or a preset by name (``fig3_pd``)."""
    s = str(path_or_name)
    if s in PRESETS and not Path(s).exists():
        return preset(s)
    p = Path(s)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        names = ", ".join(sorted(PRESETS))
        raise ConfigError(
            f"scenario {s!r}: {e.strerror or e} (not a file; presets are: {names})"
        ) from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ConfigError(f"{p}: not valid YAML: {e}") from None
    return scenario_from_mapping(doc, where=str(p), base_dir=p.parent)


def preset(name: str) -> Scenario:
    if name not in PRESETS:
        raise ConfigError(f"scenario preset {name!r} is unknown; valid: {', '.join(sorted(PRESETS))}")
    return scenario_from_mapping(PRESETS[name], where=f"<preset {name}>")


#: Text of ``config/paper.yaml`` (Table 1 of Lin & Liu); a test keeps the two identical.
PAPER_PARAMS_YAML = (Path(__file__).with_name("paper_params.yaml")).read_text(encoding="utf-8")

PRESETS: dict[str, dict[str, Any]] = {
    "fig2_open_loop": {
        "name": "fig2_open_loop",
        "description": "Fig. 2: open loop, u0 = 3450 N·m, WOB 30 kN, from rest",
        "duration": 200.0,
        "physics_step": 0.01,
        "integrator": "expo",
        "controller": {"controller": "constant", "u0": 3450.0},
    },
    "fig3_pd": {
        "name": "fig3_pd",
        "description": "Fig. 3/4: u0 = 3450 N·m, PD (eq. 3) switched on at 33 s, WOB 30 kN",
        "duration": 500.0,
        "physics_step": 0.01,
        "integrator": "expo",
        "controller": {"controller": "pd", "u0": 3450.0, "t_on": 33.0},
    },
    "fig5_wob_steps": {
        "name": "fig5_wob_steps",
        "description": "Fig. 5/6: as fig3, WOB 30 -> 20 -> 10 kN at 200 s and 350 s",
        "duration": 500.0,
        "physics_step": 0.01,
        "integrator": "expo",
        "controller": {"controller": "pd", "u0": 3450.0, "t_on": 33.0},
        "wob_schedule": [[200.0, 20000.0], [350.0, 10000.0]],
    },
}
