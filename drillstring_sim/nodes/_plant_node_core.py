"""The plant node's logic without a transport: inputs, watchdog, counters, lockstep and pacing.

:class:`PlantNodeCore` wraps a plant (either string model, through
:func:`drillstring_sim.plant_models.make_plant`) on an integer-nanosecond node time. The node adapter (:mod:`drillstring_sim.nodes.plant`) feeds it
decoded messages and asks it for samples and diagnostics; everything here takes time as
an argument (the core's own node time), so it is unit-tested without DDS.

Input rules (validate at the boundary, keep the last valid value, count, log once per
incident):

- a table torque command must be finite with ``|u| <= max_torque_command``;
- a WOB must be finite and ``>= 0``; it takes effect at the next step boundary.

Watchdog: when the node time since the last valid command (or since the start) exceeds
``watchdog_timeout``, the plant holds ``safe_torque`` until a valid command arrives.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from drillstring_common.errors import ParameterError
from drillstring_common.ros.clock import PacedClock
from drillstring_common.ros.latency import LatencyHistogram
from drillstring_common.timebase import ns_to_s, s_to_ns
from drillstring_sim.plant_models import PlantModel, PlantSample, PlantSettings, make_plant

#: DiagnosticStatus levels (diagnostic_msgs), repeated here so the core needs no msgs import.
OK, WARN, ERROR = 0, 1, 2
COUNTERS = (
    "commands",
    "rejected_torque",
    "wob_messages",
    "rejected_wob",
    "watchdog_trips",
    "missed_commands",
    "overruns",
    "overrun_incidents",
)


@dataclass(frozen=True)
class Diagnostics:
    """The plant's status as data (one ``diagnostic_msgs/DiagnosticStatus``).

    Attributes
    ----------
    level : int
        0 OK, 1 WARN, 2 ERROR.
    name, message, hardware_id : str
    values : tuple of (str, str)
        Key/value pairs, in a fixed order.
    """

    level: int
    name: str
    message: str
    hardware_id: str
    values: tuple[tuple[str, str], ...]

    def as_dict(self) -> dict[str, str]:
        return dict(self.values)


def _number(value: object) -> float | None:
    """``value`` as a float if it is a real number (bool excluded), else None."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


