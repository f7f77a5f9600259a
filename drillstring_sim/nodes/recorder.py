"""drillstring-record: record the rig's topics from DDS into a rosbag2-compatible MCAP file.

Node ``drillstring_recorder``. By default it records every rig topic under NAMESPACE
(the table in drillstring_common.ros.topics) plus /clock and /diagnostics; TOPIC arguments pick a
subset (relative names resolve under NAMESPACE). Payloads are stored as the CDR bytes
received from DDS, padding included (the dds backend's raw subscriptions); a backend
without raw samples (rclpy) gets the decoded sample re-encoded with msgs.encode, which is
the same classic CDR minus any trailing alignment padding the sender added.

QoS, as rosbag2 does it: a topic is subscribed once its first publisher is discovered, with
a request that matches every publisher known then (reliable only if all are, TRANSIENT_LOCAL
only if all latch: the last WOB and controller enable sent before the recorder started are
captured), KEEP_ALL; a publisher found later that those readers cannot match (an operator's
VOLATILE `ros2 topic pub` beside the rig's latched WOB) gets a reader of its own, each
sample recorded once. A channel is written at its topic's first message, with the QoS its
publishers offered (rclpy backend: the rig's table, topics.py).

Times (--clock):
  sim   log_time is sim time: the value of the last /clock message *sent* at or before the
        message was sent (both by the senders' DDS source timestamps), 0 before the first
        /clock. In a lockstep run the plant sends /clock = t_k, then sample k, and the
        controller's command for sample k is sent before /clock = t_k+1, so all of them get
        log_time t_k. A message is written once a later /clock has arrived, or when no
        /clock has arrived for 0.1 s (wall), so late deliveries are ordered correctly; one
        that arrives after later messages were written gets the /clock of its arrival.
  wall  log_time is the wall-clock (system, ns since the epoch) receive time.
  auto  (default; sim when the node's use_sim_time parameter is true) sim if a /clock message
        arrives within --clock-wait s of the first
        message on a topic that is not latched, else wall; fixed for the whole file.
        (Latched setpoints such as WOB are sent at start-up, long before the plant's
        first /clock, so they do not start the wait.) Messages are held in memory until
        the choice is made.
publish_time is the header stamp of messages that have one (JointState, DiagnosticArray),
the clock value of /clock, else log_time.

Durability: a chunk is flushed to the OS at least every --flush-interval s (1 s), so a
SIGKILL loses at most about that much; `drillstring-bag repair` rewrites such a file whole.
SIGINT/SIGTERM finish the file (summary, indexes) and exit 0. An output that cannot be
created is exit 2 before anything is recorded; a write error while recording (disk full)
stops the recording with a message and exit 1, leaving the file readable up to its last
flushed chunk.

Once its subscriptions exist it prints the line `ready` on stdout (flushed); everything
else goes to stderr. At exit it reports messages received and written, per topic.
"""

from __future__ import annotations

import argparse
import bisect
import struct
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from drillstring_common.cli import EXIT_FAILED, EXIT_OK, Stopper, run_node, startup
from drillstring_common.errors import BagError, ParameterError, StartupError, UnknownNameError
from drillstring_common.ros import cdr
from drillstring_common.ros.node_main import add_backend_argument, node_ros_args
from drillstring_common.ros.qos import QosProfile, lossless
from drillstring_common.ros.topics import ALL_TOPICS, CLOCK_TOPIC, DEFAULT_NAMESPACE, TopicSpec
from drillstring_common.timebase import NS_PER_S, stamp_to_ns

PROG = "drillstring-record"
NODE_NAME = "drillstring_recorder"
ClockMode = Literal["sim", "wall", "auto"]

