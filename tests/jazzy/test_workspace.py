"""The colcon workspace of ``ros2/`` built with Jazzy's ament, as the README tells a Jazzy user.

A venv made with ``--system-site-packages`` from Debian's Python (Jazzy's) holds the project's
dependencies (here: this test interpreter's site-packages, by a ``.pth`` file, instead of a
download; the README's ``pip install -r <(python3 ros2/python_deps.py)`` gives the same
packages), and colcon run from it builds the two packages, so their scripts run with the venv's
Python. Then ``ros2 pkg executables``, ``ros2 run ... --help`` and ``ros2 launch drillstring_sim
rig.launch.py`` with a namespace, a remapping and a params file of our own.
"""

from __future__ import annotations

import re
import shlex
import signal
import subprocess
import sys
import sysconfig
from pathlib import Path

import jazzy_env
import pytest

from drillstring_common.ros import qos

pytestmark = [*jazzy_env.needs_jazzy, pytest.mark.timeout(400)]
DEBIAN_PYTHON = "/usr/bin/python3"


def _debian_version() -> tuple[int, int]:
    out = subprocess.run([DEBIAN_PYTHON, "-c", "import sys; print(*sys.version_info[:2])"],
                         capture_output=True, text=True, check=True, timeout=30).stdout
    return tuple(int(x) for x in out.split())  # type: ignore[return-value]


@pytest.fixture(scope="module")
def workspace(tmp_path_factory) -> Path:
    if _debian_version() != sys.version_info[:2]:
        pytest.skip(f"Jazzy's Python {_debian_version()} is not this interpreter's "
                    f"{sys.version_info[:2]}: its packages cannot stand in for a pip install")
    ws = tmp_path_factory.mktemp("rig_ws")
    (ws / "src").mkdir()
    (ws / "src" / "drillstring-rig").symlink_to(jazzy_env.ROOT)
    subprocess.run([DEBIAN_PYTHON, "-m", "venv", "--system-site-packages", str(ws / "venv")],
                   check=True, timeout=120)
    site = next((ws / "venv" / "lib").glob("python3.*/site-packages"))
    paths = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "rig_deps.pth").write_text("\n".join(sorted(paths)) + "\n")
    build = _sh(ws, ". venv/bin/activate && python -m colcon build --base-paths "
                "src/drillstring-rig/ros2", source_install=False, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    return ws


def _sh(ws: Path, cmd: str, *, domain: int = 170, source_install: bool = True,
        timeout: float = 60) -> subprocess.CompletedProcess:
    setup = f"source {jazzy_env.PREFIX}/setup.bash"
    if source_install:
        setup += " && source install/setup.bash"
    return subprocess.run(["bash", "-c", f"{setup} && {cmd}"], cwd=ws,
                          env=jazzy_env.env(domain), capture_output=True, text=True,
                          timeout=timeout, check=False)


def test_pkg_executables_and_ros2_run(workspace):
    sim = _sh(workspace, "ros2 pkg executables drillstring_sim").stdout.split("\n")
    ctl = _sh(workspace, "ros2 pkg executables drillstring_control").stdout.split("\n")
    # every console script the wrapper declares (tests/packaging checks them against pip's)
    setup_py = (jazzy_env.ROOT / "ros2/drillstring_sim/setup.py").read_text(encoding="utf-8")
    declared = re.findall(r'^\s*"(\w+) = drillstring_sim\.', setup_py, re.MULTILINE)
    assert {"plant", "record", "replay", "wob"} <= set(declared)
    assert sorted(filter(None, sim)) == [f"drillstring_sim {e}" for e in sorted(declared)]
    assert list(filter(None, ctl)) == ["drillstring_control controller"]
    for pkg, exe in (("drillstring_sim", "plant"), ("drillstring_control", "controller")):
        p = _sh(workspace, f"ros2 run {pkg} {exe} --help")
        assert p.returncode == 0 and "usage:" in p.stdout, p.stderr
    # the scripts run with the venv's Python, which has the project's dependencies
    shebang = (workspace / "install/drillstring_sim/lib/drillstring_sim/plant").read_text()
    assert shebang.startswith(f"#!{workspace}/venv/bin/python")


def test_launch_with_namespace_remapping_and_params_file(workspace, domain, watch, tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text((jazzy_env.ROOT / "config" / "paper.yaml").read_text()
                      .replace("t_on: 33.0", "t_on: 0.0").replace("vd: 6.0", "vd: 5.0"))
    assert "vd: 5.0" in params.read_text() and "t_on: 0.0" in params.read_text()
    launch = subprocess.Popen(
        ["bash", "-c", (f"source {jazzy_env.PREFIX}/setup.bash && source install/setup.bash && "
                        "exec ros2 launch drillstring_sim rig.launch.py namespace:=rig2 "
                        "torque_topic:=top_drive/torque "
                        f"params_file:={shlex.quote(str(params))}")],
        cwd=workspace, env=jazzy_env.env(domain), stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        bit = watch.subscribe("/rig2/bit_velocity", "std_msgs/msg/Float64", qos.DEFAULT)
        torque = watch.subscribe("/rig2/top_drive/torque", "std_msgs/msg/Float64", qos.DEFAULT)
        watch.until(lambda: len(bit) > 300 and len(torque) > 300, 60,
                    "bit velocity and torque commands from the launched rig")
        topics = _sh(workspace, "ros2 topic list --no-daemon --spin-time 3",
                     domain=domain).stdout.split()
        assert "/rig2/top_drive/torque" in topics and "/rig2/table_torque" not in topics
        nodes = _sh(workspace, "ros2 node list --no-daemon --spin-time 3",
                    domain=domain).stdout.split()
        assert {"/rig2/drillstring_plant", "/rig2/drillstring_controller"} <= set(nodes)
        got = _sh(workspace, "ros2 param get /rig2/drillstring_controller vd --no-daemon",
                  domain=domain)
        assert "5.0" in got.stdout, got.stdout + got.stderr
        # the PD law (on from t = 0 by the params file) holds the bit near its 5 rad/s
        watch.until(lambda: abs(sum(m.data for m in bit[-100:]) / 100 - 5.0) < 0.5, 60,
                    "the bit turning at about vd = 5 rad/s")
    finally:
        import os

        os.killpg(launch.pid, signal.SIGINT)
        try:
            out, _ = launch.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(launch.pid, signal.SIGKILL)
            out, _ = launch.communicate()
    assert launch.returncode == 0, out
    assert len(re.findall(r"process has finished cleanly", out)) == 2, out
    assert "backend rclpy" in out  # ros2 launch in a sourced shell: the nodes are rclpy nodes
