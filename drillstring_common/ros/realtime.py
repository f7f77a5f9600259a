"""Process-level real-time knobs of the rig's nodes (Linux), all off by default.

What keeps a 1 kHz Python loop on time is mostly *not sleeping through the deadline*: the
OS timer that wakes a sleeping thread is the jitter source. On the 2-vCPU development VM a
bare loop sleeping to 1 ms deadlines woke ~0.1 ms late at the median and more than a whole
period late ~200 times a minute; the same loop polling the clock on its own CPU missed ~20
(hypervisor stalls of up to a few ms that no guest program can avoid), see
``benchmarks/bench_realtime.py``. Hence:

- ``--busy-wait`` (the plant's and the controller's): poll instead of sleeping;
- ``--poll-us US`` (:func:`poll_then_spin`): before each blocking wait, keep taking messages
  for up to US µs. A lockstep round trip is shorter than a halted vCPU's wake-up: a node
  that sleeps as soon as it has answered pays that wake-up on every step (the rig passes
  :data:`LOCKSTEP_POLL_US` in lockstep, ``benchmarks/bench_lockstep.py``);
- ``--cpu CPUS`` (:class:`RealtimeSetup`): the node's own loop on CPUS, its middleware threads
  on the other CPUs;
- ``--rt-priority N`` (:func:`set_rt_priority`): SCHED_FIFO for the process; refused together
  with ``--busy-wait`` where the kernel throttles real-time threads
  (:func:`check_busy_wait_priority`);
- ``--cpu-dma-latency US`` (:class:`CpuLatencyRequest`): hold ``/dev/cpu_dma_latency``
  (Linux PM QoS) so idle CPUs poll instead of halting, as cyclictest does.

Missing privileges are warnings, not errors: the node runs, with more jitter.
"""

from __future__ import annotations

import argparse
import logging
import os
import struct
import time
from collections.abc import Callable

from drillstring_common.errors import ParameterError

#: The kernel's real-time throttling settings (µs; runtime -1 = no throttling).
RT_RUNTIME = "/proc/sys/kernel/sched_rt_runtime_us"
RT_PERIOD = "/proc/sys/kernel/sched_rt_period_us"
#: The kernel's PM QoS request file (open + write an int32 µs bound; the request lasts while
#: the file stays open).
CPU_DMA_LATENCY = "/dev/cpu_dma_latency"
#: CPU numbers accepted by ``--cpu`` (Linux's largest NR_CPUS).
MAX_CPUS = 8192
#: ``--poll-us`` the rig gives its lockstep plant and controller (µs): longer than a step's
#: round trip on the 2-vCPU VM (~0.2 ms), so each answer is taken without a wake-up.
LOCKSTEP_POLL_US = 300


def poll_seconds(args: argparse.Namespace) -> float:
    """``--poll-us`` in seconds (0 for a node without the option).

    Raises
    ------
    ParameterError
        If it is not an integer >= 0.
    """
    poll_us = getattr(args, "poll_us", 0)
    if isinstance(poll_us, bool) or not isinstance(poll_us, int) or poll_us < 0:
        raise ParameterError(f"--poll-us {poll_us!r}: must be an integer number of µs >= 0")
    return poll_us * 1e-6


def poll_then_spin(spin_once: Callable[[float], int], timeout_s: float, poll_s: float,
                   clock: Callable[[], float] = time.perf_counter) -> int:
    """``spin_once(timeout_s)``, but taking messages without sleeping for the first
    ``poll_s`` seconds (0: sleep at once), yielding the CPU between polls to any thread that
    is ready (a recording rig: the recorder, 12 % faster than polling without yielding).

    Returns what ``spin_once`` returned: the callbacks run (0 when the timeout passed).
    """
    if poll_s <= 0 or timeout_s <= 0:
        return spin_once(timeout_s)
    start = clock()
    end = start + min(poll_s, timeout_s)
    while True:
        ran = spin_once(0.0)
        if ran:
            return ran
        os.sched_yield()  # a recorder beside us gets the CPU at once, not on preemption
        now = clock()
        if now >= end:
            return spin_once(max(0.0, timeout_s - (now - start)))


