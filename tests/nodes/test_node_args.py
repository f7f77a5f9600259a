"""Command lines of the nodes: the --ros-args subset, WOB values, start-up errors (exit 2)."""

from __future__ import annotations

import math

import pytest

from drillstring_sim.errors import ConfigError
from drillstring_sim.nodes._ros_args import parse_ros_args, split_generic
from drillstring_sim.nodes.wob import parse_wob


def test_own_arguments_are_left_for_argparse():
    ra = parse_ros_args(["--time-mode", "sim", "--ros-args", "-p", "wob:=1.0", "--", "--x"])
    assert ra.rest == ["--time-mode", "sim", "--x"]
    assert ra.sources == [("param", "wob", 1.0)]


def test_later_source_wins(tmp_path):
    f1 = tmp_path / "a.yaml"
    f1.write_text("drillstring_plant:\n  ros__parameters:\n    wob: 1.0\n    safe_torque: 5.0\n"
                  "/**:\n  ros__parameters:\n    use_sim_time: true\n")
    f2 = tmp_path / "b.yaml"
    f2.write_text("drillstring_plant:\n  ros__parameters:\n    wob: 3.0\n")
    ra = parse_ros_args(["--ros-args", "-p", "wob:=0.5", "--params-file", str(f1),
                         "-p", "safe_torque:=7", "--ros-args", "--params-file", str(f2)])
    p = ra.parameters("drillstring_plant", "/drillstring")
    assert p == {"wob": 3.0, "safe_torque": 7, "use_sim_time": True}
    own, generic = split_generic(p)
    assert own == {"wob": 3.0, "safe_torque": 7} and generic == {"use_sim_time": True}
    # the same files, for another node: only the wildcard applies
    assert ra.parameters("drillstring_controller", "/drillstring") == {
        "wob": 0.5, "safe_torque": 7, "use_sim_time": True}


@pytest.mark.parametrize(
    "text, value",
    [("1", 1), ("1.5", 1.5), ("true", True), ("[1.0, 2.0]", [1.0, 2.0]), (".inf", math.inf),
     ("pd", "pd"), ("", "")],
)
def test_param_values_are_yaml(text, value):
    (src,) = parse_ros_args(["--ros-args", "-p", f"x:={text}"]).sources
    assert src == ("param", "x", value)


def test_a_bare_params_file_is_accepted(tmp_path):
    f = tmp_path / "p.yaml"
    ra = parse_ros_args(["--params-file", str(f), "--rate", "2"])
    assert ra.sources == [("file", str(f), None)] and ra.rest == ["--rate", "2"]


def test_namespace_and_node_remaps_later_wins():
    ra = parse_ros_args(["--ros-args", "-r", "__ns:=/a", "--remap", "__ns:=rig2",
                         "-r", "__node:=plant2"])
    assert ra.namespace == "/rig2" and ra.node_name == "plant2"


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--ros-args", "-p", "novalue"], "NAME:=VALUE"),
        (["--ros-args", "-p"], "missing"),
        (["--ros-args", "--enclave", "x"], "not supported"),
        (["--ros-args", "-r", "joint_states:=js"], "only __ns"),
        (["--ros-args", "-r", "__ns:=/1bad"], "__ns"),
        (["--ros-args", "-r", "__node:=a-b"], "__node"),
        (["--ros-args", "-p", "x:=[1,"], "YAML"),
    ],
)
def test_bad_ros_args_name_the_problem(argv, words):
    with pytest.raises(ConfigError, match=words):
        parse_ros_args(argv)


def test_missing_params_file_is_a_config_error(tmp_path):
    ra = parse_ros_args(["--ros-args", "--params-file", str(tmp_path / "nope.yaml")])
    with pytest.raises(ConfigError, match="nope.yaml"):
        ra.parameters("drillstring_plant", "/")


@pytest.mark.parametrize(
    "text, newtons",
    [("20kN", 20e3), ("20 kN", 20e3), ("20000", 20e3), ("20000N", 20e3), ("0.02MN", 20e3),
     ("2e4", 2e4), (" 15.5kN ", 15.5e3), ("0", 0.0), ("-0", 0.0), ("30KN", 30e3),
     (".5kN", 500.0)],
)
def test_wob_values(text, newtons):
    assert parse_wob(text) == newtons