class PlantNodeCore:
    """Plant, held inputs, watchdog and counters on an integer-nanosecond node time.

    Parameters
    ----------
    cfg : PlantConfig or DistributedPlantConfig
    node_name : str
        Used in the diagnostics status name (``"<node_name>: plant"``).

    Attributes
    ----------
    t_ns : int
        Node time, ns (starts at 0).
    counts : dict of str to int
        :data:`COUNTERS`.
    logs : list of (int, str)
        ``(logging level, message)`` produced since the adapter last drained it.
    """

    def __init__(self, cfg: PlantSettings, *, node_name: str = "drillstring_plant") -> None:
        self.cfg = cfg
        self.node_name = node_name
        self.plant: PlantModel = make_plant(cfg)
        self.period_ns = s_to_ns(cfg.publish_period)
        self.step_ns = s_to_ns(cfg.physics_step)
        self.timeout_ns = s_to_ns(cfg.watchdog_timeout)
        self.t_ns = 0
        self.commanded = cfg.initial_torque
        self.last_command_ns = 0  # the start counts as a command: the watchdog needs a reference
        self.tripped = False
        self.pending_wob: float | None = None
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.logs: list[tuple[int, str]] = []
        self._incident = {"torque": 0, "wob": 0}  # rejections in the current incident

    def retune(self, cfg: PlantSettings) -> None:
        """Take the settings of ``cfg`` that may change while running (watchdog timeout, safe
        torque, command limit); the chain and the integration stay as they started."""
        self.cfg = cfg
        self.timeout_ns = s_to_ns(cfg.watchdog_timeout)

    # --- inputs -----------------------------------------------------------------------------

    def _reject(self, kind: str, value: object, rule: str) -> bool:
        self.counts[f"rejected_{kind}"] += 1
        self._incident[kind] += 1
        if self._incident[kind] == 1:  # once per incident: the first of a run of bad inputs
            t = ns_to_s(self.t_ns)
            self._log(logging.WARNING, f"rejected {kind} {value!r} at t = {t:.3f} s: {rule}; "
                      "keeping the last valid value (further rejections counted silently)")
        return False

    def _valid(self, kind: str) -> None:
        n = self._incident[kind]
        if n:
            self._incident[kind] = 0
            self._log(logging.INFO, f"{kind} input valid again after {n} rejected message(s)")

    def on_torque(self, value: object) -> bool:
        """A ``table_torque`` command (N·m) received now; returns whether it was accepted."""
        u = _number(value)
        if u is None or not math.isfinite(u):
            return self._reject("torque", value, "must be a finite number")
        if abs(u) > self.cfg.max_torque_command:
            limit = self.cfg.max_torque_command
            return self._reject("torque", value, f"|u| must be <= max_torque_command = {limit}")
        self._valid("torque")
        self.counts["commands"] += 1
        self.commanded = u
        self.last_command_ns = self.t_ns
        if self.tripped:
            self.tripped = False
            t = ns_to_s(self.t_ns)
            self._log(logging.INFO, f"watchdog: commands are back at t = {t:.3f} s; "
                      f"applying {u!r} N·m")
        return True

    def on_wob(self, value: object) -> bool:
        """A WOB (N) received now; it takes effect at the next step boundary."""
        self.counts["wob_messages"] += 1
        w = _number(value)
        if w is None or not math.isfinite(w):
            return self._reject("wob", value, "must be a finite number")
        if w < 0.0:
            return self._reject("wob", value, "must be >= 0 N")
        self._valid("wob")
        self.pending_wob = w
        return True

    def command_missing(self) -> None:
        """Lockstep: the command for the current sample did not arrive in time."""
        self.counts["missed_commands"] += 1

    def count_overrun(self, *, after_overrun: bool = False) -> None:
        """Real-time mode: a step finished after its deadline.

        ``after_overrun``: the step before was late too. A stall of n periods makes n late
        steps (the loop catches up) but one incident: ``overrun_incidents`` counts those."""
        self.counts["overruns"] += 1
        if not after_overrun:
            self.counts["overrun_incidents"] += 1

    # --- stepping ---------------------------------------------------------------------------

    def watchdog(self) -> float:
        """Check the watchdog at the current node time; returns the torque to apply (N·m)."""
        if not self.tripped and self.t_ns - self.last_command_ns > self.timeout_ns:
            self.tripped = True
            self.counts["watchdog_trips"] += 1
            self._log(logging.WARNING, "watchdog: no valid torque command for more than "
                      f"{self.cfg.watchdog_timeout} s at t = {ns_to_s(self.t_ns):.3f} s; "
                      f"applying safe torque {self.cfg.safe_torque} N·m")
        return self.cfg.safe_torque if self.tripped else self.commanded

    def apply_inputs(self) -> float:
        """Hold the torque to apply from now (watchdog checked); returns it, N·m."""
        u = self.watchdog()
        self.plant.set_torque(u)
        return u

    def advance(self, t_end_ns: int) -> None:
        """Integrate to ``t_end_ns`` with the held inputs, then apply a pending WOB."""
        self.plant.advance(ns_to_s(t_end_ns))
        self.t_ns = int(t_end_ns)
        self.apply_pending_wob()

    def apply_pending_wob(self) -> None:
        """Bring a WOB received so far into force now (a step boundary)."""
        if self.pending_wob is not None:
            # the same value again (a latched setpoint re-sent) is no step: leave the stepper be
            if self.pending_wob != self.plant.wob:
                self.plant.set_wob(self.pending_wob)
            self.pending_wob = None

    def sample(self) -> PlantSample:
        """The plant's outputs now; ``drive_torque`` is the torque held at this instant."""
        return self.plant.sample()

    # --- status -----------------------------------------------------------------------------

    def _log(self, level: int, text: str) -> None:
        self.logs.append((level, text))

    def drain_logs(self) -> list[tuple[int, str]]:
        out, self.logs = self.logs, []
        return out

    def diagnostics(self, extra: dict[str, str] | None = None) -> Diagnostics:
        """The current status: level WARN while the watchdog has tripped."""
        s = self.plant
        mode = "stick" if s.mode == 0 else "slip"
        c = self.counts
        values = [
            ("mode", mode),
            ("watchdog", "tripped" if self.tripped else "ok"),
            ("sim_time", f"{ns_to_s(self.t_ns):.9f}"),
            ("torque_applied", repr(float(s.torque))),
            ("torque_commanded", repr(float(self.commanded))),
            ("wob", repr(float(s.wob))),
            *((k, str(c[k])) for k in COUNTERS),
        ]
        values += sorted((extra or {}).items())
        if self.tripped:
            level, msg = WARN, f"watchdog tripped: safe torque {self.cfg.safe_torque} N·m applied"
        else:
            level, msg = OK, f"running, bit in {mode}"
        return Diagnostics(level, f"{self.node_name}: plant", msg, "drillstring_sim",
                           tuple(values))


