"""The plant node's time protocols without a transport: lockstep handshake and paced schedule.

A scripted port stands where the node adapter's transport would be: its ``spin`` plays the
controller (the project's controller core on the published sample) and the lockstep peers, and
a fake monotonic clock makes timeouts and deadlines exact.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
import pytest

from drillstring_common.errors import ParameterError
from drillstring_common.ros.latency import LatencyHistogram
from drillstring_common.timebase import ns_to_s
from drillstring_control.nodes._controller_core import ControllerCore, measurement_from_joint_state
from drillstring_sim.nodes._plant_node_core import (
    LockstepGate,
    PlantNodeCore,
    await_answer,
    run_lockstep,
    run_paced,
)
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class ScriptedPort:
    """A node adapter without a transport: answers each sample as the script says."""

    def __init__(self, core: PlantNodeCore, gate: LockstepGate | None, clock: FakeClock, *,
                 controller: ControllerCore | None = None, peers: tuple[str, ...] = (),
                 answer=lambda k: True, stop_after: int | None = None) -> None:
        self.core, self.gate, self.clock = core, gate, clock
        self.controller, self.peers, self.answer = controller, peers, answer
        self.stop_after = stop_after
        self.published: list[int] = []
        self.samples = []
        self.waits: list[float] = []
        self.logs: list[tuple[int, str]] = []
        self.holds: list[int] = []
        self._pending = False

    @property
    def stopped(self) -> bool:
        return self.stop_after is not None and len(self.published) > self.stop_after

    def publish_sample(self) -> None:
        self.published.append(self.core.t_ns)
        self.samples.append(self.core.sample())
        self._pending = self.answer(len(self.published) - 1)

    def spin(self, timeout_s: float) -> None:
        if not self._pending:  # nobody answers: the whole timeout passes
            self.clock.t += timeout_s
            return
        self._pending = False
        s, t_ns = self.samples[-1], self.published[-1]
        if self.controller is not None:
            m = measurement_from_joint_state(s.position, s.velocity)
            self.core.on_torque(self.controller.step(ns_to_s(t_ns), m).command)
        self.gate.on_command()
        for peer in self.peers:
            self.gate.on_ack(t_ns - 1, peer)  # a stale ack never counts
            self.gate.on_ack(t_ns, peer)

    def wait_until(self, deadline: float) -> None:
        self.waits.append(deadline)
        self.clock.t = max(self.clock.t, deadline)

    def flush_logs(self) -> None:
        self.logs += self.core.drain_logs()

    def announce_hold(self, t_ns: int) -> None:
        assert self.gate.commands >= 1, "held before the command was in"
        self.holds.append(t_ns)


def test_gate_needs_one_command_and_every_peer_ack_covering_this_sample():
    g = LockstepGate(2)
    g.sample_out(10)
    g.on_command()
    g.on_ack(10, "recorder")
    g.on_ack(10, "recorder")  # the same peer twice is one ack
    g.on_ack(0, "replay")  # an ack of an earlier sample
    assert not g.answered
    g.on_ack(10, "replay")
    assert g.answered
    g.sample_out(20)  # the next sample: nothing answered yet
    assert not g.answered and g.commands == 0 and not g.acks


def test_an_ack_ahead_covers_every_sample_up_to_its_stamp():
    g = LockstepGate(1)
    g.sample_out(0)
    g.on_command()
    g.on_ack(30, "launcher")  # nothing to add before sample 40
    for t in (0, 10, 20, 30):
        g.sample_out(t)
        g.on_command()
        assert g.answered, t
    g.on_ack(10, "launcher")  # an older ack does not pull the horizon back
    g.sample_out(40)
    g.on_command()
    assert not g.answered
    g.on_ack(40, "launcher")
    assert g.answered


def test_the_plant_announces_a_hold_once_per_sample_and_only_where_an_ack_is_missing():
    core = PlantNodeCore(preset("fig3_pd").plant)
    gate, clock = LockstepGate(1), FakeClock()
    p = core.period_ns
    horizons = {0: 4 * p, 5 * p: 5 * p, 6 * p: 20 * p}  # a launcher acking ahead on holds

    class AheadPeer(ScriptedPort):
        def spin(self, timeout_s: float) -> None:
            if self._pending:  # the controller's answer first, the peer's ack not with it
                self._pending = False
                self.gate.on_command()
                return
            if self.holds and self.holds[-1] == self.published[-1]:
                self.gate.on_ack(horizons[self.holds[-1]], "launcher")
                self.gate.on_ack(horizons[self.holds[-1]], "launcher")  # twice is once
                return
            self.clock.t += timeout_s

    port = AheadPeer(core, gate, clock)
    run_lockstep(core, gate, port, end_k=10, timeout_s=1.0, now=clock)
    assert port.holds == [0, 5 * p, 6 * p]  # never at the samples the acks covered
    assert core.counts["missed_commands"] == 0 and clock.t == 100.0


@pytest.mark.parametrize("peers", [-1, 1.5, True, "2"])
def test_gate_refuses_bad_peer_counts(peers):
    with pytest.raises(ParameterError, match="lockstep peers"):
        LockstepGate(peers)


def test_lockstep_through_the_core_equals_sampled_simulate_bit_for_bit():
    sc = preset("fig3_pd").with_overrides(control_mode="sampled", control_period=0.01,
                                          duration=3.0)
    cfg = sc.plant
    core, gate, clock = PlantNodeCore(cfg), LockstepGate(1), FakeClock()
    port = ScriptedPort(core, gate, clock, controller=ControllerCore(sc.controller.build()),
                        peers=("recorder",))
    end_k = round(sc.duration / cfg.publish_period)
    run_lockstep(core, gate, port, end_k=end_k, timeout_s=5.0, now=clock)
    res = simulate(sc)
    assert len(port.samples) == end_k + 1 == len(res.t)
    omega = np.array([s.velocity for s in port.samples])
    np.testing.assert_array_equal(omega[:, -1], res.bit_speed)
    np.testing.assert_array_equal(omega[:, 0], res.table_speed)
    assert core.counts["missed_commands"] == 0 and clock.t == 100.0  # no time waited


def test_unanswered_samples_are_missed_once_logged_and_the_plant_moves_on():
    core = PlantNodeCore(preset("fig3_pd").plant)
    gate, clock = LockstepGate(0), FakeClock()
    # samples 3..7 get no answer, the rest do
    port = ScriptedPort(core, gate, clock, answer=lambda k: not 3 <= k <= 7)
    run_lockstep(core, gate, port, end_k=10, timeout_s=0.2, now=clock)
    assert core.counts["missed_commands"] == 5
    assert clock.t == pytest.approx(100.0 + 5 * 0.2)  # each miss waited its whole timeout
    assert port.published == [k * core.period_ns for k in range(11)]
    texts = [t for _, t in port.logs if "lockstep" in t]
    assert len(texts) == 2  # one warning for the run of misses, one line when answers return
    assert "no command (or 0 ack(s)) for t = 0.030 s within 0.2 s" in texts[0]
    assert texts[1].endswith("after 5 missing step(s)")
    assert [lvl for lvl, t in port.logs if "lockstep" in t] == [logging.WARNING, logging.INFO]


def test_a_stop_while_waiting_is_not_a_missed_command():
    core = PlantNodeCore(preset("fig3_pd").plant)
    gate, clock = LockstepGate(1), FakeClock()
    port = ScriptedPort(core, gate, clock, answer=lambda k: False, stop_after=0)
    assert not await_answer(gate, port, 1.0, now=clock)
    run_lockstep(core, gate, port, end_k=None, timeout_s=1.0, now=clock)
    assert core.counts["missed_commands"] == 0 and core.t_ns == 0


@pytest.mark.parametrize("rate", [1.0, 4.0])
def test_paced_deadlines_follow_the_clock_and_publish_every_period(rate):
    core = PlantNodeCore(replace(preset("fig3_pd").plant, physics_step=0.002))
    clock = FakeClock()
    port = ScriptedPort(core, None, clock)
    per = core.period_ns // core.step_ns
    paced = run_paced(core, port, rate=rate, end_k=3, lateness=LatencyHistogram(), now=clock)
    steps = 3 * per
    assert paced.origin == 100.0
    assert port.waits == pytest.approx(
        [100.0 + ns_to_s((i + 1) * core.step_ns) / rate for i in range(steps)])
    assert port.published == [k * core.period_ns for k in range(4)]
    assert core.counts["overruns"] == 0


def test_a_stall_is_one_overrun_incident_and_the_loop_catches_up():
    core = PlantNodeCore(replace(preset("fig3_pd").plant, physics_step=0.002))
    clock = FakeClock()

    class Stalling(ScriptedPort):
        def wait_until(self, deadline: float) -> None:
            super().wait_until(deadline)
            if len(self.waits) == 4:  # the 4th wait overshoots by 3.5 steps
                self.clock.t += 3.5 * ns_to_s(core.step_ns)

    port = Stalling(core, None, clock)
    run_paced(core, port, rate=1.0, end_k=2, now=clock)
    per = core.period_ns // core.step_ns
    assert len(port.waits) == 2 * per  # no physics skipped
    assert core.counts["overruns"] == 3 and core.counts["overrun_incidents"] == 1
