"""Params-file form of the distributed plant, the well presets and the well scenarios."""

from __future__ import annotations

from pathlib import Path

import pytest

from drillstring_common.errors import ConfigError
from drillstring_common.ros.params_file import parse_params
from drillstring_common.ros.topics import PLANT_FQN
from drillstring_sim.plant_config import PlantConfig
from drillstring_sim.plant_models import plant_config_for
from drillstring_sim.scenario import node_values
from drillstring_sim.wells.config import (
    DistributedPlantConfig,
    distributed_config_from_params,
    load_well,
)
from drillstring_sim.wells.scenarios import load_well_scenario, well_scenario_from_mapping

ROOT = Path(__file__).resolve().parents[2]
WELLS = ROOT / "config" / "wells"

PIPE = {"length": 1000.0, "od": 0.127, "id": 0.1086, "density": 7850.0,
        "shear_modulus": 79.3e9}
BHA = {"length": 100.0, "od": 0.17, "id": 0.07, "density": 7850.0, "shear_modulus": 79.3e9,
       "contact_od": 0.2}
BASE = {
    "string_model": "distributed",
    "cells": 40,
    "section_names": ["pipe", "bha"],
    **{f"sections.pipe.{k}": v for k, v in PIPE.items()},
    **{f"sections.bha.{k}": v for k, v in BHA.items()},
    "top_drive.inertia": 500.0,
    "wall.mu_static": 0.25,
    "wall.mu_dynamic": 0.2,
    "inclination.md": [0.0, 500.0],
    "inclination.angle": [0.0, 0.5],
    "bit.mu_static": 0.7,
    "probes.mid": 550.0,
    "wob": 20000.0,
}


@pytest.mark.parametrize("name", ["aarsnes_shor_well_a", "aarsnes_shor_well_b",
                                  "aarsnes_shor_synthetic"])
def test_presets_load(name):
    cfg = load_well(WELLS / f"{name}.yaml")
    assert isinstance(cfg, DistributedPlantConfig)
    assert cfg.string.joint_names[0] == "top_drive" and cfg.string.joint_names[-1] == "bit"
    assert cfg.mesh.substeps(cfg.physics_step) == 1  # the exact-step grid of the preset
    assert cfg.string.sections[0].name == "drill_pipe"


def test_flat_params_build_the_string():
    cfg = distributed_config_from_params(BASE)
    st = cfg.string
    assert [s.name for s in st.sections] == ["pipe", "bha"]
    assert st.sections[1].contact_radius == 0.1
    assert st.top_drive.inertia == 500.0 and st.wall.mu_static == 0.25
    assert st.bit.friction.mu_static == 0.7 and st.probes == (("mid", 550.0),)
    assert cfg.wob == 20000.0 and cfg.mesh.cells == 40


def test_section_order_is_section_names():
    flipped = distributed_config_from_params({**BASE, "section_names": ["bha", "pipe"]})
    assert [s.name for s in flipped.string.sections] == ["bha", "pipe"]
    assert flipped.string.sections[0].length == 100.0


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"wall.mu_statik": 0.3}, "unknown distributed-plant parameter.*wall.mu_statik"),
        # a list of maps is no ROS 2 parameter: the sections are named maps
        ({"sections": [PIPE]}, "unknown distributed-plant parameter.*sections"),
        ({"section_names": "pipe"}, "section_names = 'pipe': must be a list of strings"),
        ({"section_names": ["pipe"]}, r"sections.bha.\*: 'bha' is not in section_names"),
        ({"section_names": ["pipe", "bha", "hwdp"]}, "sections.hwdp: missing key"),
        ({"sections.pipe.colour": "red"}, "unknown distributed-plant parameter.*colour"),
        ({"sections.pipe.od": -1.0}, "section 'pipe': od"),
        ({"wall.law": "lugre"}, "wall.law = 'lugre' is unknown"),
        ({"cells": 1}, "cells = 1"),
        ({"wob": -5.0}, "wob"),
        ({"inclination.md": 5.0}, "inclination.md = 5.0: must be a list"),
        ({"probes.deep": 9000.0}, "beyond the string's length"),
        ({"string_model": "lumped"}, "expected 'distributed'"),
    ],
)
def test_bad_params_rejected_with_their_name(change, needle):
    with pytest.raises(ConfigError, match=needle):
        distributed_config_from_params({**BASE, **change}, where="test.yaml")


def test_error_names_the_file():
    with pytest.raises(ConfigError, match="^w.yaml: "):
        distributed_config_from_params({**BASE, "cells": 0}, where="w.yaml")


def test_string_model_selects_the_model():
    lumped = plant_config_for({"wob": 20000.0})
    assert isinstance(lumped, PlantConfig) and lumped.wob == 20000.0
    assert isinstance(plant_config_for({"string_model": "lumped"}), PlantConfig)
    assert isinstance(plant_config_for(BASE), DistributedPlantConfig)
    with pytest.raises(ConfigError, match="string_model = 'fem' is unknown"):
        plant_config_for({"string_model": "fem"})


def test_preset_text_round_trip():
    text = (WELLS / "aarsnes_shor_well_b.yaml").read_text(encoding="utf-8")
    doc = parse_params(text)
    cfg = plant_config_for(node_values(doc, PLANT_FQN))
    assert cfg == load_well(WELLS / "aarsnes_shor_well_b.yaml")


@pytest.mark.parametrize("path", sorted((WELLS / "scenarios").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_well_scenarios_load(path):
    sc = load_well_scenario(path)
    assert sc.duration > 0 and sc.control_mode == "sampled" and sc.controller.build()


@pytest.mark.parametrize(
    "doc, needle",
    [
        ({"name": "x", "params_file": "../paper.yaml", "duration": 1.0},
         "params_file must be a well preset"),
        ({"name": "x", "params_file": "aarsnes_shor_well_b.yaml", "duration": 1.0,
          "drive": {"law": "anchor_speed_loop"}}, "controller: speed_loop"),
        ({"name": "x", "params_file": "aarsnes_shor_well_b.yaml", "duration": 1.0,
          "controller": {"start_law": "bang_bang"}}, "start_law = 'bang_bang'"),
        ({"name": "x", "params_file": "aarsnes_shor_well_b.yaml", "duration": 1.0,
          "controller": {"controller": "constant", "start_law": "speed_loop"}},
         "'constant' has none"),
        ({"name": "x", "params_file": "aarsnes_shor_well_b.yaml", "duration": 1.0,
          "controller": {"controller": "pd", "pd.k9": 1.0}}, "pd.k9"),
        ({"name": "x", "params_file": "aarsnes_shor_well_b.yaml", "duration": 1.0,
          "wobble": 1}, "unknown scenario key"),
    ],
)
def test_bad_well_scenarios_rejected(doc, needle):
    with pytest.raises(ConfigError, match=needle):
        well_scenario_from_mapping(doc, where="s.yaml", base_dir=WELLS)