def set_rt_priority(priority: int, log: logging.Logger) -> bool:
    """Ask for SCHED_FIFO at ``priority`` (1..99) for this process, before the transport starts
    (Cyclone's threads inherit it). 0 leaves the scheduler alone. Without the privilege this is
    a warning, not an error: the node runs, with more deadline misses under load."""
    if isinstance(priority, bool) or not isinstance(priority, int):
        raise ParameterError(f"--rt-priority {priority!r}: must be an integer")
    if priority == 0:
        return False
    if not 1 <= priority <= 99:
        raise ParameterError(f"--rt-priority {priority}: must be 0 (off) or 1..99")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError, AttributeError) as e:
        log.warning("--rt-priority %d: cannot switch to SCHED_FIFO (%s); running unprioritised",
                    priority, e)
        return False
    return True


class CpuLatencyRequest:
    """A PM QoS CPU latency bound held while this object is open.

    Parameters
    ----------
    bound_us : int or None
        Largest acceptable CPU wake-up latency, µs (0: never enter a halt state). None: no
        request (the object does nothing).
    log : logging.Logger
    path : str
        The request file (tests point it elsewhere).

    Attributes
    ----------
    active : bool
        Whether the kernel holds the request now.
    """

    def __init__(self, bound_us: int | None, log: logging.Logger,
                 path: str = CPU_DMA_LATENCY) -> None:
        self._fd: int | None = None
        if bound_us is None:
            return
        if isinstance(bound_us, bool) or not isinstance(bound_us, int) or not (
            0 <= bound_us <= 2_000_000_000
        ):
            raise ParameterError(
                f"--cpu-dma-latency {bound_us!r}: must be an integer number of µs >= 0"
            )
        try:
            fd = os.open(path, os.O_WRONLY)
        except OSError as e:
            log.warning("--cpu-dma-latency %d: cannot open %s (%s); CPUs may halt when idle",
                        bound_us, path, e.strerror or e)
            return
        try:
            os.write(fd, struct.pack("=i", bound_us))
        except OSError as e:
            os.close(fd)
            log.warning("--cpu-dma-latency %d: %s refused the request (%s)", bound_us, path,
                        e.strerror or e)
            return
        self._fd = fd

    @property
    def active(self) -> bool:
        return self._fd is not None

    def close(self) -> None:
        """Drop the request (closing the file is what ends it)."""
        if self._fd is not None:
            fd, self._fd = self._fd, None
            os.close(fd)

    def __enter__(self) -> CpuLatencyRequest:  # noqa: PYI034 (typing.Self needs 3.11)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def rt_throttling(runtime_path: str = RT_RUNTIME,
                  period_path: str = RT_PERIOD) -> tuple[int, int] | None:
    """``(runtime_us, period_us)`` the kernel allows SCHED_FIFO threads, None if unthrottled
    (or not Linux)."""
    try:
        with open(runtime_path, encoding="ascii") as f:
            runtime = int(f.read())
        with open(period_path, encoding="ascii") as f:
            period = int(f.read())
    except (OSError, ValueError):
        return None
    return None if runtime < 0 else (runtime, period)


def check_busy_wait_priority(busy_wait: bool, priority: int,
                             throttling: tuple[int, int] | None) -> None:
    """Refuse a spinning SCHED_FIFO loop where the kernel throttles real-time threads: it would
    be stopped for ``period - runtime`` µs every period (50 ms a second by default)."""
    if busy_wait and priority > 0 and throttling is not None:
        runtime, period = throttling
        raise ParameterError(
            f"--busy-wait with --rt-priority {priority}: the kernel lets SCHED_FIFO threads "
            f"run {runtime} of every {period} µs (kernel.sched_rt_runtime_us), so a spinning "
            f"real-time loop would stall {(period - runtime) / 1000:g} ms every "
            f"{period / 1e6:g} s; use one of the two options (or set "
            "kernel.sched_rt_runtime_us = -1)"
        )


def parse_cpus(spec: str | None) -> set[int] | None:
    """``"1"`` or ``"0,1"`` or ``"2-3"`` as a set of CPU numbers; None for None."""
    if spec is None:
        return None
    cpus: set[int] = set()
    try:
        for part in spec.split(","):
            lo, _, hi = part.strip().partition("-")
            first, last = int(lo), int(hi or lo)
            if first < 0 or last < first or last >= MAX_CPUS:
                raise ValueError
            cpus.update(range(first, last + 1))
    except ValueError:
        raise ParameterError(
            f"--cpu {spec!r}: must be CPU numbers below {MAX_CPUS} like 1, 0,1 or 2-3"
        ) from None
    return cpus