# --- time protocols ---------------------------------------------------------------------------
#
# How the node advances, written against a small port instead of a transport, so the lockstep
# handshake and the paced schedule are tested with a scripted port and a fake clock.


class NodePort(Protocol):
    """What the time protocols need from the node adapter."""

    @property
    def stopped(self) -> bool:
        """A stop was requested (Ctrl-C, SIGTERM, the end of the launch)."""

    def publish_sample(self) -> None:
        """Publish the outputs at the core's current node time."""

    def spin(self, timeout_s: float) -> None:
        """Take the messages that arrive within ``timeout_s`` wall seconds (0: those here)."""

    def wait_until(self, deadline: float) -> None:
        """Take messages until the monotonic time ``deadline`` (s)."""

    def flush_logs(self) -> None:
        """Hand the core's queued log lines to the node's logger."""

    def announce_hold(self, t_ns: int) -> None:
        """Lockstep: say that the plant holds at sample ``t_ns`` for a peer's ack."""


class LockstepGate:
    """Lockstep's answer rule: after sample k, one command and every peer's ack covering t_k.

    A peer's ack stamped t_h covers every sample up to t_h: it promises that the peer has
    nothing to put in force before sample t_h + period. A peer that acks each sample as it
    comes stamps it t_k; one that knows it has nothing due for a while (the rig's launcher,
    between scheduled events) acks ahead and stays off the round trip until then.

    Parameters
    ----------
    peers : int
        Peers on ``lockstep/ack`` (the launcher, the replay ...) whose acks must cover each
        sample, >= 0.
    """

    def __init__(self, peers: int) -> None:
        if isinstance(peers, bool) or not isinstance(peers, int) or peers < 0:
            raise ParameterError(f"lockstep peers {peers!r}: must be an integer >= 0")
        self.peers = peers
        self.t_ns: int | None = None
        self.commands = 0
        #: peer -> the latest sample time its acks cover (ns)
        self.horizons: dict[str, int] = {}

    def sample_out(self, t_ns: int) -> None:
        """Sample ``t_ns`` was published: commands for earlier samples no longer count."""
        self.t_ns, self.commands = int(t_ns), 0

    def on_command(self) -> None:
        self.commands += 1

    def on_ack(self, t_ns: int, peer: str) -> None:
        """A peer's ack covering the samples up to ``t_ns``; an older one changes nothing."""
        t_ns = int(t_ns)
        if t_ns > self.horizons.get(peer, -1):
            self.horizons[peer] = t_ns

    @property
    def acks(self) -> set[str]:
        """The peers whose acks cover the current sample."""
        t = self.t_ns
        return set() if t is None else {p for p, h in self.horizons.items() if h >= t}

    @property
    def answered(self) -> bool:
        return self.commands >= 1 and len(self.acks) >= self.peers

    @property
    def held(self) -> bool:
        """The command is in and only a peer's ack is missing: the plant holds for it."""
        return self.t_ns is not None and self.commands >= 1 and len(self.acks) < self.peers