@pytest.mark.parametrize(
    "text, words",
    [("-20kN", ">= 0"), ("nan", "NaN"), ("inf kN", "finite"), ("abc", "expected"),
     ("20 mN", "unknown unit"), ("20 lbf", "unknown unit"), ("", "expected"),
     ("1,5kN", "expected")],
)
def test_bad_wob_values(text, words):
    with pytest.raises(ValueError, match=words):
        parse_wob(text)


@pytest.mark.parametrize(
    "main_path, argv, words",
    [
        ("drillstring_sim.nodes.plant", ["--ros-args", "-p", "wob:=-5.0"], "wob"),
        ("drillstring_sim.nodes.plant", ["--ros-args", "-p", "bogus:=1"], "bogus"),
        ("drillstring_sim.nodes.plant", ["--ros-args", "-p", "physics_step:=0.003"],
         "publish_period"),
        ("drillstring_sim.nodes.plant", ["--duration", "1.005"], "--duration"),
        ("drillstring_sim.nodes.plant", ["--ros-args", "--params-file", "/nonexistent.yaml"],
         "nonexistent"),
        ("drillstring_control.nodes.controller", ["--ros-args", "-p", "pd.k1:=-1.0"], "k1"),
        ("drillstring_control.nodes.controller", ["--ros-args", "-p", "controller:=lqr"], "lqr"),
        ("drillstring_control.nodes.controller", ["--ros-args", "-p", "use_sim_time:=3"],
         "use_sim_time"),
        ("drillstring_sim.nodes.plant", ["--cpu", "4096"], "--cpu 4096"),
        ("drillstring_sim.nodes.plant", ["--cpu", "1-x"], "--cpu '1-x'"),
        ("drillstring_sim.nodes.plant", ["--cpu-dma-latency", "-1"], "--cpu-dma-latency"),
        ("drillstring_sim.nodes.plant", ["--time-mode", "lockstep", "--busy-wait"],
         "--busy-wait"),
        ("drillstring_control.nodes.controller", ["--rt-priority", "100"], "--rt-priority 100"),
        ("drillstring_sim.nodes.wob", ["garbage"], "garbage"),
        ("drillstring_sim.nodes.wob", ["-5kN"], ">= 0"),
        ("drillstring_sim.nodes.rig", ["no_such_scenario"], "no_such_scenario"),
        ("drillstring_sim.nodes.rig", ["--plant-args", "'--cpu 1"], "--plant-args"),
        ("drillstring_sim.nodes.rig", ["fig3_pd", "--duration", "1.005"], "publish"),
    ],
)
def test_startup_errors_exit_2_naming_the_parameter(main_path, argv, words, capsys):
    import importlib

    main = importlib.import_module(main_path).main
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and "error" in err and len(err.strip().splitlines()) == 1


def test_node_identity_for_nodes_without_parameters():
    from drillstring_sim.nodes._ros_args import node_identity

    rest, name, ns = node_identity(
        ["-o", "x.mcap", "--ros-args", "-r", "__ns:=/rig2", "-r", "__node:=rec2",
         "-p", "use_sim_time:=true"], "drillstring_recorder")
    assert (rest, name, ns) == (["-o", "x.mcap"], "rec2", "/rig2")
    assert node_identity(["a.mcap"], "drillstring_replay") == (["a.mcap"], "drillstring_replay",
                                                               None)
    with pytest.raises(ConfigError, match="has no parameter.*wob"):
        node_identity(["--ros-args", "-p", "wob:=1.0"], "drillstring_recorder")


@pytest.mark.parametrize("module", ["drillstring_sim.nodes.recorder",
                                    "drillstring_sim.nodes.replay"])
def test_recorder_and_replay_reject_unknown_ros_parameter(module, capsys):
    import importlib

    main = importlib.import_module(module).main
    assert main(["x.mcap", "--ros-args", "-p", "rate:=2"]) == 2
    err = capsys.readouterr().err
    assert "has no parameter(s) rate" in err and err.count("\n") == 1