def check_cpus(cpus: set[int] | None) -> set[int] | None:
    """``cpus`` if this process may run on all of them (Linux), else a ParameterError."""
    if cpus is None or not hasattr(os, "sched_getaffinity"):
        return cpus
    available = os.sched_getaffinity(0)
    if not cpus <= available:
        raise ParameterError(
            f"--cpu {','.join(map(str, sorted(cpus)))}: not all of these CPUs are available "
            f"(this process may use {','.join(map(str, sorted(available)))})"
        )
    return cpus


def pin_thread(cpus: set[int] | None, log: logging.Logger) -> bool:
    """Bind the calling thread (Linux: affinity is per thread) to ``cpus`` (checked with
    :func:`check_cpus` beforehand); None: no change.

    Threads started earlier (Cyclone's receive threads) keep their affinity, so the node's
    own loop can have a CPU while the middleware runs on the others.
    """
    if cpus is None:
        return False
    if not hasattr(os, "sched_setaffinity"):
        log.warning("--cpu: CPU affinity is not supported on this platform")
        return False
    os.sched_setaffinity(0, cpus)
    return True


def add_realtime_arguments(parser: argparse.ArgumentParser, *, busy_wait_help: str | None = None) -> None:
    """The real-time options every rig node takes (all off by default)."""
    g = parser.add_argument_group("real time (Linux; all off by default)")
    g.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="run with SCHED_FIFO priority N (1..99; needs the privilege); 0 = off")
    g.add_argument("--cpu-dma-latency", type=int, metavar="US",
                   help=f"hold {CPU_DMA_LATENCY} at US µs while running (PM QoS; 0 keeps idle "
                   "CPUs polling instead of halting, as cyclictest does; needs write access)")
    g.add_argument("--cpu", metavar="CPUS",
                   help="give the node's own loop these CPUs (e.g. 1 or 2-3) and its "
                   "middleware threads the others (when there are others)")
    g.add_argument("--poll-us", type=int, default=0, metavar="US",
                   help="before each blocking wait, keep taking messages for up to US µs "
                   "(lockstep: the answer comes sooner than a sleeping CPU wakes up); "
                   "0 = sleep at once (default)")
    if busy_wait_help is not None:
        g.add_argument("--busy-wait", action="store_true", help=busy_wait_help)


class RealtimeSetup:
    """What :func:`add_realtime_arguments` asked for, applied in two steps.

    :meth:`before_transport` (priority: the middleware's threads inherit it; the PM QoS
    request) and :meth:`after_transport` (thread pinning: only the node's own loop).
    """

    def __init__(self, args: argparse.Namespace, log: logging.Logger) -> None:
        # a node without the options (the WOB tool, the recorder) runs with all of them off
        self.rt_priority = getattr(args, "rt_priority", 0)
        self.cpu_dma_latency = getattr(args, "cpu_dma_latency", None)
        self.log = log
        self.cpus = check_cpus(parse_cpus(getattr(args, "cpu", None)))
        self.latency: CpuLatencyRequest | None = None
        #: seconds to poll before each blocking wait (``--poll-us``)
        self.poll_s = poll_seconds(args)
        if self.cpu_dma_latency is not None and self.cpu_dma_latency < 0:
            raise ParameterError(
                f"--cpu-dma-latency {self.cpu_dma_latency}: must be an integer number of µs >= 0"
            )
        if not 0 <= self.rt_priority <= 99:
            raise ParameterError(f"--rt-priority {self.rt_priority}: must be 0 (off) or 1..99")
        check_busy_wait_priority(getattr(args, "busy_wait", False), self.rt_priority,
                                 rt_throttling())

    def before_transport(self) -> None:
        """Priority and CPUs the middleware's threads inherit; the PM QoS request."""
        set_rt_priority(self.rt_priority, self.log)
        if self.cpus is not None and hasattr(os, "sched_getaffinity"):
            rest = os.sched_getaffinity(0) - self.cpus
            if rest:
                pin_thread(rest, self.log)
        self.latency = CpuLatencyRequest(self.cpu_dma_latency, self.log)

    def after_transport(self) -> None:
        """The node's own loop (this thread) onto its CPUs."""
        pin_thread(self.cpus, self.log)

    def close(self) -> None:
        if self.latency is not None:
            self.latency.close()

