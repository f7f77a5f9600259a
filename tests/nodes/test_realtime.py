"""Real-time knobs of the nodes: latency histogram, PM QoS request, CPU sets, busy waiting."""

from __future__ import annotations

import json
import logging
import math
import os
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common.errors import ParameterError
from drillstring_common.ros.latency import LatencyHistogram
from drillstring_common.ros.realtime import (
    CpuLatencyRequest,
    check_busy_wait_priority,
    check_cpus,
    parse_cpus,
    poll_seconds,
    poll_then_spin,
    rt_throttling,
)

LOG = logging.getLogger("test_realtime")

# --- LatencyHistogram -----------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.0, 5000.0), min_size=1, max_size=300),
       st.sampled_from([1, 10, 50, 90, 99, 99.9, 100]))
def test_percentiles_are_nearest_rank_of_the_whole_microseconds(values, q):
    h = LatencyHistogram(ceiling_us=10_000)
    for v in values:
        h.record(v)
    floored = np.floor(values)
    expected = np.percentile(floored, q, method="inverted_cdf")  # nearest rank
    assert h.percentile(q) == int(expected)
    assert h.count == len(values) and h.max_us == max(values)
    assert h.count_above(1000) == int(np.sum(floored >= 1000))


def test_values_past_the_ceiling_and_bad_values():
    h = LatencyHistogram(ceiling_us=100)
    for v in (5.0, 250.0, 99_999.5, -3.0, float("nan")):
        h.record(v)
    assert h.count == 5 and h.max_us == 99_999.5
    assert h.percentile(100) == 100  # the overflow bin reads as the ceiling
    assert h.percentile(40) == 0  # -3 and NaN count as 0
    assert h.count_above(100) == 2
    s = h.summary("x")
    assert s == {"x_samples": 5, "x_p50_us": 5, "x_p99_us": 100, "x_max_us": 99_999.5}
    assert LatencyHistogram().summary("y")["y_p50_us"] is None
    with pytest.raises(ParameterError, match="percentile 0"):
        h.percentile(0)
    with pytest.raises(ParameterError, match="ceiling_us"):
        LatencyHistogram(ceiling_us=0)


# --- PM QoS request -------------------------------------------------------------------------


def test_latency_request_writes_the_bound_and_holds_the_file(tmp_path):
    req_file = tmp_path / "cpu_dma_latency"
    req_file.write_bytes(b"")
    with CpuLatencyRequest(0, LOG, path=str(req_file)) as req:
        assert req.active
        assert req_file.read_bytes() == struct.pack("=i", 0)
        fd = req._fd
        os.fstat(fd)  # still open while the request lasts
    assert not req.active
    with pytest.raises(OSError):
        os.fstat(fd)
    with CpuLatencyRequest(125, LOG, path=str(req_file)):
        assert req_file.read_bytes()[-4:] == struct.pack("=i", 125)


def test_latency_request_without_access_is_a_warning(tmp_path, caplog):
    with caplog.at_level(logging.WARNING):
        req = CpuLatencyRequest(0, LOG, path=str(tmp_path / "missing" / "cpu_dma_latency"))
    assert not req.active
    assert "--cpu-dma-latency 0: cannot open" in caplog.text
    req.close()  # harmless
    assert not CpuLatencyRequest(None, LOG).active


@pytest.mark.parametrize("bound", [-1, 2.5, True, "0"])
def test_latency_request_rejects_bad_bounds(bound, tmp_path):
    with pytest.raises(ParameterError, match="--cpu-dma-latency"):
        CpuLatencyRequest(bound, LOG, path=str(tmp_path / "x"))


# --- CPU sets, throttling ---------------------------------------------------------------------


@pytest.mark.parametrize("spec, cpus", [
    ("1", {1}), ("0,1", {0, 1}), ("2-4", {2, 3, 4}), (" 0 , 3-4", {0, 3, 4}), (None, None),
])
def test_cpu_lists(spec, cpus):
    assert parse_cpus(spec) == cpus


@pytest.mark.parametrize("spec", ["", "x", "3-1", "-1", "1,,2", "1-2-3", "0-99999999"])
def test_bad_cpu_lists_name_the_spec(spec):
    with pytest.raises(ParameterError, match=f"--cpu '{spec}'"):
        parse_cpus(spec)


