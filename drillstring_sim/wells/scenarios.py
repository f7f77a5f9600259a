"""Well scenarios (``config/wells/scenarios``) run offline as :class:`~drillstring_sim.wells.runs.WellRun`.

A well scenario is a scenario (:mod:`drillstring_sim.scenario`: one file format, one loader)
whose ``params_file`` is a well preset (``string_model: distributed``), so ``drillstring-sim``
and ``drillstring-rig`` run it as well. Its start-up drive is a registered law like any
other: Aarsnes & Shor's ``MAIN.m`` speed loop is ``speed_loop``
(:mod:`drillstring_control.speedloop`), throughout (``controller: speed_loop``) or until a
law's ``t_on`` (``start_law: speed_loop``: the hand-over of
:mod:`drillstring_control.handover`)::

    name: well_b_softspeed
    params_file: ../aarsnes_shor_well_b.yaml   # a well preset
    duration: 120.0                            # s
    physics_step: 0.001                        # s, overrides the preset's
    control_period: 0.01                       # s
    controller: {controller: softspeed, start_law: speed_loop, u0: 0.0, vd: 10.47,
                 t_on: 30.0, speed_loop.kp: 38000.0, softspeed.kp: 996.5, ...}
    wob_schedule: [[0.0, 60000.0]]             # [t s, WOB N]

:func:`run_well_scenario` runs one through :func:`~drillstring_sim.wells.runs.run_well`, which
records what a well run needs beyond a :class:`~drillstring_sim.result.SimResult` (surface
torque, depth profiles for depth-time pictures).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from drillstring_common.errors import ConfigError
from drillstring_sim.scenario import Scenario, load_scenario, scenario_from_mapping
from drillstring_sim.wells.config import DistributedPlantConfig
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import WellRun, controller_drive, run_well


def _well(sc: Scenario, where: str) -> Scenario:
    if not isinstance(sc.plant, DistributedPlantConfig):
        raise ConfigError(f"{where}: params_file must be a well preset (string_model: "
                          "distributed), not the 4-disk chain's")
    return sc


def load_well_scenario(path: str | Path) -> Scenario:
    """Read a well scenario file (:func:`~drillstring_sim.scenario.load_scenario`, its plant
    a distributed string); every error names the file and the key."""
    return _well(load_scenario(path), str(path))


def well_scenario_from_mapping(doc: Mapping[str, Any], *, where: str = "<well scenario>",
                               base_dir: Path | None = None) -> Scenario:
    """A well scenario from a parsed file (:func:`~drillstring_sim.scenario.scenario_from_mapping`)."""
    return _well(scenario_from_mapping(doc, where=where, base_dir=base_dir), where)


def run_well_scenario(sc: Scenario, *, profile_period: float = 0.0,
                      plant: DistributedPlantConfig | None = None) -> WellRun:
    """Run a well scenario from rest under a fresh law (``plant`` overrides its plant, e.g.
    another grid); ``profile_period`` > 0 s records depth profiles."""
    cfg = plant or _well(sc, sc.name).plant
    core = DistributedPlantCore(replace(cfg, wob=0.0) if sc.wob_schedule else cfg)
    return run_well(core, controller_drive(sc.controller.build(), sc.control_period),
                    sc.duration, sc.control_period, wob_schedule=sc.wob_schedule,
                    profile_period=profile_period)
