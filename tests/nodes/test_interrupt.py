"""Ctrl-C stops every node within a second, on both backends.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group; each node is started
in a session of its own and the group gets the signal, as from a terminal. The time measured
is from the signal to the exit of the process (the launcher's: it waits for its children,
and no process of the group may be left).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from drillstring_common.ros.transport import rclpy_available

#: What the issue asks of every node: stopped within a second of Ctrl-C.
STOP_WITHIN_S = 1.0
PAPER_ARGS = ("--ros-args", "--params-file")

BACKENDS = [
    pytest.param("dds", marks=pytest.mark.dds),
    pytest.param("rclpy", marks=[
        pytest.mark.rclpy,
        pytest.mark.skipif(not rclpy_available(), reason="rclpy not importable in this "
                           "process; tests/jazzy/test_rclpy_suite.py runs these under Jazzy")]),
]


def _nodes(bag: str, paper: str) -> dict[str, tuple[list[str], str | float]]:
    """name -> (module + args, how to know it is up: a regex of its output, or seconds)."""
    return {
        "plant": (["drillstring_sim.nodes.plant", "--time-mode", "wall", *PAPER_ARGS, paper],
                  r"wall mode"),
        "controller": (["drillstring_control.nodes.controller", *PAPER_ARGS, paper],
                       r"backend"),
        "recorder": (["drillstring_sim.nodes.recorder", "-o", "rec.mcap"], r"ready"),
        "wob": (["drillstring_sim.nodes.wob", "20kN", "--timeout", "60"], r"waiting up to"),
        "replay": (["drillstring_sim.nodes.replay", bag], 3.0),
        # just launched (the nodes are still importing), and running
        "rig-starting": (["drillstring_sim.nodes.rig", "fig3_pd", "--duration", "600", "-q"],
                         r"lockstep mode"),
        "rig-running": (["drillstring_sim.nodes.rig", "fig3_pd", "--duration", "600", "-q",
                         "-o", "run.mcap"], r"controller enabled"),
    }


def _wait_up(p: subprocess.Popen, err_path, up: str | float, timeout: float = 60.0) -> None:
    if isinstance(up, float):
        time.sleep(up)
    else:
        end = time.monotonic() + timeout
        while not re.search(up, err_path.read_text() + err_path.with_suffix(".out").read_text()):
            assert p.poll() is None, f"exited {p.returncode}: {err_path.read_text()}"
            assert time.monotonic() < end, f"not up within {timeout} s: {err_path.read_text()}"
            time.sleep(0.05)
    assert p.poll() is None, f"exited {p.returncode} before the signal: {err_path.read_text()}"


def _group_alive(pgid: int) -> list[int]:
    alive = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if os.getpgid(int(pid)) == pgid:
                alive.append(int(pid))
        except ProcessLookupError:
            pass
    return alive


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("bag") / "run.mcap"
    subprocess.run([sys.executable, "-m", "drillstring_sim.cli.sim", "fig3_pd", "--duration",
                    "60", "-o", str(path)], check=True, capture_output=True, timeout=120)
    return str(path)


@pytest.mark.timeout(120)
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["plant", "controller", "recorder", "wob", "replay",
                                  "rig-starting", "rig-running"])
def test_ctrl_c_stops_the_node_within_a_second(name, backend, bag, h, tmp_path):
    args, up = _nodes(bag, h.paper)[name]
    err = tmp_path / f"{name}.err"
    p = subprocess.Popen([sys.executable, "-m", *args, "--backend", backend]
                         if "--ros-args" not in args else
                         [sys.executable, "-m", args[0], "--backend", backend, *args[1:]],
                         env=h.node_env(h.new_domain()), cwd=tmp_path,
                         stdout=err.with_suffix(".out").open("w"), stderr=err.open("w"),
                         start_new_session=True)
    try:
        _wait_up(p, err, up)
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)
        try:
            rc = p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"{name} still running 10 s after SIGINT") from None
        took = time.monotonic() - t0
        time.sleep(0.2)
        left = _group_alive(p.pid)
        assert not left, f"{name}: processes {left} of its group outlived it"
        # the WOB tool's status is the delivery: interrupted before it, it says so and fails
        want = 1 if name == "wob" else 0
        assert rc == want, f"{name} exited {rc}: {err.read_text()}"
        if name == "rig-running":  # the recording it made is whole
            from drillstring_sim.bag.reader import open_bag

            assert open_bag(tmp_path / "run.mcap").counts["/drillstring/joint_states"] > 1000
        if name == "wob":
            assert "interrupted" in err.read_text() and "not delivered" in err.read_text()
        assert took <= STOP_WITHIN_S, f"{name} took {took:.2f} s to stop: {err.read_text()}"
        assert "Traceback" not in err.read_text() and "[ERROR]" not in err.read_text()
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
