"""The rclpy-marked tests, run under /opt/jazzy.

They need rclpy in the test process, and the README's test command keeps Jazzy out of it;
so this runs them in a pytest subprocess with Jazzy's environment (setup.bash's PYTHONPATH
and libraries, loopback discovery) and requires every one of them to pass. With Jazzy
sourced into this process they have run here already, and this test skips saying so.
"""

from __future__ import annotations

import re
import subprocess
import sys

import jazzy_env
import pytest

from drillstring_common.ros.transport import rclpy_available

pytestmark = [*jazzy_env.needs_jazzy, pytest.mark.timeout(600)]
SUITES = ["tests/ros/test_rclpy_backend.py", "tests/nodes/test_nodes_rclpy.py",
          "tests/nodes/test_interrupt.py"]


def test_every_rclpy_test_passes_under_jazzy(domain):
    if rclpy_available():
        pytest.skip("rclpy is importable in this process: the rclpy tests ran here")
    env = jazzy_env.env(domain, rig=True)
    env["PYTHONPATH"] = env["PYTHONPATH"] + ":" + str(jazzy_env.ROOT / "tests")
    p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                        "-m", "rclpy", *SUITES], env=env, cwd=jazzy_env.ROOT,
                       capture_output=True, text=True, timeout=580, check=False)
    tail = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else p.stderr
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]
    counts = {k: int(v) for v, k in re.findall(r"(\d+) (passed|failed|skipped|errors?)", tail)}
    # every rclpy-marked test of the suites, as collected without Jazzy, ran and passed
    collected = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                                "-p", "no:cacheprovider", "-m", "rclpy", *SUITES],
                               cwd=jazzy_env.ROOT, capture_output=True, text=True, timeout=120,
                               check=False)
    ids = [ln for ln in collected.stdout.splitlines() if "::" in ln]
    assert ids and counts == {"passed": len(ids)}, (tail, len(ids))
