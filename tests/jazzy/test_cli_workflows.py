"""Every ROS workflow a Jazzy user runs against the rig (DDS backend), with the real ros2 CLI.

The rig's nodes run on the project's DDS backend (no ROS in their environment); the ``ros2``
commands run in a Jazzy environment on rmw_cyclonedds_cpp with loopback discovery. What the
CLI does to the rig is read back through the rig's own topics (``/diagnostics``,
``controller/state``) with the project's transport in the test process.
"""

from __future__ import annotations

import re
import time

import jazzy_env
import pytest
import yaml

from drillstring_common.ros import qos, topics

pytestmark = jazzy_env.needs_jazzy
PLANT = "/drillstring/drillstring_plant"
PAPER = str(jazzy_env.ROOT / "config" / "paper.yaml")
CONTROLLER = "/drillstring/drillstring_controller"


def ros2(domain, *args, timeout=30.0, check=True):
    return jazzy_env.ros2(*args, domain=domain, timeout=timeout, check=check)


def said(domain, *args, timeout=30.0):
    """What a ``ros2`` command printed, stdout and stderr (``param set`` reports failures on
    stderr and still exits 0)."""
    p = jazzy_env.ros2(*args, domain=domain, timeout=timeout)
    return p.stdout + p.stderr


def wait_nodes(domain, *names, timeout=30.0):
    """``ros2 node list`` until every name is there (discovery takes a moment)."""
    end = time.monotonic() + timeout
    out = ""
    while time.monotonic() < end:
        out = ros2(domain, "node", "list", "--no-daemon", "--spin-time", "2").stdout
        if all(n in out.split() for n in names):
            return out
    raise AssertionError(f"ros2 node list never showed {names}: {out!r}")


def test_graph_node_list_info_topics_and_types(domain, start_rig):
    start_rig()
    out = wait_nodes(domain, PLANT, CONTROLLER)
    assert out.split().count(PLANT) == 1
    info = ros2(domain, "node", "info", PLANT, "--no-daemon", "--spin-time", "2").stdout
    services = info.split("Service Servers:")[1].split("Service Clients:")[0]
    for srv in ("describe_parameters", "get_parameters", "get_parameter_types",
                "list_parameters", "set_parameters", "set_parameters_atomically"):
        assert f"{PLANT}/{srv}: rcl_interfaces/srv/" in services, info
    assert "/drillstring/joint_states: sensor_msgs/msg/JointState" in info
    assert "/rosout: rcl_interfaces/msg/Log" in info
    listed = ros2(domain, "topic", "list", "-t", "--no-daemon", "--spin-time", "2").stdout
    for spec in (topics.JOINT_STATES, topics.BIT_VELOCITY, topics.WOB, topics.TABLE_TORQUE):
        assert f"{spec.resolve()} [{spec.type_name}]" in listed, listed
    verbose = ros2(domain, "topic", "info", "-v", "/drillstring/bit_velocity", "--no-daemon",
                   "--spin-time", "2").stdout
    from drillstring_common.ros.typesupport import type_hash
    assert f"Topic type hash: {type_hash('std_msgs/msg/Float64')}" in verbose
    assert "Node name: drillstring_plant" in verbose and "Reliability: RELIABLE" in verbose


def test_echo_and_hz(domain, start_rig):
    start_rig()
    wait_nodes(domain, PLANT)
    echo = ros2(domain, "topic", "echo", "/drillstring/joint_states", "sensor_msgs/msg/JointState",
                "--once", timeout=40).stdout
    msg = yaml.safe_load(echo.split("---")[0])
    assert msg["name"] == ["rotary_table", "drill_pipe", "drill_collar", "bit"]
    assert len(msg["velocity"]) == 4
    out, err = jazzy_env.ros2_for(8, "topic", "hz", "/drillstring/bit_velocity", "--window",
                                  "300", domain=domain)
    rates = [float(r) for r in re.findall(r"average rate: ([0-9.]+)", out)]
    assert rates, out + err
    assert 95.0 < rates[-1] < 105.0, rates  # the plant publishes at 100 Hz in wall mode


