"""Command lines of the nodes: WOB values, start-up errors (exit 2, one line naming the
problem). The --ros-args rules themselves: tests/ros/test_ros_args.py."""

from __future__ import annotations

import pytest

from drillstring_sim.nodes.wob import parse_wob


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
        # ROS types are strict (as rclpy): an integer for a double is refused, named
        ("drillstring_sim.nodes.plant", ["--ros-args", "-p", "wob:=20000"], "Type.DOUBLE"),
        ("drillstring_sim.nodes.plant", ["--ros-args", "-r", "__ns:=rig2"], "absolute"),
        ("drillstring_sim.nodes.plant", ["--ros-args", "--bogus"], "--bogus"),
        ("drillstring_sim.nodes.plant", ["--cpu", "4096"], "--cpu 4096"),
        ("drillstring_sim.nodes.plant", ["--cpu", "1-x"], "--cpu '1-x'"),
        ("drillstring_sim.nodes.plant", ["--cpu-dma-latency", "-1"], "--cpu-dma-latency"),
        ("drillstring_sim.nodes.plant", ["--time-mode", "lockstep", "--busy-wait"],
         "--busy-wait"),
        ("drillstring_control.nodes.controller", ["--rt-priority", "100"], "--rt-priority 100"),
        ("drillstring_control.nodes.controller", ["--poll-us", "-5"], "--poll-us -5"),
        ("drillstring_sim.nodes.plant", ["--poll-us", "-1"], "--poll-us -1"),
        ("drillstring_sim.nodes.plant", ["--save-result", "/nonexistent/run.npz"],
         "/nonexistent"),
        ("drillstring_sim.nodes.rig", ["fig3_pd", "--poll-us", "-1"], "--poll-us -1"),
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


@pytest.mark.parametrize("module", ["drillstring_sim.nodes.recorder",
                                    "drillstring_sim.nodes.replay"])
def test_recorder_and_replay_reject_unknown_ros_parameter(module, capsys):
    import importlib

    main = importlib.import_module(module).main
    assert main(["x.mcap", "--ros-args", "-p", "rate:=2"]) == 2
    err = capsys.readouterr().err
    assert "has no parameter 'rate'" in err and err.count("\n") == 1
