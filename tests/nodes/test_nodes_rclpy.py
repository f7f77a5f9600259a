"""The same nodes on the rclpy backend (rclpy in this process: a sourced Jazzy, or
tests/jazzy/test_rclpy_suite.py)."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from drillstring_common.ros.transport import rclpy_available

pytestmark = [
    pytest.mark.rclpy, pytest.mark.timeout(120),
    pytest.mark.skipif(not rclpy_available(), reason="rclpy not importable in this process; "
                       "tests/jazzy/test_rclpy_suite.py runs these under /opt/jazzy"),
]


def _rig(h, tmp_path, *args: str, duration: float = 35.0):
    from drillstring_sim.scenario import load_scenario
    from drillstring_sim.simulate import simulate

    out = tmp_path / "live.npz"
    cp = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd", "--duration",
         repr(duration), "--save-result", str(out), "-q", *args],
        env=h.node_env(h.new_domain()), cwd=tmp_path, capture_output=True, text=True,
        timeout=110, check=False)
    assert cp.returncode == 0, cp.stderr
    sc = replace(load_scenario("fig3_pd"), duration=duration)
    return np.load(out), simulate(sc.with_overrides(control_mode="sampled", control_period=0.01))


def test_lockstep_rig_on_rclpy_equals_offline_sampled_and_records_every_sample(h, tmp_path):
    from drillstring_sim.bag.reader import open_bag

    live, r = _rig(h, tmp_path, "--backend", "rclpy", "-o", "run.mcap")
    assert np.array_equal(live["position"], r.position)
    assert np.array_equal(live["commands"], r.table_torque)
    # the recorder (rclpy too) kept up: every sample and command of the run is in the bag
    counts = open_bag(tmp_path / "run.mcap").counts
    n = len(r.t)
    assert counts["/drillstring/joint_states"] == n and counts["/clock"] == n
    assert counts["/drillstring/table_torque"] == n


@pytest.mark.dds
@pytest.mark.parametrize(("rig", "plant"), [("dds", "rclpy"), ("rclpy", "dds")],
                         ids=["rclpy-plant-dds-controller", "dds-plant-rclpy-controller"])
def test_mixed_rig_equals_offline_sampled(h, tmp_path, rig, plant):
    # the launcher and the controller on one backend, the plant on the other
    live, r = _rig(h, tmp_path, "--backend", rig, "--plant-args", f"--backend {plant}",
                   duration=20.0)
    assert np.array_equal(live["position"], r.position)
    assert np.array_equal(live["commands"], r.table_torque)


def test_plant_on_rclpy_exits_2_on_a_bad_parameter(h):
    cp = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.plant", "--backend", "rclpy",
         "--ros-args", "-p", "wob:=-1.0"], env=h.node_env(h.new_domain()),
        capture_output=True, text=True, timeout=60, check=False)
    assert cp.returncode == 2 and "wob" in cp.stderr