def test_unavailable_cpus_are_refused():
    allowed = os.sched_getaffinity(0)
    assert check_cpus(set(allowed)) == allowed
    with pytest.raises(ParameterError, match="not all of these CPUs are available"):
        check_cpus({max(allowed) + 1})


def test_throttling_is_read_from_the_kernel_files(tmp_path):
    runtime, period = tmp_path / "runtime", tmp_path / "period"
    runtime.write_text("950000\n")
    period.write_text("1000000\n")
    assert rt_throttling(str(runtime), str(period)) == (950000, 1000000)
    runtime.write_text("-1\n")
    assert rt_throttling(str(runtime), str(period)) is None
    assert rt_throttling(str(tmp_path / "none"), str(period)) is None


def test_a_spinning_fifo_loop_is_refused_where_the_kernel_throttles_it():
    with pytest.raises(ParameterError, match="stall 50 ms every 1 s"):
        check_busy_wait_priority(True, 50, (950000, 1000000))
    check_busy_wait_priority(True, 50, None)  # unthrottled kernel: allowed
    check_busy_wait_priority(True, 0, (950000, 1000000))
    check_busy_wait_priority(False, 50, (950000, 1000000))


# --- polling before a blocking wait ------------------------------------------------------------


class ScriptedSpin:
    """spin_once on a fake clock: a message arrives at ``arrives`` s; a blocking spin sleeps
    until it (or its timeout)."""

    def __init__(self, arrives: float, poll_cost: float = 10e-6) -> None:
        self.t, self.arrives, self.poll_cost = 0.0, arrives, poll_cost
        self.calls: list[float] = []

    def clock(self) -> float:
        return self.t

    def __call__(self, timeout_s: float) -> int:
        self.calls.append(timeout_s)
        if timeout_s == 0.0:
            self.t += self.poll_cost
            return int(self.t >= self.arrives)
        self.t = min(max(self.t, self.arrives), self.t + timeout_s)
        return int(self.t >= self.arrives)


def test_an_answer_within_the_poll_is_taken_without_sleeping():
    spin = ScriptedSpin(arrives=95e-6)
    assert poll_then_spin(spin, 0.5, 300e-6, clock=spin.clock) == 1
    assert set(spin.calls) == {0.0} and len(spin.calls) == 10  # 10 polls of 10 µs


def test_a_late_answer_is_waited_for_in_the_rest_of_the_timeout():
    spin = ScriptedSpin(arrives=0.2)
    assert poll_then_spin(spin, 0.5, 300e-6, clock=spin.clock) == 1
    assert spin.calls[-1] == pytest.approx(0.5 - 300e-6)  # one blocking wait, the remainder
    assert set(spin.calls[:-1]) == {0.0}
    spin = ScriptedSpin(arrives=9.0)  # never within the timeout: 0, after the whole timeout
    assert poll_then_spin(spin, 0.5, 300e-6, clock=spin.clock) == 0
    assert spin.t == pytest.approx(0.5)


def test_no_poll_or_no_timeout_is_one_plain_spin():
    for timeout, poll in ((0.5, 0.0), (0.0, 300e-6)):
        spin = ScriptedSpin(arrives=1.0)
        poll_then_spin(spin, timeout, poll, clock=spin.clock)
        assert spin.calls == [timeout]


def test_poll_option_in_seconds_and_bad_values_named():
    class Args:
        poll_us = 300

    assert poll_seconds(Args()) == pytest.approx(300e-6)
    assert poll_seconds(object()) == 0.0  # a node without the option
    for bad in (-1, 1.5, True):
        Args.poll_us = bad
        with pytest.raises(ParameterError, match=f"--poll-us {bad!r}: must be an integer"):
            poll_seconds(Args())


def test_the_rig_polls_in_lockstep_only_and_leaves_the_samples_to_the_plant(tmp_path):
    from drillstring_sim.nodes import rig
    from drillstring_sim.scenario import load_scenario

    sc = load_scenario("fig3_pd")
    for mode, poll, waits in (("lockstep", True, "1"), ("wall", False, "2")):
        args = rig.build_parser().parse_args(["--time-mode", mode, "--poll-us", "250"])
        ctl, plant = rig._node_cmds(args, sc, tmp_path / "p.yaml", False,
                                    plant_result=tmp_path / "r.npz")
        for cmd in (ctl, plant):
            assert (cmd[cmd.index("--poll-us") + 1] == "250") if poll else "--poll-us" not in cmd
        # lockstep: the launcher reads no joint_states, the plant records the run
        assert plant[plant.index("--wait-subscribers") + 1] == waits
        assert ("--save-result" in plant) == poll


