"""drillstring-replay: republish a recorded bag on DDS, paced by log time like `ros2 bag play`.

Node ``drillstring_replay``. Every selected topic gets a publisher with the QoS recorded in
its channel metadata (offered_qos_profiles; several offers are merged as rosbag2 does:
reliable only if every offer was, transient_local only if every offer was), and the
recorded CDR bytes are sent as they are. Message i goes out when

    monotonic() >= t0 + (log_time_i - log_time_first) / rate

(t0 = start of playback after --delay), so lateness never accumulates; messages sharing a
log time go out back to back, in file order. --clock publishes /clock = log_time before
the first message of each new log time (and the recorded /clock is then not replayed), so
use_sim_time nodes see the recorded time base.

--start S skips the first S s of the bag (log time) but begins with the last message
before S on each latched topic; --duration D plays D s of it; --loop starts over until
interrupted. --remap /a:=/b renames topics under namespace /a to /b
(repeatable). Only the rig's message types can be replayed (the transport needs their
type support); other topics are skipped with a warning. SIGINT/SIGTERM stop at once,
exit 0. At the end it prints what was published, and how late it ran, on stderr. On a
terminal a progress bar shows the bag time played; ``-q`` prints neither.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from drillstring_common.cli import EXIT_OK, Stopper, run_node, startup
from drillstring_common.errors import (
    DrillStringError,
    ParameterError,
    StartupError,
    UnknownNameError,
)
from drillstring_common.progress import progress
from drillstring_common.ros.node_main import add_backend_argument, node_ros_args
from drillstring_common.ros.qos import QosProfile
from drillstring_common.ros.topics import CLOCK_TOPIC
from drillstring_common.timebase import NS_PER_S, s_to_ns

PROG = "drillstring-replay"
NODE_NAME = "drillstring_replay"
#: Longest single sleep while waiting for a deadline, s (how fast a signal is noticed).
SLEEP_SLICE_S = 0.05


def merge_offers(offers: Sequence[Any]) -> QosProfile:
    """One publisher profile for a topic recorded with these offered profiles (``OfferedQos``):
    rosbag2's ``adapt_offer_to_recorded_offers``, :func:`drillstring_common.ros.qos.adapt_to_offers`
    (reliable only if every offer was, transient_local only if every offer was)."""
    from drillstring_common.ros.qos import adapt_to_offers

    return adapt_to_offers([o.to_profile() for o in offers])


def parse_remaps(items: Iterable[str]) -> list[tuple[str, str]]:
    """``/a:=/b`` strings to (from, to) namespace pairs.

    Raises
    ------
    ParameterError
        If an item is not ``/from:=/to`` with absolute names.
    """
    out = []
    for item in items:
        src, sep, dst = item.partition(":=")
        if not sep or not src.startswith("/") or not dst.startswith("/"):
            raise ParameterError(f"--remap {item!r}: must be /from:=/to (absolute namespaces)")
        out.append((src.rstrip("/") or "/", dst.rstrip("/") or "/"))
    return out


def remap(topic: str, remaps: Sequence[tuple[str, str]]) -> str:
    """Apply the first matching namespace remap to ``topic`` (whole name segments only)."""
    for src, dst in remaps:
        if src == "/":
            return (dst if dst != "/" else "") + topic
        if topic == src or topic.startswith(src + "/"):
            rest = topic[len(src):]
            return (dst if dst != "/" else "") + rest if rest else dst
    return topic


@dataclass
class PlayStats:
    """What a playback did: per-topic counts and lateness against the schedule."""

    published: dict[str, int] = field(default_factory=dict)
    clock_published: int = 0
    max_late_s: float = 0.0
    late_sum_s: float = 0.0
    loops: int = 0

    @property
    def total(self) -> int:
        """Messages published (recorded topics, not counting --clock)."""
        return sum(self.published.values())


class Player:
    """Publishers for a bag's topics and the paced playback loop.

    Parameters
    ----------
    node : Node
        Transport node to publish from.
    path : path-like
        The bag.
    topics : sequence of str or None
        Recorded topic names to play (before remapping); all if None.
    remaps : sequence of (str, str)
        Namespace remaps.
    clock : bool
        Publish /clock from the log times (and do not replay a recorded /clock).
    """

    def __init__(
        self, node: Any, path: str | Path, topics: Sequence[str] | None = None,
        remaps: Sequence[tuple[str, str]] = (), clock: bool = False,
    ) -> None:
        from drillstring_sim.bag.reader import open_bag

        self.path = Path(path)
        info = open_bag(self.path)
        want = None if topics is None else set(topics)
        if want is not None:
            missing = sorted(want - set(info.types))
            if missing:
                raise ParameterError(
                    f"--topics {', '.join(missing)}: not in {self.path} "
                    f"(topics: {', '.join(info.types) or 'none'})"
                )
        self.clock = clock
        #: the bag's span, first to last message (ns)
        self.duration_ns = info.duration_ns
        self.skipped: dict[str, str] = {}
        self.publishers: dict[str, Any] = {}
        self.stats = PlayStats()
        for t in info.topics:
            if want is not None and t.name not in want:
                continue
            if clock and t.name == CLOCK_TOPIC.name:
                self.skipped[t.name] = "replaced by --clock"
                continue
            if t.qos_error:
                self.skipped[t.name] = f"unreadable QoS ({t.qos_error})"
                continue
            try:
                qos = merge_offers(t.qos)
                pub = node.create_publisher(remap(t.name, remaps), t.type_name, qos)
            except (UnknownNameError, DrillStringError) as exc:
                self.skipped[t.name] = str(exc)
                continue
            self.publishers[t.name] = pub
            self.stats.published[t.name] = 0
        self._clock_pub = None
        if clock:
            self._clock_pub = node.create_publisher(
                CLOCK_TOPIC.name, CLOCK_TOPIC.type_name, CLOCK_TOPIC.qos
            )
        self._send = {name: _sender(pub) for name, pub in self.publishers.items()}

    def messages(self, start_s: float = 0.0, duration_s: float | None = None) -> Iterator[Any]:
        """The bag's messages on played topics inside the window, in log-time order.

        A window starting after the bag's start begins with the last message before it on
        each latched (transient_local) topic, stamped with the window's start: the state a
        late joiner of the recorded run would have received (e.g. WOB, controller enable).
        """
        from drillstring_sim.bag.reader import open_bag, read_bag

        info = open_bag(self.path)
        if info.start_ns is None:
            return
        lo = info.start_ns + s_to_ns(start_s)
        hi = None if duration_s is None else lo + s_to_ns(duration_s)
        latched = {name for name, pub in self.publishers.items()
                   if pub.qos.durability == "transient_local"}
        before: dict[str, Any] = {}
        for m in read_bag(self.path, topics=list(self.publishers)):
            if m.log_time_ns < lo:
                if m.topic in latched:
                    before[m.topic] = m
                continue
            if before:
                yield from sorted((b._replace(log_time_ns=lo) for b in before.values()),
                                  key=lambda b: b.topic)
                before = {}
            if hi is not None and m.log_time_ns > hi:
                return
            yield m
        if before:  # the window starts after the last message
            yield from sorted((b._replace(log_time_ns=lo) for b in before.values()),
                              key=lambda b: b.topic)

    def play(
        self, rate: float = 1.0, start_s: float = 0.0, duration_s: float | None = None,
        loop: bool = False, stopped: Any = lambda: False,
        progress: Callable[[float], None] | None = None,
    ) -> PlayStats:
        """Publish the window once (or until ``stopped()`` with ``loop``); returns the stats.

        Parameters
        ----------
        rate : float
            Bag seconds per wall second.
        start_s, duration_s : float, s of bag time
        loop : bool
        stopped : callable returning bool
            Polled while waiting; True ends playback.
        progress : callable, optional
            ``progress(t)`` with the bag time into the window (s) of each message published;
            back to 0 on each pass.
        """
        stats = self.stats
        clock_pub = self._clock_pub
        from drillstring_common.ros import msgs

        while not stopped():
            t0: float | None = None
            first_ns = 0
            last_clock: int | None = None
            for m in self.messages(start_s, duration_s):
                if t0 is None:
                    t0, first_ns = time.monotonic(), m.log_time_ns
                deadline = t0 + (m.log_time_ns - first_ns) / NS_PER_S / rate
                if not _sleep_until(deadline, stopped):
                    return stats
                late = time.monotonic() - deadline
                stats.max_late_s = max(stats.max_late_s, late)
                stats.late_sum_s += late
                if clock_pub is not None and m.log_time_ns != last_clock:
                    clock_pub.publish(msgs.Clock(clock=msgs.stamp_from_ns(m.log_time_ns)))
                    stats.clock_published += 1
                    last_clock = m.log_time_ns
                self._send[m.topic](m.data)
                stats.published[m.topic] += 1
                if progress is not None:
                    progress((m.log_time_ns - first_ns) / NS_PER_S)
            stats.loops += 1
            if not loop or t0 is None:
                break
        return stats

    def report(self) -> str:
        """Multi-line summary of :attr:`stats`."""
        s = self.stats
        mean = s.late_sum_s / s.total * 1e3 if s.total else 0.0
        lines = [
            f"published {s.total} messages ({s.loops} pass(es))"
            + (f", {s.clock_published} /clock" if self.clock else "")
            + f"; behind schedule: mean {mean:.3f} ms, max {s.max_late_s * 1e3:.3f} ms"
        ]
        for name, n in sorted(s.published.items()):
            lines.append(f"  {name} -> {self.publishers[name].topic}: {n}")
        for name, why in sorted(self.skipped.items()):
            lines.append(f"  {name}: not replayed ({why})")
        return "\n".join(lines)


def _sender(pub: Any) -> Any:
    """Send recorded bytes: raw if the transport can, else decode and publish."""
    if hasattr(pub, "publish_raw"):
        return pub.publish_raw
    from drillstring_common.ros import msgs

    type_name = pub.type_name
    return lambda data: pub.publish(msgs.decode(type_name, data))


def _sleep_until(deadline: float, stopped: Any) -> bool:
    """Sleep to ``deadline`` (monotonic s) in slices; False if ``stopped()`` became true."""
    while True:
        if stopped():
            return False
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return True
        time.sleep(min(remaining, SLEEP_SLICE_S))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("bag", type=Path, metavar="BAG",
                   help="the recording: an .mcap file or a ros2 bag record directory")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    p.add_argument("--clock", action="store_true", help="publish /clock from the log times")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="recorded topics to play")
    p.add_argument("--start", type=float, default=0.0, metavar="S",
                   help="skip the first S s of the bag")
    p.add_argument("--duration", type=float, metavar="D", help="play D s of the bag")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--remap", "--namespace-remap", action="append", default=[],
                   metavar="/FROM:=/TO", help="rename a namespace (repeatable)")
    p.add_argument("--delay", type=float, default=0.5, metavar="S",
                   help="wall s between creating the publishers and the first message, "
                   "for DDS discovery to match subscribers (default 0.5)")
    add_backend_argument(p)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="no progress bar and no report at the end (warnings still)")
    return p


def _err(msg: str) -> None:
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _err(f"warning: {message}")


def run(args: argparse.Namespace, stopper: Stopper) -> int:
    """Play the bag until its end (or ``stopper`` is set); returns the exit status."""
    from drillstring_common.ros.ros_args import RosArgs
    from drillstring_common.ros.transport import create_transport

    if not (math.isfinite(args.rate) and args.rate > 0):
        raise StartupError(f"--rate {args.rate!r}: must be a finite number > 0")
    if args.start < 0 or (args.duration is not None and args.duration < 0) or args.delay < 0:
        raise StartupError("--start, --duration and --delay must be >= 0 s")
    remaps = startup(lambda: parse_remaps(args.remap))
    if not (args.bag.is_file() or args.bag.is_dir()):
        raise StartupError(f"bag {str(args.bag)!r}: no such file or bag directory")
    ra = getattr(args, "ros_args", None) or RosArgs()
    transport = startup(lambda: create_transport(args.backend, args=ra))
    try:
        stopper.on_stop(transport.interrupt)
        node = startup(lambda: transport.create_node(NODE_NAME, "/"))
        # use_sim_time, and the parameter services every node has
        startup(lambda: node.declare_parameters([]))
        node.get_logger()
        player = startup(lambda: Player(node, args.bag, args.topics, remaps, args.clock))
        for name, why in player.skipped.items():
            _err(f"warning: not replaying {name}: {why}")
        if not player.publishers:
            raise StartupError(f"{args.bag}: nothing to replay")
        stopped = lambda: stopper.stopped
        _sleep_until(time.monotonic() + args.delay, stopped)
        span = max(0.0, player.duration_ns / NS_PER_S - args.start)
        window = span if args.duration is None else min(span, args.duration)
        with progress(window, f"replay {args.bag.name}", quiet=args.quiet,
                      loggers=(node.get_logger(),)) as bar:
            player.play(args.rate, args.start, args.duration, args.loop, stopped,
                        progress=bar.update_to)
        if not args.quiet:
            _err(player.report())
    finally:
        transport.close()
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``drillstring-replay``: 0 ok (also when interrupted), 2 bad input."""
    warnings.showwarning = _show_warning  # a recovered (truncated) bag: one line, once
    warnings.simplefilter("once")
    argv = sys.argv[1:] if argv is None else list(argv)

    def body(stopper: Stopper) -> int:
        ra = node_ros_args(argv, NODE_NAME)
        args = build_parser().parse_args(ra.rest)
        args.ros_args = ra
        return run(args, stopper)

    return run_node(PROG, body)


if __name__ == "__main__":
    sys.exit(main())
