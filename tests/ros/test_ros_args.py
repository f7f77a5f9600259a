"""--ros-args and parameter files with rcl's rules (each case worked out from rcl's sources and
checked against a Jazzy install: tests/jazzy/test_ros_args_vs_rclpy.py runs the same
command lines through real rclpy)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drillstring_common.errors import ConfigError
from drillstring_common.ros.params_file import (
    node_key_matches,
    parse_params,
    parse_value,
    rcl_value,
)
from drillstring_common.ros.ros_args import parse_ros_args

PLANT = "/drillstring/drillstring_plant"


def test_own_arguments_are_left_for_argparse():
    ra = parse_ros_args(["--time-mode", "sim", "--ros-args", "-p", "wob:=1.0", "--", "--x"])
    assert ra.rest == ["--time-mode", "sim", "--x"]
    assert ra.ros == ["--ros-args", "-p", "wob:=1.0", "--"]
    assert ra.overrides.values_for(PLANT) == {"wob": 1.0}


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("3e4", 30000.0),  # strtod: PyYAML's YAML 1.1 would say the string '3e4'
        ("5", 5), ("+5", 5), ("-0", 0), ("0x10", 16), ("010", 8),  # strtol, base 0
        ("08", 8.0),  # not octal, so strtol stops early; strtod reads it whole
        ("1.", 1.0), (".5", 0.5), ("1E3", 1000.0), ("-1e-6", -1e-6),
        (".inf", math.inf), ("-.inf", -math.inf), ("inf", math.inf), ("0x1p3", 8.0),
        ("99999999999999999999", 1e20),  # strtol overflows (ERANGE): strtod takes it
        ("1e400", "1e400"), ("1e-400", "1e-400"),  # strtod's ERANGE: the text stays
        ("on", True), ("Y", True), ("yes", True), ("TRUE", True), ("Off", False), ("n", False),
        ("TrUe", "TrUe"), ("1_000", "1_000"), ("_5", "_5"), ("0x", "0x"), ("~", "~"),
        ("2001-01-01", "2001-01-01"), ("a:b", "a:b"),
    ],
)
def test_scalars_are_typed_as_rcl_types_them(text, value):
    assert rcl_value(text) == value and type(rcl_value(text)) is type(value)


def test_nan_and_quotes():
    assert math.isnan(rcl_value(".nan")) and math.isnan(rcl_value("nan"))
    assert rcl_value("5", quoted=True) == "5" and rcl_value("true", quoted=True) == "true"
    assert parse_value("'5'", "-p") == "5" and parse_value('"yes"', "-p") == "yes"


@given(st.integers(-(2**63), 2**63 - 1))
def test_every_int64_is_an_integer(n):
    assert rcl_value(str(n)) == n and rcl_value(hex(n)) == n


@given(st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: x == 0 or abs(x) > 1e-300))
def test_every_repr_of_a_double_is_that_double(x):
    assert rcl_value(repr(x)) == x and type(rcl_value(repr(x))) is float


@pytest.mark.parametrize(
    ("text", "value"),
    [("[1, 2]", [1, 2]), ("[1.0, 2.5]", [1.0, 2.5]), ("[true, off]", [True, False]),
     ("[a, 'b']", ["a", "b"])],
)
def test_lists(text, value):
    assert parse_value(text, "-p") == value


@pytest.mark.parametrize(
    ("text", "words"),
    [("[1.0, 2]", "one type"), ("[1, a]", "one type"), ("[]", "no element type"),
     ("", "empty"), ("{a: 1}", "map"), ("[1,", "YAML"), ("[[1]]", "scalars")],
)
def test_bad_values_name_the_rule(text, words):
    with pytest.raises(ConfigError, match=words):
        parse_value(text, "-p x")


@pytest.mark.parametrize(
    ("key", "fqn", "matches"),
    [
        ("drillstring_plant", PLANT, False),  # bare: the node in the root namespace only
        ("drillstring_plant", "/drillstring_plant", True),
        ("/drillstring/drillstring_plant", PLANT, True),
        ("drillstring/drillstring_plant", PLANT, True),  # a leading / is implied
        ("/**", PLANT, True), ("/**", "/plant", True),
        ("/**/drillstring_plant", PLANT, True), ("/**/drillstring_plant", "/a/b/drillstring_plant", True),
        ("/**/drillstring_plant", "/drillstring_plant", True),
        ("/*/drillstring_plant", PLANT, True), ("/*/drillstring_plant", "/drillstring_plant", False),
        ("/drillstring/*", PLANT, True), ("/drillstring/*", "/drillstring/a/b", False),
        ("/*", PLANT, False), ("/other/drillstring_plant", PLANT, False),
    ],
)
def test_node_keys_match_as_rclpy_matches_them(key, fqn, matches):
    assert node_key_matches(key, fqn) is matches


def test_nested_node_keys_and_dotted_parameters():
    doc = parse_params(
        "drillstring:\n  drillstring_plant:\n    ros__parameters:\n"
        "      friction: {mu_static: 0.7, law: karnopp_coulomb}\n      wob: 2.0e4\n", "f.yaml")
    assert doc.node_keys == ("drillstring/drillstring_plant",)
    assert doc.values_for(PLANT) == {"friction.mu_static": 0.7,
                                     "friction.law": "karnopp_coulomb", "wob": 20000.0}


def test_one_store_in_command_line_order(tmp_path):
    # rcl merges every file and -p into one store: a node key keeps the place where it first
    # appeared, and a node takes the keys that match it in that order (later wins)
    f1 = tmp_path / "a.yaml"
    f1.write_text("/**:\n  ros__parameters:\n    wob: 1.0\n    safe_torque: 5.0\n"
                  f"{PLANT}:\n  ros__parameters:\n    wob: 2.0\n")
    f2 = tmp_path / "b.yaml"
    f2.write_text("/**:\n  ros__parameters:\n    wob: 3.0\n")
    ra = parse_ros_args(["--ros-args", "--params-file", str(f1), "-p", "safe_torque:=7.0",
                         "--ros-args", "--params-file", str(f2)])
    # /** is first in the store, the exact key after it: the exact key's 2.0 wins over the
    # later file's /** value 3.0 (and -p, also under /**, overwrote safe_torque there)
    assert ra.overrides.values_for(PLANT) == {"wob": 2.0, "safe_torque": 7.0}
    assert ra.overrides.values_for("/drillstring/drillstring_controller") == {
        "wob": 3.0, "safe_torque": 7.0}


def test_node_prefixed_param_is_for_that_node_in_the_root_namespace():
    ra = parse_ros_args(["--ros-args", "-p", "drillstring_plant:wob:=1.0"])
    assert ra.overrides.values_for(PLANT) == {}
    assert ra.overrides.values_for("/drillstring_plant") == {"wob": 1.0}


def test_a_bare_params_file_is_accepted(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    wob: 1.0\n")
    ra = parse_ros_args(["--params-file", str(f), "--rate", "2"])
    assert ra.rest == ["--rate", "2"] and ra.overrides.values_for(PLANT) == {"wob": 1.0}
    assert ra.ros == ["--ros-args", "--params-file", str(f), "--"]


def test_remaps():
    ra = parse_ros_args(["--ros-args", "-r", "__ns:=/a", "--remap", "__ns:=/rig2",
                         "-r", "__node:=plant2", "-r", "joint_states:=js",
                         "-r", "other:wob:=w2", "-r", "rostopic://bit_velocity:=/bv"])
    assert ra.namespace("/drillstring", "drillstring_plant") == "/a"  # the first rule wins
    assert ra.node_name("drillstring_plant") == "plant2"
    remap = ra.remap_name
    assert remap("joint_states", "plant2", "/a") == "/a/js"
    assert remap("/a/joint_states", "plant2", "/a") == "/a/js"  # rules match expanded names
    assert remap("wob", "plant2", "/a") == "/a/wob"  # the rule is for node 'other'
    assert remap("wob", "other", "/a") == "/a/w2"
    assert remap("bit_velocity", "plant2", "/a", "topic") == "/bv"
    assert remap("bit_velocity", "plant2", "/a", "service") == "/a/bit_velocity"
    assert parse_ros_args(["--ros-args", "-r", "__name:=n2"]).node_name("x") == "n2"


def test_logging_switches_and_enclave():
    ra = parse_ros_args(["--ros-args", "--log-level", "DEBUG", "--log-level",
                         "drillstring.drillstring_plant:=warn", "--log-file-name", "rig",
                         "--disable-rosout-logs", "--disable-stdout-logs",
                         "--disable-external-lib-logs", "-e", "/secure"])
    assert ra.log_levels == {"": 10, "drillstring.drillstring_plant": 30}
    assert (ra.rosout_logs, ra.stdout_logs, ra.external_lib_logs) == (False, False, False)
    assert ra.log_file_name == "rig" and ra.enclave == "/secure"


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--ros-args", "-p", "novalue"], "NAME:=VALUE"),
        (["--ros-args", "-p"], "missing"),
        (["--ros-args", "--foo"], "unknown ROS argument"),
        (["--ros-args", "-r", "__ns:=rig2"], "absolute"),
        (["--ros-args", "-r", "__ns:=/1bad"], "__ns"),
        (["--ros-args", "-r", "__node:=a-b"], "__node"),
        (["--ros-args", "-r", "a/b:c:=d"], "node prefix"),
        (["--ros-args", "-p", "x:=[1,"], "YAML"),
        (["--ros-args", "-p", "x:="], "empty"),
        (["--ros-args", "--log-level", "loud"], "level"),
        (["--ros-args", "--log-config-file", "x.conf"], "spdlog"),
        (["--ros-args", "-e", "relative"], "enclave"),
    ],
)
def test_bad_ros_args_name_the_problem(argv, words):
    with pytest.raises(ConfigError, match=words):
        parse_ros_args(argv)


def test_missing_params_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml"):
        parse_ros_args(["--ros-args", "--params-file", str(tmp_path / "nope.yaml")])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("a: 1\n", "map of node names"),
        ("ros__parameters: {a: 1}\n", "no node name"),
        ("n:\n  ros__parameters:\n    a:\n", "no value"),
        ("n:\n  ros__parameters:\n    a: [1, 2.0]\n", "one type"),
        ("n:\n  ros__parameters:\n    a: &x 1\n    b: *x\n", "aliases"),
        ("bad-name:\n  ros__parameters:\n    a: 1\n", "bad-name"),
        ("n:\n  ros__parameters: [1]\n", "map of parameters"),
    ],
)
def test_bad_params_files_name_line_and_rule(text, words):
    with pytest.raises(ConfigError, match=words):
        parse_params(text, "f.yaml")
