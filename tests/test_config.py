"""Parameter files and scenarios: the shipped files, and every kind of bad input."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from drillstring_common.errors import ConfigError
from drillstring_common.ros.params_file import load_params, parse_params
from drillstring_common.ros.topics import CONTROLLER_FQN, PLANT_FQN
from drillstring_control import PDController, registry
from drillstring_sim.plant_config import PlantConfig, plant_config_from_params
from drillstring_sim.scenario import PAPER_PARAMS_YAML, PRESETS, load_scenario, node_values, preset

ROOT = Path(__file__).resolve().parents[1]


def test_config_paper_yaml_is_the_embedded_default():
    assert (ROOT / "config" / "paper.yaml").read_text(encoding="utf-8") == PAPER_PARAMS_YAML


def test_paper_yaml_holds_table_1():
    doc = load_params(ROOT / "config" / "paper.yaml")
    # the keys are /**/<node>: they apply in any namespace, the rig's default one included
    assert node_values(doc, "/rig7/drillstring_plant") == node_values(doc, PLANT_FQN)
    plant = plant_config_from_params(node_values(doc, PLANT_FQN))
    assert plant == PlantConfig()
    c = plant.chain
    assert c.inertia == (910.0, 2800.0, 750.0, 450.0)
    assert c.stiffness == (700.0, 1080.0, 910.0) and c.damping == (150.0, 190.0, 180.0)
    assert (c.table_damping, c.bit_damping, c.bit_radius) == (410.0, 80.0, 0.15)
    assert (plant.friction.mu_static, plant.friction.mu_dynamic) == (0.8, 0.45)
    assert plant.wob == 30e3
    ctrl = registry.build(node_values(doc, CONTROLLER_FQN))
    assert isinstance(ctrl, PDController)
    assert (ctrl.gains.k1, ctrl.gains.k2, ctrl.gains.k3, ctrl.vd) == (500.0, 300.0, 200.0, 6.0)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_scenario_files_equal_presets(name):
    assert load_scenario(ROOT / "config" / "scenarios" / f"{name}.yaml") == preset(name)


def test_load_scenario_by_name():
    assert load_scenario("fig3_pd").controller.t_on == 33.0


def test_wildcard_and_qualified_names():
    doc = parse_params(
        "/**:\n  ros__parameters:\n    wob: 1.0\n"
        "drillstring_plant:\n  ros__parameters:\n    wob: 2.0\n"  # only /drillstring_plant
        "/rig1/drillstring_plant:\n  ros__parameters:\n    wob: 3.0\n"
    )
    assert doc.values_for("/drillstring_plant")["wob"] == 2.0
    assert doc.values_for("/rig1/drillstring_plant")["wob"] == 3.0
    assert doc.values_for(PLANT_FQN)["wob"] == 1.0


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"inertial": [1.0, 2.0]}, "unknown plant parameter.*inertial"),
        ({"inertia": [910.0, -2800.0, 750.0, 450.0]}, r"inertia\[1\].*> 0"),
        ({"stiffness": [700.0, 0.0, 910.0]}, r"stiffness\[1\].*> 0"),
        ({"inertia": "heavy"}, "inertia.*list"),
        ({"bit_radius": "0.15"}, "bit_radius.*real number"),
        ({"friction.mu_static": math.inf}, "mu_static.*finite"),
        ({"friction.law": "lugre"}, "friction law 'lugre' is unknown"),
        ({"wob": -1.0}, "wob.*>= 0"),
        ({"physics_step": 0.0}, "physics_step.*> 0"),
        ({"integrator": "rk45"}, "integrator.*unknown"),
    ],
)
def test_bad_plant_params(params, needle):
    with pytest.raises(ConfigError, match=needle):
        plant_config_from_params(params, where="paper.yaml")


@pytest.mark.parametrize(
    "params, needle",
    [
        ({"kp": 1.0}, "unknown controller parameter.*kp"),
        ({"controller": "lqr"}, "controller 'lqr' is unknown"),
        ({"pd.k1": -5.0}, "k1.*>= 0"),
        ({"vd": "fast"}, "vd.*real number"),
    ],
)
def test_bad_controller_params(params, needle):
    with pytest.raises(ConfigError, match=needle):
        registry.build(params)


def test_nan_in_params_file_rejected_by_the_plant():
    # rcl reads .nan as a double; the plant refuses it, naming the parameter
    doc = parse_params("/**:\n  ros__parameters:\n    wob: .nan\n", "f.yaml")
    with pytest.raises(ConfigError, match="wob.*finite"):
        plant_config_from_params(doc.values_for(PLANT_FQN))


@pytest.mark.parametrize(
    "text, needle",
    [
        ("drillstring_plant:\n  wob: 1.0\n", "ros__parameters"),
        ("- 1\n- 2\n", "map of node names"),
        ("a: [\n", "not valid YAML"),
    ],
)
def test_malformed_params_files(text, needle):
    with pytest.raises(ConfigError, match=needle):
        parse_params(text, "f.yaml")


def test_missing_params_file(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        load_params(tmp_path / "nope.yaml")


@pytest.mark.parametrize(
    "body, needle",
    [
        ("name: x\nduraton: 5\n", "unknown scenario key.*duraton"),
        ("name: x\nduration: -5\n", "duration.*> 0"),
        ("name: x\ncontrol_mode: magic\n", "control_mode"),
        ("name: x\nwob_schedule: [[10, 1], [5, 2]]\n", "strictly increase"),
        ("name: x\nwob_schedule: [[10, .nan]]\n", "finite"),
        ("name: x\nplant: {wob: .nan}\n", "wob"),
        ("duration: 5\n", "name is required"),
        ("name: x\nparams_file: missing.yaml\n", "missing.yaml"),
    ],
)
def test_bad_scenarios(tmp_path, body, needle):
    p = tmp_path / "s.yaml"
    p.write_text(body)
    with pytest.raises(ConfigError, match=needle):
        load_scenario(p)


def test_missing_scenario_names_presets(tmp_path):
    with pytest.raises(ConfigError, match="fig3_pd"):
        load_scenario(tmp_path / "nothing.yaml")