#: Types whose first member is a std_msgs/Header (or, for Clock, a Time): their stamp sits
#: right after the 4-byte CDR header, int32 sec then uint32 nanosec.
_STAMPED = frozenset(
    {"sensor_msgs/msg/JointState", "diagnostic_msgs/msg/DiagnosticArray", "rosgraph_msgs/msg/Clock"}
)
#: Wall time without a new /clock after which held messages are written anyway, s.
CLOCK_HOLD_S = 0.1
#: Poll period of the take loop, s. The readers keep every sample (KEEP_ALL) meanwhile, so
#: polling in batches instead of waking per sample only adds latency, and saves the
#: per-wake-up cost (a take on every subscription) that dominates at 1 kHz.
POLL_S = 0.01


def stamp_of(type_name: str, data: bytes) -> int | None:
    """Sender time stamp of a serialized message, ns, or None (no stamp, negative, short).

    Parameters
    ----------
    type_name : str
        ROS type name; only :data:`_STAMPED` types have a stamp.
    data : bytes
        Classic CDR including the 4-byte encapsulation header.
    """
    if type_name not in _STAMPED or len(data) < 12:
        return None
    order = cdr.BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        return None
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    if sec < 0 or nanosec >= NS_PER_S:
        return None
    return stamp_to_ns(sec, nanosec)


@dataclass
class TopicStats:
    """Per-topic counters: messages received from DDS and written to the bag."""

    received: int = 0
    written: int = 0


@dataclass
class Sequencer:
    """Assigns log and publish times and releases messages in order (no I/O, no clock).

    Parameters
    ----------
    types : dict
        Topic -> ROS type name.
    mode : {"sim", "wall", "auto"}
        See the module docstring.
    clock_topic : str
        Topic carrying ``rosgraph_msgs/Clock``.
    clock_wait_s : float, s
        ``auto``: how long after the first message on a topic not in ``latched`` to wait for
        a /clock before choosing wall.
    hold_s : float, s
        ``sim``: how long without a new /clock before held messages are released.
    latched : frozenset of str
        Topics whose messages do not start the ``auto`` wait (latched setpoints).
    """

    types: dict[str, str]
    mode: ClockMode = "auto"
    clock_topic: str = CLOCK_TOPIC.name
    clock_wait_s: float = 2.0
    hold_s: float = CLOCK_HOLD_S
    latched: frozenset[str] = frozenset()
    chosen: Literal["sim", "wall"] | None = None
    # entries: (source ns, 0 for /clock else 1, arrival index, topic, data, receive ns, mono s)
    _pending: list[tuple] = field(default_factory=list)
    _index: int = 0
    _now_clock: int = 0
    _newest_clock_src: int = -1
    _last_clock_mono: float | None = None
    _first_mono: float | None = None

    def __post_init__(self) -> None:
        if self.mode not in ("sim", "wall", "auto"):
            raise ParameterError(f"clock mode {self.mode!r}: must be sim, wall or auto")
        if self.mode != "auto":
            self.chosen = self.mode

    @property
    def pending(self) -> int:
        """Messages held, not yet released."""
        return len(self._pending)

    def add(self, topic: str, data: bytes, source_ns: int, receive_ns: int, mono: float) -> None:
        """Queue one received message.

        Parameters
        ----------
        topic : str
        data : bytes
            CDR as received.
        source_ns : int, ns
            Sender's wall-clock write time (DDS source timestamp); ``receive_ns`` if unknown.
        receive_ns : int, ns
            Local wall-clock receive time.
        mono : float, s
            Local monotonic receive time (for the hold and wait timers).
        """
        is_clock = topic == self.clock_topic and stamp_of(self.types[topic], data) is not None
        self._pending.append(
            (source_ns, 0 if is_clock else 1, self._index, topic, data, receive_ns, mono)
        )
        self._index += 1
        if self._first_mono is None and topic not in self.latched:
            self._first_mono = mono
        if is_clock:
            self._last_clock_mono = mono
            self._newest_clock_src = max(self._newest_clock_src, source_ns)
            if self.chosen is None:
                self.chosen = "sim"

    def release(self, now_mono: float, final: bool = False) -> list[tuple[str, bytes, int, int]]:
        """Messages ready to write, in order, as ``(topic, data, log_ns, publish_ns)``.

        Parameters
        ----------
        now_mono : float, s
            Current monotonic time.
        final : bool
            Release everything (shutdown); ``auto`` without any /clock then means wall.
        """
        if not self._pending:
            return []
        if self.chosen is None:
            first = self._first_mono
            if not final and (first is None or now_mono - first < self.clock_wait_s):
                return []
            self.chosen = "wall"
        if self.chosen == "wall":
            out = [(e[3], e[4], e[5], self._publish(e[3], e[4], e[5])) for e in self._pending]
            self._pending.clear()
            return out
        return self._release_sim(now_mono, final)

    def _release_sim(self, now_mono: float, final: bool) -> list[tuple[str, bytes, int, int]]:
        pending = self._pending
        pending.sort()
        since = self._last_clock_mono if self._last_clock_mono is not None else pending[0][6]
        if final or now_mono - since >= self.hold_s:
            cut = len(pending)
        else:
            # everything sent at or before the newest /clock (ties: /clock sorts first)
            cut = bisect.bisect_right(pending, (self._newest_clock_src, 2))
        out = []
        now = self._now_clock
        for e in pending[:cut]:
            topic, data = e[3], e[4]
            if e[1] == 0:
                now = stamp_of(self.types[topic], data)  # type: ignore[assignment]
            out.append((topic, data, now, self._publish(topic, data, now)))
        self._now_clock = now
        del pending[:cut]
        return out

    def _publish(self, topic: str, data: bytes, log_ns: int) -> int:
        stamp = stamp_of(self.types[topic], data)
        return log_ns if stamp is None else stamp