# --- the plant busy-waiting against a live controller ------------------------------------------


@pytest.mark.parametrize("controller_flags", [[], ["--busy-wait"]], ids=["ctl-sleeps", "ctl-polls"])
def test_busy_waiting_plant_keeps_its_deadlines_and_the_loop(controller_flags, nodes, domain, h,
                                                             tmp_path):
    """Wall mode, 1 kHz physics, --busy-wait on one CPU: samples answered, the lateness
    statistics written, and the plant's CPU time close to its wall time (it never sleeps)."""
    cpu = max(os.sched_getaffinity(0))
    stats = tmp_path / "plant.json"
    ros = ["--ros-args", "--params-file", h.paper]
    ctl = nodes(domain, "controller", "drillstring_control.nodes.controller",
                *controller_flags, *ros, "-p", "t_on:=0.0")
    plant = nodes(domain, "plant", "drillstring_sim.nodes.plant", "--time-mode", "wall",
                  "--duration", "2.0", "--wait-subscribers", "1", "--busy-wait",
                  "--cpu", str(cpu), "--stats", str(stats), *ros,
                  "-p", "physics_step:=0.001", "-p", "publish_period:=0.01")
    code, cpu_s = _wait_cpu_seconds(plant.proc, 60)
    assert code == 0, plant.output()
    # it never sleeps: CPU time ~ start-up (~0.7 s) + the whole run (measured 2.7 s; the same
    # run sleeping between steps used 1.0 s)
    assert cpu_s > 1.5, f"plant used {cpu_s:.2f} s of CPU in a 2 s busy-waiting run"
    s = json.loads(stats.read_text())
    assert s["busy_wait"] is True and s["t_end"] == 2.0
    assert s["step_lateness_samples"] == 2000
    # 201 samples, a few in flight at the end. With both nodes polling, two spinning processes
    # share a 2-CPU machine with everything else: only most samples need an answer in time.
    answered = 195 if not controller_flags else 150
    assert s["commands"] >= answered and s["watchdog_trips"] == 0
    assert s["latency_samples"] >= answered and 0 < s["latency_p50_us"] <= s["latency_p99_us"]
    assert math.isfinite(s["step_lateness_max_us"])
    assert s["overrun_incidents"] <= s["overruns"]
    assert (s["overruns"] == 0) == (s["overrun_incidents"] == 0)
    assert ctl.stop() == 0, ctl.output()


def _rig(h, tmp_path, *args: str):
    return subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd", "--time-mode", "wall",
         "--duration", "1", "--physics-step", "0.001", "-q", *args],
        env=h.node_env(h.new_domain()), cwd=tmp_path, capture_output=True, text=True,
        timeout=90, check=False)


def test_rig_hands_real_time_options_to_its_nodes(h, tmp_path):
    cp = _rig(h, tmp_path, "--plant-args", "--busy-wait --cpu 0", "--controller-args",
              "--rt-priority 0")
    assert cp.returncode == 0, cp.stderr
    assert "wall mode, busy-waiting" in cp.stderr  # the plant's start-up line
    assert "101 of 101 samples" in cp.stderr and "watchdog_trips 0" in cp.stderr


def test_rig_fails_when_a_node_rejects_its_options(h, tmp_path):
    cp = _rig(h, tmp_path, "--plant-args=--no-such-option")
    assert cp.returncode == 1
    assert "unrecognized arguments: --no-such-option" in cp.stderr
    assert "plant exited with status 2" in cp.stderr


def _wait_cpu_seconds(proc, timeout: float) -> tuple[int, float]:
    """Exit code and user + system CPU seconds of a child process (os.wait4)."""
    deadline = time.monotonic() + timeout
    while True:
        pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid == proc.pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return proc.returncode, ru.ru_utime + ru.ru_stime
        assert time.monotonic() < deadline, "the plant did not finish in time"
        time.sleep(0.05)
