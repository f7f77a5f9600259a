"""One plant interface, two string models: parameters both ways, the node's declared
parameters, and simulate() on the distributed string against a second path."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_common.errors import ConfigError
from drillstring_control.pd import PDController, PDGains
from drillstring_sim.plant import Plant
from drillstring_sim.plant_config import PLANT_PARAMETERS, PlantConfig
from drillstring_sim.plant_models import (
    LIVE_PARAMETERS,
    make_plant,
    model_of,
    plant_config_for,
    plant_parameter_specs,
    plant_params,
)
from drillstring_sim.scenario import Scenario, scenario_from_mapping
from drillstring_sim.simulate import simulate
from drillstring_sim.wells.config import DistributedPlantConfig, load_well
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import controller_drive, run_well

WELLS = Path(__file__).resolve().parents[1] / "config" / "wells"
PRESETS = sorted(WELLS.glob("*.yaml"))


def configs():
    return [PlantConfig(), replace(PlantConfig(), wob=12e3, integrator="expo"),
            *(load_well(p) for p in PRESETS)]


@pytest.mark.parametrize("cfg", configs(), ids=lambda c: model_of(c).name)
def test_params_rebuild_the_configuration(cfg):
    p = plant_params(cfg)
    assert plant_config_for(p) == cfg
    # the 4-disk params read as they always did (no string_model key); others name theirs
    assert ("string_model" in p) == isinstance(cfg, DistributedPlantConfig)


@pytest.mark.parametrize(("cfg", "plant_type"), [(PlantConfig(), Plant),
                                                 (load_well(PRESETS[0]), DistributedPlantCore)])
def test_one_interface_both_models(cfg, plant_type):
    plant = make_plant(cfg)
    assert type(plant) is plant_type
    plant.set_wob(20e3)
    plant.set_torque(9000.0)
    plant.advance(0.5)
    s = plant.sample()
    n = len(plant.joint_names)
    assert len(s.position) == len(s.velocity) == len(s.effort) == n
    assert s.effort[0] == s.drive_torque == 9000.0 and s.effort[-1] == s.bit_torque
    assert plant.t == s.t == 0.5 and plant.mode == s.mode
    m = plant.measurement()
    assert (m.table_speed, m.bit_speed) == (s.velocity[0], s.velocity[-1])
    assert set(plant.describe()) and set(plant.counters())


def test_unknown_string_model():
    with pytest.raises(ConfigError, match="string_model = 'fem' is unknown; valid: lumped"):
        plant_config_for({"string_model": "fem"}, where="node /x")
    with pytest.raises(ConfigError, match="string_model = 'fem'"):
        plant_parameter_specs({"string_model": "fem"})


def test_declared_parameters_of_the_4disk_plant():
    specs = {s.name: s for s in plant_parameter_specs({"wob": 1.0})}
    assert set(specs) == set(PLANT_PARAMETERS) | {"string_model"}
    assert specs["string_model"].default == "lumped" and specs["string_model"].read_only


def test_declared_parameters_of_a_well_follow_its_sections_and_probes():
    cfg = load_well(WELLS / "aarsnes_shor_well_b.yaml")
    given = {**plant_params(cfg), "cells": 200, "cell_time": 0.0}
    specs = {s.name: s for s in plant_parameter_specs(given)}
    assert set(specs) == set(given)
    assert specs["string_model"].default == "distributed"
    assert specs["probes.torque_sub"].default == 0.0 and "torque sub" in \
        specs["probes.torque_sub"].description
    assert specs["cells"].default == 200  # the override's own value and type (integer)
    assert {n for n, s in specs.items() if not s.read_only} == LIVE_PARAMETERS
    assert all(s.description for s in specs.values())


def _well_doc(**extra):
    return {"name": "w", "params_file": str(WELLS / "aarsnes_shor_well_b.yaml"),
            "duration": 2.0, "plant": {"cell_time": 0.01},
            "controller": {"controller": "pd", "vd": 8.0, "u0": 0.0, "t_on": 0.0,
                           "pd.k1": 0.0, "pd.k2": 3000.0, "pd.k3": 500.0},
            "wob_schedule": [[0.0, 30e3]], **extra}


def test_a_well_scenario_runs_sampled_by_default():
    sc = scenario_from_mapping(_well_doc())
    assert sc.control_mode == "sampled" and isinstance(sc.plant, DistributedPlantConfig)
    with pytest.raises(ConfigError, match="sampled control only"):
        replace(sc, control_mode="continuous")
    with pytest.raises(ConfigError, match="drive .* is a law.*start_law: speed_loop"):
        scenario_from_mapping(_well_doc(drive={"law": "anchor_speed_loop"}))
    with pytest.raises(ConfigError, match="unknown distributed-plant parameter.*integrator"):
        scenario_from_mapping(_well_doc(integrator="expo"))


def test_simulate_on_a_well_equals_run_well():
    # two paths over the same plant core: simulate()'s breakpoint loop on the interface and
    # well_runs.run_well's sample loop (PD: stateless, so both see the same commands)
    sc: Scenario = scenario_from_mapping(_well_doc())
    r = simulate(sc)
    law = PDController(gains=PDGains(0.0, 3000.0, 500.0), vd=8.0, u0=0.0, t_on=0.0)
    w = run_well(DistributedPlantCore(replace(sc.plant, wob=30e3)), controller_drive(law, 0.01),
                 2.0, 0.01)
    assert r.disk_names == w.joint_names and r.position.shape == w.position.shape
    np.testing.assert_allclose(r.velocity, w.velocity, rtol=1e-12, atol=1e-12)
    # (run_well holds the last command at its last sample instead of computing one)
    np.testing.assert_allclose(r.table_torque[:-1], w.drive_torque[:-1], rtol=1e-12, atol=1e-9)
    # effort: the drive torque held before each sample, the torque sub = the surface torque
    assert np.array_equal(r.effort[1:, 0], r.table_torque[:-1])
    np.testing.assert_allclose(r.effort[:, 1], w.surface_torque, rtol=1e-12, atol=1e-9)
    assert np.array_equal(r.effort[:, -1], r.bit_torque)
    assert r.meta["string_model"] == "distributed" and r.meta["cells"] > 0