def await_answer(gate: LockstepGate, port: NodePort, timeout_s: float,
                 now: Callable[[], float] = time.monotonic) -> bool:
    """Spin until ``gate`` is answered (True), or the timeout or a stop (False).

    Once the command is in and a peer's ack is still missing, the plant announces that it
    holds (:meth:`NodePort.announce_hold`), once per sample: a peer that acks ahead hears
    from the plant only at the samples where it is needed.
    """
    deadline = now() + timeout_s
    announced = False
    while not gate.answered:
        if port.stopped:
            return False
        remaining = deadline - now()
        if remaining <= 0:
            return False
        if not announced and gate.held:
            port.announce_hold(gate.t_ns)
            announced = True
        port.spin(min(remaining, 0.5))
    # peers ack only after their WOB/enable writes were acknowledged by our reader: take what
    # is already here before moving on
    port.spin(0.0)
    return True


def run_lockstep(core: PlantNodeCore, gate: LockstepGate, port: NodePort, *,
                 end_k: int | None, timeout_s: float,
                 now: Callable[[], float] = time.monotonic) -> None:
    """Publish sample k, wait for its answers, apply them, advance one publish period; repeat.

    Stops after sample ``end_k`` (None: until stopped). A sample left unanswered within
    ``timeout_s`` counts as a missed command and the plant moves on under the watchdog's rules
    (logged once per run of misses), so a dead controller never freezes the plant.
    """
    k = missing = 0
    while not port.stopped:
        port.publish_sample()
        gate.sample_out(core.t_ns)
        if not await_answer(gate, port, timeout_s, now):
            if port.stopped:
                break
            core.command_missing()
            missing += 1
            if missing == 1:
                core._log(logging.WARNING,
                          f"lockstep: no command (or {gate.peers} ack(s)) for "
                          f"t = {ns_to_s(core.t_ns):.3f} s within {timeout_s:g} s; "
                          "holding the last command under watchdog rules")
        elif missing:
            core._log(logging.INFO, f"lockstep: answers are back after {missing} missing step(s)")
            missing = 0
        port.flush_logs()
        if end_k is not None and k >= end_k:
            break
        core.apply_inputs()
        k += 1
        core.advance(k * core.period_ns)


def run_paced(core: PlantNodeCore, port: NodePort, *, rate: float, end_k: int | None,
              lateness: LatencyHistogram | None = None,
              now: Callable[[], float] = time.monotonic) -> PacedClock:
    """Step the physics against ``rate`` x the monotonic clock, publishing every period.

    Node time 0 is when sample 0 is out (the first write's lazy set-up in the middleware must
    not eat the first step's budget). Step i+1 is computed from its start time on and must be
    done by its deadline; a late step counts an overrun (a stall of n steps is one incident)
    and the loop catches up without skipping physics. Returns the clock it paced against.
    """
    per_sample = core.period_ns // core.step_ns
    port.publish_sample()
    clock = PacedClock(rate, origin=now())
    start = clock.origin
    was_late = False
    i = 0
    while not port.stopped:
        if end_k is not None and i >= end_k * per_sample:
            break
        if lateness is not None:
            lateness.record((now() - start) * 1e6)
        core.apply_inputs()
        core.advance((i + 1) * core.step_ns)
        deadline = clock.deadline((i + 1) * core.step_ns)
        late = now() > deadline
        if late:
            core.count_overrun(after_overrun=was_late)
        was_late = late
        port.wait_until(deadline)
        start = deadline
        i += 1
        if i % per_sample == 0:
            port.publish_sample()
        port.flush_logs()
    return clock