def _subscribe(
    node: Any, topic: str, type_name: str, qos: QosProfile,
    on_raw: Callable[[str, bytes, int], None],
) -> Any:
    """Subscribe handing over raw CDR, with readers adapted to the publishers discovered (the
    DDS backend; rosbag2's rule); falls back to re-encoding decoded samples with ``qos``.

    The fallback (a transport without ``create_adaptive_subscription``) stores
    ``msgs.encode(decoded)``: byte-identical to the wire for classic CDR except for the
    trailing alignment padding some writers add (e.g. Cyclone pads a Bool to 8 bytes), and
    without the sender's source timestamp (the receive time is used instead).
    """
    if hasattr(node, "create_adaptive_subscription"):
        return node.create_adaptive_subscription(
            topic, type_name, lambda s: on_raw(topic, s.data, s.source_timestamp_ns), raw=True
        )
    from drillstring_common.ros.msgs import encode

    return node.create_subscription(
        topic, type_name, qos, lambda m: on_raw(topic, encode(m), time.time_ns())
    )


class Recorder:
    """The recorder node: subscriptions feeding a :class:`Sequencer` feeding a BagWriter.

    Parameters
    ----------
    node : Node
        Transport node to subscribe with.
    writer : BagWriter
        Open writer (the recorder registers the topics).
    specs : sequence of (str, TopicSpec)
        Resolved topic name and its spec.
    clock : {"sim", "wall", "auto"}
    clock_wait_s : float, s
    """

    def __init__(
        self, node: Any, writer: Any, specs: Sequence[tuple[str, TopicSpec]],
        clock: ClockMode = "auto", clock_wait_s: float = 2.0,
    ) -> None:
        self.node, self.writer = node, writer
        #: Whether the transport hands over the received bytes and source timestamps.
        self.raw = hasattr(node, "create_adaptive_subscription")
        self.stats = {name: TopicStats() for name, _ in specs}
        self.skipped: dict[str, str] = {}
        self.sequencer = Sequencer(
            {name: spec.type_name for name, spec in specs},
            mode=clock, clock_wait_s=clock_wait_s,
            latched=frozenset(n for n, sp in specs if sp.qos.durability == "transient_local"),
        )
        self._seq: dict[str, int] = {}
        add = self.sequencer.add
        stats = self.stats

        def on_raw(topic: str, data: bytes, source_ns: int) -> None:
            stats[topic].received += 1
            add(topic, data, source_ns, time.time_ns(), time.monotonic())

        # /clock last: each dispatch then takes a /clock after the samples sent before it
        ordered = sorted(specs, key=lambda s: s[0] == CLOCK_TOPIC.name)
        self.subscriptions = []
        self._topics: dict[str, tuple[TopicSpec, Any]] = {}
        for name, spec in ordered:
            try:
                sub = _subscribe(node, name, spec.type_name, lossless(spec.qos), on_raw)
            except UnknownNameError as exc:  # a type the transport has no class for
                self.skipped[name] = str(exc)
                del self.stats[name]
                continue
            self._topics[name] = (spec, sub)
            self.subscriptions.append(sub)

    def _register(self, topic: str) -> None:
        """The topic's channel, at its first message: with what its publishers offered (as
        rosbag2 records them), or the rig's table when the transport cannot tell."""
        spec, sub = self._topics.pop(topic)
        self.writer.add_topic(topic, spec.type_name, getattr(sub, "offers", None) or spec.qos)

    @property
    def received(self) -> int:
        """Messages received from DDS."""
        return sum(s.received for s in self.stats.values())

    @property
    def written(self) -> int:
        """Messages written to the bag."""
        return sum(s.written for s in self.stats.values())

    def service(self, final: bool = False) -> int:
        """Write what the sequencer releases, let the writer flush on time; returns writes.

        Raises
        ------
        BagError
            On a write error (e.g. disk full); the writer has abandoned the file then.
        """
        out = self.sequencer.release(time.monotonic(), final)
        write, stats, seq = self.writer.write, self.stats, self._seq
        for topic, data, log_ns, pub_ns in out:
            if topic in self._topics:
                self._register(topic)
            n = seq.get(topic, 0) + 1
            seq[topic] = n
            write(topic, data, log_ns, pub_ns, sequence=n & 0xFFFFFFFF)
            stats[topic].written += 1
        self.writer.maybe_flush()
        return len(out)

    def report(self) -> str:
        """Multi-line summary: totals, then one line per topic."""
        clock = self.sequencer.chosen or "undecided"
        lines = [f"received {self.received}, written {self.written}, clock {clock}"]
        for name, st in sorted(self.stats.items()):
            flag = "" if st.received == st.written else "  (NOT ALL WRITTEN)"
            lines.append(f"  {name}: received {st.received}, written {st.written}{flag}")
        for name, why in sorted(self.skipped.items()):
            lines.append(f"  {name}: not recorded ({why})")
        return "\n".join(lines)


