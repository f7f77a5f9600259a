"""Two paths: the project's reading of --ros-args and parameter files against real rclpy.

For each command line, a Jazzy rclpy node (named and placed as the rig's plant) reports its
name, namespace, the parameter overrides rcl gave it (with their types) and the names it
resolves for a few topics; the project's parser must report the same.
"""

from __future__ import annotations

import json
import math
import subprocess

import jazzy_env
import pytest

from drillstring_common.errors import ConfigError
from drillstring_common.ros import names
from drillstring_common.ros.ros_args import parse_ros_args

pytestmark = jazzy_env.needs_jazzy

PROBE = r'''
import json, sys, math
import rclpy
from rclpy.node import Node
try:
    rclpy.init(args=["probe", *sys.argv[1:]])
    n = Node("drillstring_plant", namespace="/drillstring")
except Exception as e:
    print(json.dumps({"error": type(e).__name__ + ": " + str(e)})); sys.exit(0)
def plain(v):
    if isinstance(v, float) and math.isnan(v): return "nan"
    if isinstance(v, float) and math.isinf(v): return "inf" if v > 0 else "-inf"
    return list(v) if not isinstance(v, (str, bool, int, float)) else v
params = {k: [p.type_.name, plain(p.value)] for k, p in n._parameter_overrides.items()}
topics = {t: n.resolve_topic_name(t) for t in ("joint_states", "wob", "/clock", "~/status")}
from rclpy.expand_topic_name import expand_topic_name
pubs = {t: n.create_publisher(__import__("std_msgs.msg").msg.Float64, t, 1).topic_name
        for t in ("joint_states", "wob", "bit_velocity")}
print(json.dumps({"name": n.get_name(), "namespace": n.get_namespace(), "params": params,
                  "topics": pubs}))
'''

TYPES = {bool: "BOOL", int: "INTEGER", float: "DOUBLE", str: "STRING"}


def _type(v) -> str:
    if isinstance(v, list):
        return TYPES[type(v[0])] + "_ARRAY"
    return TYPES[type(v)]


def _plain(v):
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def ours(argv: list[str]) -> dict:
    try:
        ra = parse_ros_args(argv)
    except ConfigError as e:
        return {"error": str(e)}
    name = ra.node_name("drillstring_plant")
    ns = ra.namespace("/drillstring", "drillstring_plant")
    fqn = names.fully_qualified_node_name(ns, name)
    params = {k: [_type(v), _plain(v)] for k, v in ra.overrides.values_for(fqn).items()}
    return {"name": name, "namespace": ns, "params": params,
            "topics": {t: ra.remap_name(t, name, ns)
                       for t in ("joint_states", "wob", "bit_velocity")}}


def theirs(argv: list[str], tmp_path, domain: int) -> dict:
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    p = subprocess.run(["/usr/bin/python3", str(script), *argv], env=jazzy_env.env(domain),
                       capture_output=True, text=True, timeout=60, cwd=tmp_path, check=False)
    lines = [ln for ln in p.stdout.splitlines() if ln.startswith("{")]
    assert lines, p.stdout + p.stderr
    return json.loads(lines[-1])


FILE_A = """\
/**:
  ros__parameters:
    wob: 1.0
    safe_torque: 5.0
/drillstring/drillstring_plant:
  ros__parameters:
    wob: 2.0
    friction: {mu_static: 0.7, law: karnopp_coulomb}
drillstring_plant:
  ros__parameters:
    only_root: 1
"""
FILE_B = """\
drillstring:
  drillstring_plant:
    ros__parameters:
      nested: yes
      hexa: 0x1F
      text: '3e4'
      inertia: [910.0, 2800.0, 750.0, 450.0]
/**/drillstring_plant:
  ros__parameters:
    deep: .inf
/*/drillstring_plant:
  ros__parameters:
    one_token: -1e-6
"""

CASES = [
    ["--ros-args", "-p", "wob:=3e4", "-p", "n:=5", "-p", "o:=010", "-p", "b:=on",
     "-p", "s:=TrUe", "-p", "e:=1e400", "-p", "q:='5'", "-p", "arr:=[1, 2]",
     "-p", "farr:=[1.5, 2.0]", "-p", "sarr:=[a, b]", "-p", "big:=99999999999999999999"],
    ["--ros-args", "-p", "drillstring_plant:x:=1.0", "-p", "other:y:=2.0"],
    ["--ros-args", "--params-file", "A", "-p", "safe_torque:=7.0", "--ros-args",
     "--params-file", "B"],
    ["--ros-args", "--params-file", "B", "--params-file", "A"],
    ["--ros-args", "-r", "__ns:=/rig2", "-r", "__node:=p2", "-r", "joint_states:=js",
     "-r", "p2:wob:=w2", "-r", "drillstring_plant:bit_velocity:=bv", "-p", "wob:=1.0"],
    ["--ros-args", "-r", "drillstring_plant:__ns:=/only_me", "-r", "/rig9/wob:=/x"],
    ["--ros-args", "-r", "__name:=renamed", "-r", "wob:=/abs/wob"],
]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_our_reading_equals_rclpy(case, tmp_path, domain):
    (tmp_path / "A.yaml").write_text(FILE_A)
    (tmp_path / "B.yaml").write_text(FILE_B)
    argv = [str(tmp_path / f"{a}.yaml") if a in ("A", "B") else a for a in CASES[case]]
    want, got = theirs(argv, tmp_path, domain), ours(argv)
    assert "error" not in want, want
    assert got == want


@pytest.mark.parametrize("argv", [
    ["--ros-args", "-r", "__ns:=relative"],
    ["--ros-args", "--no-such-flag"],
    ["--ros-args", "-p", "mixed:=[1, a]"],
    ["--ros-args", "-p", "empty:="],
])
def test_what_rclpy_refuses_we_refuse(argv, tmp_path, domain):
    want = theirs(argv, tmp_path, domain)
    assert "error" in want, want
    assert "error" in ours(argv)
