"""The shipped Foxglove layout: what the builder makes, complete, and about the rig's topics."""

import json
import re
from pathlib import Path

import foxglove.layouts as fl
import pytest

from drillstring_common.ros import topics
from drillstring_sim.nodes._foxglove_layout import build_layout, layout_json, phase_plane_topic

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "config" / "foxglove" / "rig.json"
PHASE_PLANE_TOPIC = phase_plane_topic()


@pytest.fixture(scope="module")
def layout():
    return json.loads(SHIPPED.read_text(encoding="utf-8"))


def leaves(node):
    if isinstance(node, str):
        return [node]
    assert set(node) == {"first", "second", "direction", "splitPercentage"}
    assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
    return leaves(node["first"]) + leaves(node["second"])


def test_shipped_file_is_what_the_builder_makes():
    assert SHIPPED.read_text(encoding="utf-8") == layout_json(), (
        "regenerate: python -m drillstring_sim.nodes._foxglove_layout config/foxglove/rig.json")


def test_layout_has_the_keys_the_app_imports(layout):
    # the app's layout file: panel configs by id, a mosaic tree, variables, scripts, playback
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes",
                           "playbackConfig"}
    ids = leaves(layout["layout"])
    assert sorted(ids) == sorted(layout["configById"]), "every panel placed exactly once"
    assert len(ids) == len(set(ids))


def test_panel_types_are_the_sdk_models_own(layout):
    sdk_types = {json.loads(cls().to_json())["panelType"] for cls in (
        fl.PlotPanel, fl.StateTransitionsPanel, fl.DiagnosticsSummaryPanel,
        fl.DiagnosticsDetailPanel, fl.PublishPanel)}
    kinds = {pid.split("!")[0] for pid in layout["configById"]}
    assert kinds == sdk_types


def test_every_message_path_is_a_rig_topic_or_the_phase_plane_script(layout):
    rig = {spec.resolve(topics.DEFAULT_NAMESPACE) for spec in topics.ALL_TOPICS}
    text = json.dumps(layout["configById"])
    paths = re.findall(r'"(?:value|topicToRender|topicName)": "(/[^".\[{]+)', text)
    assert paths
    assert set(paths) <= rig | {PHASE_PLANE_TOPIC}
    # the panels the issue asks for
    for needed in ("/drillstring/table_velocity", "/drillstring/bit_velocity",
                   "/drillstring/controller/state", "/drillstring/table_torque",
                   "/drillstring/wob", "/diagnostics", PHASE_PLANE_TOPIC):
        assert needed in paths, needed
    cfg = layout["configById"]
    phase = cfg["Plot!phase_plane"]
    assert phase["xAxisVal"] == "custom"
    assert phase["xAxisPath"]["value"] == f"{PHASE_PLANE_TOPIC}.twist"
    mode = cfg["StateTransitions!mode"]["paths"][0]["value"]
    assert 'name=="drillstring_plant: plant"' in mode and 'key=="mode"' in mode
    pub = cfg["Publish!wob"]
    assert (pub["topicName"], pub["datatype"]) == ("/drillstring/wob", "std_msgs/msg/Float64")
    assert json.loads(pub["value"]) == {"data": 20000.0}


def test_phase_plane_script_reads_joint_states_and_writes_twist(layout):
    (script,) = layout["userNodes"].values()
    src = script["sourceCode"]
    assert 'inputs = ["/drillstring/joint_states"]' in src
    assert f'output = "{PHASE_PLANE_TOPIC}"' in src
    assert "p[p.length - 1] - p[0]" in src  # twist = bit angle - table angle


def test_layout_follows_the_namespace():
    text = json.dumps(build_layout("/rig2"))
    assert "/rig2/joint_states" in text and "/drillstring/" not in text