@pytest.mark.parametrize("durability", ["volatile", "transient_local"])
def test_topic_pub_wob_reaches_the_plant(domain, start_rig, watch, durability):
    """`ros2 topic pub` publishes VOLATILE by default: the plant must take that as well as a
    latched value."""
    start_rig()
    diag = watch.subscribe("/diagnostics", topics.DIAGNOSTICS.type_name, qos.DEFAULT)
    watch.until(lambda: watch.diagnostics(), 30, "plant diagnostics")
    assert float(watch.diagnostics()[-1]["wob"]) == 30000.0
    p = ros2(domain, "topic", "pub", "--once", "--qos-durability", durability,
             "--max-wait-time-secs", "20", "/drillstring/wob", "std_msgs/msg/Float64",
             "{data: 20000.0}", timeout=40)
    assert p.returncode == 0
    watch.until(lambda: float(watch.diagnostics()[-1]["wob"]) == 20000.0, 10,
                f"plant WOB 20 kN after a {durability} ros2 topic pub")
    assert diag and watch.diagnostics()[-1]["rejected_wob"] == "0"


def test_latched_wob_published_before_the_plant_reaches_a_late_plant(domain, procs, start_rig,
                                                                    watch):
    pub = procs.ros2(domain, "wob_pub", "topic", "pub", "--qos-durability", "transient_local",
                     "--qos-depth", "1", "--times", "1", "--wait-matching-subscriptions", "0",
                     "--keep-alive", "60", "/drillstring/wob", "std_msgs/msg/Float64",
                     "{data: 12345.0}")
    time.sleep(3.0)  # the publisher has published its one sample before the plant exists
    start_rig(controller=False)
    watch.subscribe("/diagnostics", topics.DIAGNOSTICS.type_name, qos.DEFAULT)
    watch.until(lambda: watch.diagnostics() and
                float(watch.diagnostics()[-1]["wob"]) == 12345.0, 30,
                "the late plant taking the latched 12345 N")
    assert watch.diagnostics()[-1]["wob_messages"] == "1"  # once, not once per reader
    pub.kill()


def test_topic_pub_enable_switches_the_controller(domain, procs, watch):
    procs.rig(domain, "controller", "drillstring_control.nodes.controller", "--backend", "dds",
              "--ros-args", "--params-file", PAPER, "-p", "t_on:=.inf")
    procs.rig(domain, "plant", "drillstring_sim.nodes.plant", "--backend", "dds",
              "--time-mode", "wall", "--ros-args", "--params-file", PAPER)
    state = watch.subscribe("/drillstring/controller/state", topics.CONTROLLER_STATE.type_name,
                            qos.DEFAULT)
    watch.until(lambda: state, 30, "controller/state")
    assert state[-1].data[5] == 0.0  # t_on = inf: open loop
    ros2(domain, "topic", "pub", "--once", "--max-wait-time-secs", "20",
         "/drillstring/controller/enable", "std_msgs/msg/Bool", "{data: true}", timeout=40)
    watch.until(lambda: state[-1].data[5] == 1.0, 10, "the law enabled by ros2 topic pub")


def test_rosout_from_the_nodes(domain, start_rig):
    start_rig()
    wait_nodes(domain, PLANT, CONTROLLER)
    # late joiners get the last 10 s of /rosout (transient local), as from any rcl node
    out, err = jazzy_env.ros2_for(6, "topic", "echo", "/rosout", "--qos-durability",
                                  "transient_local", "--qos-reliability", "reliable",
                                  "--qos-depth", "1000", "--field", "name", domain=domain)
    names = set(re.findall(r"^(\S+)$", out, re.MULTILINE)) - {"---"}
    assert {"drillstring.drillstring_plant", "drillstring.drillstring_controller"} <= names, \
        out + err