def resolve_topics(namespace: str, topics: Sequence[str] | None) -> list[tuple[str, TopicSpec]]:
    """Resolved names and specs to record: all rig topics, or the named subset.

    Raises
    ------
    ParameterError
        If a name is not one of the rig's topics under ``namespace``.
    """
    from drillstring_common.ros import names

    ns = names.normalize_namespace(namespace)
    table = {spec.resolve(ns): spec for spec in ALL_TOPICS}
    if not topics:
        return list(table.items())
    chosen = {}
    for t in topics:
        full = names.resolve_topic_name(t, ns)
        if full not in table:
            raise ParameterError(
                f"topic {t!r} ({full}) is not a rig topic; known: {', '.join(sorted(table))}"
            )
        chosen[full] = table[full]
    return list(chosen.items())


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record (default all)")
    p.add_argument("-o", "--output", default="run.mcap", metavar="BAG.mcap",
                   help="output file (default run.mcap); overwritten")
    p.add_argument("--namespace", help=f"the rig's namespace (default {DEFAULT_NAMESPACE}; "
                   "or --ros-args -r __ns:=/NS)")
    p.add_argument("--clock", choices=("sim", "wall", "auto"), default="auto",
                   help="time base of log_time (default auto)")
    p.add_argument("--clock-wait", type=float, default=2.0, metavar="S",
                   help="auto: wait this long for /clock after the first message on a "
                   "topic that is not latched (s, default 2)")
    p.add_argument("--flush-interval", type=float, default=1.0, metavar="S",
                   help="flush a chunk at least this often, wall s (default 1)")
    p.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    add_backend_argument(p)
    p.add_argument("--duration", type=float, metavar="S",
                   help="stop by itself after this many wall seconds")
    return p


