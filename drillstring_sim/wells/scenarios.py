"""Well scenarios: a run of a distributed-string well as data (``config/wells/scenarios``).

The keys are those of the 4-disk scenarios (:mod:`drillstring_sim.scenario`), with the
plant parameters from a well preset, sampled control only, plus ``drive``: the start-up
drive of Aarsnes & Shor's ``MAIN.m`` (:class:`~drillstring_sim.wells.anchor.AnchorSpeedLoop`)::

    name: well_b_softspeed
    description: ...
    params_file: ../aarsnes_shor_well_b.yaml   # a well preset (string_model: distributed)
    duration: 120.0                            # s
    physics_step: 0.001                        # s, overrides the preset's
    control_period: 0.01                       # s
    plant: {cell_time: 0.001}                  # overrides of drillstring_plant parameters
    drive: {law: anchor_speed_loop, target: 6.283, kp: 38000.0, ki: 100000.0, lag: 1.0}
    controller: {controller: softspeed, vd: 6.283, t_on: 40.0, softspeed.kp: 498.3, ...}
    wob_schedule: [[0.0, 60000.0]]             # [t s, WOB N]

With only ``drive`` the drive runs throughout; with only ``controller`` the law runs
throughout (its ``u0`` before ``t_on``); with both, the drive runs until the law's
``t_on`` and hands over bumplessly (the law starts from the drive's last torque).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from drillstring_common.checks import positive
from drillstring_common.errors import ConfigError, DrillStringError
from drillstring_common.ros.params_file import load_params
from drillstring_common.ros.topics import CONTROLLER_FQN, PLANT_FQN
from drillstring_control.registry import ControllerSpec, is_stateful
from drillstring_sim.scenario import _check_schedule as check_schedule
from drillstring_sim.scenario import node_values
from drillstring_sim.wells.anchor import AnchorSpeedLoop
from drillstring_sim.wells.config import (
    DistributedPlantConfig,
    distributed_config_from_params,
)
from drillstring_sim.wells.plant import DistributedPlantCore, DistributedSample
from drillstring_sim.wells.runs import Drive, WellRun, controller_drive, run_well

WELL_SCENARIO_KEYS = frozenset({"name", "description", "params_file", "duration",
                                "physics_step", "control_period", "plant", "drive",
                                "controller", "wob_schedule"})
DRIVE_KEYS = frozenset({"law", "target", "kp", "ki", "lag"})


@dataclass(frozen=True)
class WellScenario:
    """One run of a well.

    Attributes
    ----------
    name, description : str
    plant : DistributedPlantConfig
    duration, control_period : float, s
    drive : dict or None        AnchorSpeedLoop arguments (target rad/s, kp, ki, lag s)
    controller : ControllerSpec or None   the law (the params file's drillstring_controller
        parameters under the scenario's ``controller:`` block)
    wob_schedule : tuple of (t s, WOB N)
    """

    name: str
    plant: DistributedPlantConfig
    duration: float
    control_period: float = 0.01
    drive: dict | None = None
    controller: ControllerSpec | None = None
    wob_schedule: tuple[tuple[float, float], ...] = ()
    description: str = ""

    def make_drive(self) -> Drive:
        """A fresh drive for one run (stateful laws start from scratch)."""
        first = None if self.drive is None else AnchorSpeedLoop(
            **{k: v for k, v in self.drive.items() if k != "law"}, dt=self.control_period)
        if self.controller is None:
            return first
        if first is None:
            return controller_drive(self.controller.build(), self.control_period)
        return HandOver(first, self.controller, self.control_period)


class HandOver:
    """A drive until the law's ``t_on``, then the law.

    The law is built at the switch; a law with state (integral, filter) is built with
    ``u0`` = the drive's last torque, so its integral starts there (bumpless).
    """

    def __init__(self, first: Drive, law: ControllerSpec, period: float) -> None:
        if law.t_on is None:
            raise ConfigError(f"controller {law.law!r} has no t_on: a drive hands over only to "
                              "a law that switches on")
        self.first, self.spec, self.t_on = first, law, law.t_on
        self.period = positive("control_period", period)
        self.second: Drive | None = None
        self.last = 0.0

    def __call__(self, t: float, s: DistributedSample) -> float:
        if t < self.t_on:
            self.last = self.first(t, s)
            return self.last
        if self.second is None:
            law = self.spec.build()
            if is_stateful(law):
                law = self.spec.with_values({"u0": self.last}).build()
            self.second = controller_drive(law, self.period)
        return self.second(t, s)


def load_well_scenario(path: str | Path) -> WellScenario:
    """Read a well scenario file; every error names the file and the key."""
    p = Path(path)
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except OSError as e:
        raise ConfigError(f"well scenario {str(p)!r}: {e.strerror or e}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{p}: not valid YAML: {e}") from None
    return well_scenario_from_mapping(doc, where=str(p), base_dir=p.parent)


def well_scenario_from_mapping(doc: Any, *, where: str = "<well scenario>",
                               base_dir: Path | None = None) -> WellScenario:
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: a well scenario must be a map of keys")
    unknown = sorted(set(doc) - WELL_SCENARIO_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown well-scenario key(s) {', '.join(unknown)}; "
                          f"valid: {', '.join(sorted(WELL_SCENARIO_KEYS))}")
    for key in ("name", "params_file", "duration"):
        if key not in doc:
            raise ConfigError(f"{where}: {key} is required")
    pf = Path(doc["params_file"])
    if not pf.is_absolute() and base_dir is not None:
        pf = base_dir / pf
    params = load_params(pf)
    plant_p = {**node_values(params, PLANT_FQN), **dict(doc.get("plant") or {})}
    if "physics_step" in doc:
        plant_p["physics_step"] = doc["physics_step"]
    plant = distributed_config_from_params(plant_p, where=f"{where}: plant")
    drive = doc.get("drive")
    if drive is not None:
        if not isinstance(drive, Mapping) or drive.get("law") != "anchor_speed_loop":
            raise ConfigError(f"{where}: drive = {drive!r}: must be a map with "
                              "law: anchor_speed_loop")
        extra = sorted(set(drive) - DRIVE_KEYS)
        if extra:
            raise ConfigError(f"{where}: drive: unknown key(s) {', '.join(extra)}; valid: "
                              f"{', '.join(sorted(DRIVE_KEYS))}")
        drive = dict(drive)
    ctrl = doc.get("controller")
    if ctrl is not None:
        if not isinstance(ctrl, Mapping):
            raise ConfigError(f"{where}: controller must be a map of parameters")
        ctrl = ControllerSpec.from_params({**node_values(params, CONTROLLER_FQN), **ctrl},
                                          where=f"{where}: controller")
    if drive is None and ctrl is None:
        raise ConfigError(f"{where}: give a drive, a controller or both")
    try:
        sc = WellScenario(
            name=str(doc["name"]), plant=plant, duration=positive("duration", doc["duration"]),
            control_period=positive("control_period", doc.get("control_period", 0.01)),
            drive=drive, controller=ctrl,
            wob_schedule=check_schedule(doc.get("wob_schedule") or ()),
            description=str(doc.get("description", "")),
        )
        sc.make_drive()  # every parameter checked now, not at run time
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    except (DrillStringError, TypeError, ValueError) as e:
        raise ConfigError(f"{where}: {e}") from None
    return sc


def run_well_scenario(sc: WellScenario, *, profile_period: float = 0.0,
                      plant: DistributedPlantConfig | None = None) -> WellRun:
    """Run a scenario from rest (``plant`` overrides its plant, e.g. another grid)."""
    cfg = plant or sc.plant
    core = DistributedPlantCore(replace(cfg, wob=0.0) if sc.wob_schedule else cfg)
    return run_well(core, sc.make_drive(), sc.duration, sc.control_period,
                    wob_schedule=sc.wob_schedule, profile_period=profile_period)