def test_param_list_get_set_describe_dump_load(domain, start_rig, watch, tmp_path):
    start_rig()
    wait_nodes(domain, PLANT, CONTROLLER)
    state = watch.subscribe("/drillstring/controller/state", topics.CONTROLLER_STATE.type_name,
                            qos.DEFAULT)
    names = ros2(domain, "param", "list", CONTROLLER, "--no-daemon").stdout.split()
    assert {"vd", "pd.k1", "torque_limit", "controller", "use_sim_time"} <= set(names)
    assert "Double value is: 6.0" in ros2(domain, "param", "get", CONTROLLER, "vd",
                                          "--no-daemon").stdout
    # a new set-point takes effect on the next command: controller/state's reference
    watch.until(lambda: state and state[-1].data[1] == 6.0, 20, "reference 6.0")
    out = ros2(domain, "param", "set", CONTROLLER, "vd", "4.5", "--no-daemon").stdout
    assert "Set parameter successful" in out
    watch.until(lambda: state[-1].data[1] == 4.5, 10, "reference 4.5 after ros2 param set")
    # a torque limit saturates the very next commands
    ros2(domain, "param", "set", CONTROLLER, "torque_limit", "100.0", "--no-daemon")
    watch.until(lambda: abs(state[-1].data[4]) <= 100.0, 10, "|command| <= 100 N·m")
    # read-only, wrong type, invalid value: refused with rclpy's reasons, nothing changes
    refused = {
        ("controller", "pid"): "read-only",
        ("vd", "5"): "Wrong parameter type",
        ("pd.k1", "-1.0"): "k1",
    }
    for (name, value), words in refused.items():
        out = said(domain, "param", "set", CONTROLLER, name, value, "--no-daemon")
        assert "Setting parameter failed" in out and words in out, out
    out = said(domain, "param", "set", PLANT, "inertia", "[1.0, 2.0, 3.0, 4.0]", "--no-daemon")
    assert "Trying to set a read-only parameter: inertia." in out
    desc = ros2(domain, "param", "describe", PLANT, "inertia", "watchdog_timeout",
                "--no-daemon").stdout
    assert "kg·m²" in desc and "Read only: true" in desc and "Type: double array" in desc
    # dump, edit, load: the dynamic parameters round-trip, read-only ones are refused
    dump = ros2(domain, "param", "dump", CONTROLLER, "--no-daemon").stdout
    doc = yaml.safe_load(dump)
    params = doc[CONTROLLER]["ros__parameters"]
    assert params["vd"] == 4.5 and params["pd"]["k1"] == 500.0
    params["pd"]["k2"] = 250.0
    f = tmp_path / "ctrl.yaml"
    f.write_text(yaml.safe_dump(doc))
    out = said(domain, "param", "load", CONTROLLER, str(f), "--no-daemon")
    assert "Set parameter pd.k2 successful" in out and "controller failed" in out, out
    assert "Double value is: 250.0" in ros2(domain, "param", "get", CONTROLLER, "pd.k2",
                                            "--no-daemon").stdout


def test_remaps_log_level_and_the_params_file_under_rcl_rules(domain, procs, watch):
    """A node started as a launch file would start it: remapped topic, namespace, log level,
    a params file keyed /**/drillstring_plant, a node-prefixed -p for another node."""
    procs.rig(domain, "plant", "drillstring_sim.nodes.plant", "--backend", "dds",
              "--time-mode", "wall", "--ros-args", "--params-file", PAPER, "-r", "__ns:=/rig9",
              "-r", "joint_states:=js", "--log-level", "debug", "-p", "wob:=2.5e4",
              "-p", "drillstring_plant:safe_torque:=5.0", "--log-file-name", "plantlog")
    out = wait_nodes(domain, "/rig9/drillstring_plant")
    listed = ros2(domain, "topic", "list", "--no-daemon", "--spin-time", "2").stdout
    assert "/rig9/js" in listed.split() and "/rig9/joint_states" not in listed.split()
    got = ros2(domain, "param", "get", "/rig9/drillstring_plant", "wob", "--no-daemon").stdout
    assert "Double value is: 25000.0" in got  # 2.5e4: a double, as rcl types it
    # the node-prefixed -p is for /drillstring_plant (root namespace) only, as in rcl
    got = ros2(domain, "param", "get", "/rig9/drillstring_plant", "safe_torque",
               "--no-daemon").stdout
    assert "Double value is: 0.0" in got
    assert out