def _err(msg: str) -> None:
    print(f"{PROG}: {msg}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace, stopper: Stopper) -> int:
    """Record until ``stopper`` is set (SIGINT/SIGTERM) or ``--duration``; the exit status."""
    from drillstring_common.ros.transport import create_transport
    from drillstring_sim.bag.writer import BagWriter

    if args.clock_wait < 0 or args.flush_interval <= 0:
        raise StartupError("--clock-wait must be >= 0 s and --flush-interval > 0 s")
    from drillstring_common.ros.ros_args import RosArgs

    ra = getattr(args, "ros_args", None) or RosArgs()
    namespace = args.namespace or ra.namespace(DEFAULT_NAMESPACE, NODE_NAME)
    specs = startup(lambda: resolve_topics(namespace, args.topics))
    out = Path(args.output)
    transport = startup(lambda: create_transport(args.backend, args=ra))
    try:
        stopper.on_stop(transport.interrupt)
        node = startup(lambda: transport.create_node(NODE_NAME, namespace))
        # use_sim_time, and the parameter services every node has; use_sim_time true is
        # --clock sim (log times on /clock, as `ros2 bag record --use-sim-time`)
        values = startup(lambda: node.declare_parameters([]))
        node.get_logger()
        if values.get("use_sim_time"):
            if args.clock == "wall":
                raise StartupError("--clock wall contradicts use_sim_time:=true (log times "
                                   "would be wall time); drop one of them")
            args.clock = "sim"
        writer = startup(lambda: BagWriter(out, compression=args.compression,
                                           flush_interval_s=args.flush_interval, atomic=False))
    except BaseException:
        transport.close()
        raise
    status = EXIT_OK
    try:
        rec = Recorder(node, writer, specs, clock=args.clock, clock_wait_s=args.clock_wait)
        for name, why in rec.skipped.items():
            _err(f"warning: not recording {name}: {why}")
        if not rec.raw:
            _err(f"warning: the {transport.backend} transport hands over no raw samples: "
                 "storing re-encoded CDR, and sim log times follow the arrival order")
        print("ready", flush=True)
        _err(f"recording {len(rec.subscriptions)} topics to {out} ({transport.backend})")
        end = None if args.duration is None else time.monotonic() + args.duration
        try:
            while not stopper.stopped and (end is None or time.monotonic() < end):
                next_poll = time.monotonic() + POLL_S
                while transport.spin_once(0.0) and not stopper.stopped:  # everything waiting
                    pass
                rec.service()
                pause = next_poll - time.monotonic()
                if pause > 0 and not stopper.stopped:
                    time.sleep(pause)  # a signal ends it early enough: at most POLL_S
            while transport.spin_once(0.0):  # what arrived before the stop
                pass
            rec.service(final=True)
            writer.close()
        except BagError as exc:
            status = EXIT_FAILED
            _err(f"error: {exc}; recording stopped after {writer.message_count} messages, {out} "
                 "is readable up to its last flushed chunk (drillstring-bag repair "
                 "rewrites it whole)")
        _err(f"{'finished' if status == EXIT_OK else 'stopped'} {out}: {rec.report()}")
    finally:
        if not writer.closed:
            try:
                writer.close()
            except BagError as exc:
                _err(f"error: {exc}")
                status = EXIT_FAILED
        transport.close()
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``drillstring-record``: 0 ok, 1 stopped by a write error, 2 bad input."""
    argv = sys.argv[1:] if argv is None else list(argv)

    def body(stopper: Stopper) -> int:
        ra = node_ros_args(argv, NODE_NAME)
        args = build_parser().parse_args(ra.rest)
        args.ros_args = ra
        return run(args, stopper)

    return run_node(PROG, body)


if __name__ == "__main__":
    sys.exit(main())
