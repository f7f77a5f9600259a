"""Ctrl-C stops every node within a second, on both backends; SIGTERM stops the rig cleanly.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group; each node is started
in a session of its own and the group gets the signal, as from a terminal. The time measured
is from the signal to the exit of the process (the launcher's: it waits for its children,
and no process of the group may be left).

SIGTERM comes from a service manager or ``kill``: to the launcher alone (``kill PID``; it
stops its nodes one by one) or to its whole group (systemd's default, ``kill -- -PGID``),
while its nodes still start or while it runs. Either way every node stops, the bag is whole
for every reader the project has (ours, mcap's with CRC checks, rosbags) and holds what the
recorder says it wrote, and the launcher says "interrupted" with no ERROR line.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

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
        # waiting for the subscribers that a launcher stopped meanwhile will never bring
        "plant-waiting": (["drillstring_sim.nodes.plant", "--time-mode", "lockstep",
                           "--lockstep-peers", "1", "--wait-subscribers", "3",
                           "--wait-timeout", "60", *PAPER_ARGS, paper], r"lockstep mode"),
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
@pytest.mark.parametrize("name", ["plant", "plant-waiting", "controller", "recorder", "wob",
                                  "replay", "rig-starting", "rig-running"])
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
            assert _bag_is_whole(tmp_path / "run.mcap", err.read_text()) > 3000
        if name == "wob":
            assert "interrupted" in err.read_text() and "not delivered" in err.read_text()
        assert took <= STOP_WITHIN_S, f"{name} took {took:.2f} s to stop: {err.read_text()}"
        assert "Traceback" not in err.read_text() and "[ERROR]" not in err.read_text()
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


JS = "/drillstring/joint_states"
#: SIGTERM (no target in the issue beyond a clean stop): the launcher alone stops plant,
#: controller and recorder one after another, each within a second here (1.2 to 2 s in all);
#: to the group 0.7 s as a rule, up to 1.3 s on this loaded 2-core machine.
SIGTERM_STOP_WITHIN_S = 3.0


def _bag_is_whole(path, output: str) -> int:
    """Every reader opens ``path`` without recovery and reads the same messages; the bag holds
    what the recorder says it wrote, its samples consecutive from t = 0. Returns the samples."""
    from drillstring_sim.bag.reader import open_bag, read_bag

    info = open_bag(path)
    assert not info.recovered, f"{path} needed recovery: not closed properly"
    ours = sorted((m.topic, m.log_time_ns, m.data) for m in read_bag(path))
    assert len(ours) == info.message_count
    with open(path, "rb") as f:  # mcap's own reader, CRCs checked, from the summary
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary() is not None
        theirs = sorted((c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages())
    assert theirs == ours
    with AnyReader([path]) as rb:
        assert {c.topic: c.msgcount for c in rb.connections if c.msgcount} == {
            k: v for k, v in info.counts.items() if v}
    written = dict(re.findall(r"^  (/\S+): received \d+, written (\d+)$", output, re.MULTILINE))
    assert {k: int(v) for k, v in written.items() if int(v)} == {
        k: v for k, v in info.counts.items() if v}, output
    from drillstring_common.ros import msgs

    stamps = sorted(msgs.to_nanoseconds(msgs.decode(info.types[JS], data).header.stamp)
                    for topic, _, data in ours if topic == JS)
    assert stamps == [k * 10_000_000 for k in range(len(stamps))]  # lockstep: none lost
    return len(stamps)


@pytest.mark.dds
@pytest.mark.timeout(120)
@pytest.mark.parametrize(("to", "when"), [("launcher", "running"), ("group", "running"),
                                          ("launcher", "starting")])
def test_sigterm_stops_the_rig_and_closes_a_whole_bag(to, when, h, tmp_path):
    err = tmp_path / "rig.err"
    p = subprocess.Popen([sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd",
                          "--duration", "600", "--backend", "dds", "-q", "-o", "run.mcap"],
                         env=h.node_env(h.new_domain()), cwd=tmp_path,
                         stdout=err.with_suffix(".out").open("w"), stderr=err.open("w"),
                         start_new_session=True)
    try:
        # starting: the nodes are still importing; running: the PD law is on (t = 33 s)
        _wait_up(p, err, r"lockstep mode" if when == "starting" else r"controller enabled")
        t0 = time.monotonic()
        if to == "group":
            os.killpg(p.pid, signal.SIGTERM)
        else:
            p.send_signal(signal.SIGTERM)
        rc = p.wait(timeout=30)
        took = time.monotonic() - t0
        time.sleep(0.2)
        assert not _group_alive(p.pid), "a node outlived the launcher"
        out = err.read_text()
        assert rc == 0, out
        assert "interrupted by SIGTERM" in out and "every node stopped" in out, out
        assert "[ERROR]" not in out and "Traceback" not in out, out
        assert "\r" not in out  # no progress bar off a terminal
        samples = _bag_is_whole(tmp_path / "run.mcap", out)
        assert "run.mcap holds " in out and f"{samples} samples" in out
        if when == "running":
            assert samples >= 3300  # up to t = 32.99 s at least: the switch at 33 s was seen
        assert took <= SIGTERM_STOP_WITHIN_S, (took, out)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
