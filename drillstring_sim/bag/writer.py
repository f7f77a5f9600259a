"""Write rosbag2-compatible MCAP files (profile ``ros2``) from CDR bytes and caller-supplied times.

The writer never reads a clock for message times: ``log_time_ns`` and ``publish_time_ns`` are
arguments (sim time on the rig). The only clock it reads is a monotonic wall clock that paces
how often a chunk is forced out to the operating system (``flush_interval_s``), so that a live
recording killed with SIGKILL is readable up to the last flushed chunk
(:func:`drillstring_sim.bag.reader.open_bag` recovers such files).

Two ways to write a file:

``atomic=True`` (default)
    Data goes to a hidden temporary file in the target's directory, which is fsync'ed and
    renamed over the target on a successful :meth:`BagWriter.close`. An exception inside the
    ``with`` block removes the temporary file and leaves the target untouched. Use it for
    offline runs, exports and repairs: there is never a half-written file under the final name.
``atomic=False``
    Data goes to the target path directly, so a live recording is visible (and recoverable)
    while it runs. An exception inside the ``with`` block still finishes the file (summary,
    footer), then propagates: what was recorded stays readable by every MCAP reader.

The file layout follows ``shared/design/ros2_interop.md``: schema ``pkg/msg/Type`` with encoding
``ros2msg`` and the full msgdef text, channels with message encoding ``cdr`` and metadata
``offered_qos_profiles`` and ``topic_type_hash``, chunked (zstd by default) with message
indexes, chunk indexes, statistics and summary offsets, chunk and data-section CRCs, and at
close the ``rosbag2`` metadata record a Jazzy ``ros2 bag record`` writes (complete:
:mod:`drillstring_sim.bag.rosbag2_metadata`), so ``ros2 bag info`` shows the distro.
"""

from __future__ import annotations

import operator
import os
import time
from collections.abc import Callable, Iterable, Mapping
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Literal

from mcap.writer import CompressionType, IndexType, Writer

from drillstring_common.errors import BagError, ParameterError
from drillstring_common.ros import cdr
from drillstring_common.ros.qos import QosProfile
from drillstring_sim.bag import rosbag2_metadata
from drillstring_sim.bag._target import BagTarget
from drillstring_sim.bag._topics import TopicTable, topic_entry

if TYPE_CHECKING:  # typing.Self is 3.11+; annotations are strings at runtime
    from typing_extensions import Self

Compression = Literal["zstd", "lz4", "none"]

_COMPRESSION = {
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
    "none": CompressionType.NONE,
}
_U64 = 2**64


def _library() -> str:
    def ver(dist: str) -> str:
        try:
            return version(dist)
        except PackageNotFoundError:
            return "unknown"

    return f"drillstring-rig/{ver('drillstring-rig')} mcap-python/{ver('mcap')}"


#: MCAP header ``library`` field.
LIBRARY = _library()


class BagWriter:
    """Write a rosbag2-compatible MCAP file; use as a context manager.

    Parameters
    ----------
    target : str, os.PathLike or binary stream
        Output file path, or a writable binary stream (e.g. ``io.BytesIO``), which the
        writer flushes but never closes; a stream behaves like ``atomic=False``.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int, bytes
        A chunk is closed once its uncompressed records exceed this size.
    flush_interval_s : float or None, s of wall time
        Close the current chunk and flush it to the OS when this much monotonic wall time has
        passed since the last flush (checked in :meth:`write` and :meth:`maybe_flush`).
        ``0`` flushes after every message; ``None`` flushes only by ``chunk_size``. No fsync.
    atomic : bool
        Path targets only: write to a temporary file and rename on success (see module doc).
    clock : callable returning float, s
        Monotonic wall clock used for flush pacing only; injectable for tests.

    Notes
    -----
    Not thread-safe: call every method from one thread (the recorder's executor).

    Raises
    ------
    BagError
        If the file cannot be created (missing directory, permission, read-only file system),
        naming the path and the OS reason.
    ParameterError
        On an unknown compression, a non-positive ``chunk_size`` or a negative interval.

    Examples
    --------
    >>> import io, struct
    >>> from drillstring_common.ros.qos import LATCHED
    >>> buf = io.BytesIO()
    >>> with BagWriter(buf) as bag:
    ...     _ = bag.add_topic("/drillstring/wob", "std_msgs/msg/Float64", LATCHED)
    ...     cdr = b"\\x00\\x01\\x00\\x00" + struct.pack("<d", 5.0e4)  # Float64 50 kN
    ...     bag.write("/drillstring/wob", cdr, log_time_ns=2_000_000_000)
    >>> bag.message_count
    1
    """

    def __init__(
        self,
        target: str | os.PathLike[str] | IO[bytes],
        *,
        compression: Compression = "zstd",
        chunk_size: int = 1024 * 1024,
        flush_interval_s: float | None = 1.0,
        atomic: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        check_chunking(compression, chunk_size)
        if flush_interval_s is not None and not flush_interval_s >= 0:
            raise ParameterError(
                f"flush_interval_s {flush_interval_s!r}: must be >= 0 s or None"
            )
        self._flush_interval = flush_interval_s
        self._clock = clock
        self._target = BagTarget(target, atomic)
        self._stream = self._target.stream
        self._count = 0
        self._counts: dict[int, int] = {}  # per channel, for the rosbag2 record
        self._t_min: int | None = None
        self._t_max: int | None = None
        self._pending = 0
        self._closed = False
        self._last_flush = clock()
        try:
            self._mcap = Writer(
                self._stream,
                chunk_size=chunk_size,
                compression=_COMPRESSION[compression],
                index_types=IndexType.ALL,
                repeat_channels=True,
                repeat_schemas=True,
                use_chunking=True,
                use_statistics=True,
                use_summary_offsets=True,
                enable_crcs=True,
                enable_data_crcs=True,
            )
            self._mcap.start(profile="ros2", library=LIBRARY)
            self._topics = TopicTable(self._mcap)
            self._stream.flush()  # the header is on disk before the first message
        except OSError as exc:
            self._discard()
            raise self._target.error("write", exc) from exc
        except BaseException:
            self._discard()  # e.g. a compression library missing: leave no temporary file
            raise

    # -- public API -------------------------------------------------------------------------

    @property
    def path(self) -> Path | None:
        """The final path (``None`` for a stream target)."""
        return self._target.path

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._count

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run (or the write was abandoned)."""
        return self._closed

    def add_topic(
        self, topic: str, type_name: str, qos: QosProfile | Iterable[QosProfile]
    ) -> int:
        """Register a topic: its schema (once per type) and a channel with rosbag2 metadata.

        Parameters
        ----------
        topic : str
            Fully qualified ROS name, e.g. ``/drillstring/joint_states``.
        type_name : str
            ``pkg/msg/Type`` of a known Jazzy message type.
        qos : QosProfile or iterable of QosProfile
            The profile(s) the topic's publisher(s) offer.

        Returns
        -------
        int
            MCAP channel id. Registering the same topic again with the same type and QoS
            returns the same id.

        Raises
        ------
        ParameterError
            If ``topic`` is not a fully qualified ROS name or ``qos`` holds a non-profile.
        UnknownNameError
            If ``type_name`` is not a known message type.
        BagError
            If the topic is already registered with another type or QoS, or on an I/O error.
        """
        return self._register(*topic_entry(topic, type_name, qos))

    def write(
        self,
        topic: str,
        data: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        *,
        sequence: int = 0,
    ) -> None:
        """Append one message.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        data : bytes-like
            Serialized message: classic CDR including its 4-byte encapsulation header.
        log_time_ns : int, ns
            Receive time (sim time); ``ros2 bag play`` paces by it.
        publish_time_ns : int or None, ns
            Publish time; defaults to ``log_time_ns``.
        sequence : int
            Publisher sequence number, 0 if unknown.

        Raises
        ------
        UnknownNameError
            If the topic was not registered.
        ParameterError
            If the data is not classic CDR or a time is not an integer in [0, 2**64).
        BagError
            If the writer is closed, or on an I/O error (e.g. disk full).
        """
        self._check_open()
        channel_id = self._topics.channel_id(topic)
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise ParameterError(f"data for {topic}: must be bytes, got {type(data).__name__}")
        cdr.byte_order(data, f"data for {topic}")
        log_time = _time(log_time_ns, "log_time_ns")
        publish_time = log_time if publish_time_ns is None else _time(
            publish_time_ns, "publish_time_ns"
        )
        seq = _uint(sequence, "sequence", 2**32)
        try:
            self._mcap.add_message(channel_id, log_time, bytes(data), publish_time, seq)
        except OSError as exc:
            raise self._fail("write", exc) from exc
        self._count += 1
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        if self._t_min is None or log_time < self._t_min:
            self._t_min = log_time
        if self._t_max is None or log_time > self._t_max:
            self._t_max = log_time
        self._pending += 1
        self.maybe_flush()  # raises its own BagError on an I/O error

    def maybe_flush(self) -> bool:
        """Flush if ``flush_interval_s`` of wall time has passed since the last flush.

        A live recorder calls this from its timer, so that a quiet topic's last messages do
        not wait in memory for the next write.

        Returns
        -------
        bool
            Whether a flush happened.
        """
        if self._flush_interval is None or self._pending == 0 or self._closed:
            return False
        if self._clock() - self._last_flush < self._flush_interval:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written so far to the OS.

        No fsync: this survives the process being killed, not the machine losing power.
        """
        self._check_open()
        try:
            self._mcap.flush()  # public API: finalises the open chunk, flushes the stream
        except OSError as exc:
            raise self._fail("write", exc) from exc
        self._pending = 0
        self._last_flush = self._clock()

    def close(self) -> None:
        """Write the summary and footer; for an atomic path, fsync and rename into place.

        Idempotent. Raises :class:`BagError` on an I/O error, after removing the temporary
        file of an atomic write.
        """
        if self._closed:
            return
        try:
            topic = self._topics.topic_of()
            self._mcap.add_metadata(rosbag2_metadata.NAME, rosbag2_metadata.record(
                self._target.file_name, self._topics.described(),
                {topic[c]: n for c, n in self._counts.items()}, self._t_min, self._t_max))
            self._mcap.finish()
            self._target.commit()  # the one fsync; the periodic flushes stay fsync-free
        except OSError as exc:
            raise self._fail("write", exc) from exc
        self._closed = True

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        elif self._target.tmp is not None:
            self._discard()
        elif not self._closed:
            # Non-atomic: keep what was recorded readable; the original exception wins.
            try:
                self.close()
            except Exception:  # noqa: BLE001 - already propagating the first error
                self._discard()

    def __repr__(self) -> str:
        t = self._target
        where = t.path if t.path is not None else type(t.stream).__name__
        state = "closed" if self._closed else "open"
        return f"<BagWriter {where} {state}, {len(self._topics)} topics, {self._count} msgs>"

    # -- package-internal ----------------------------------------------------------------

    def _register(
        self,
        topic: str,
        schema: str,
        schema_encoding: str,
        schema_data: bytes,
        metadata: Mapping[str, str],
        message_encoding: str = "cdr",
    ) -> int:
        """Register a schema (deduplicated) and a channel; used by :meth:`add_topic` and repair."""
        self._check_open()
        try:
            return self._topics.register(
                topic, schema, schema_encoding, schema_data, metadata, message_encoding
            )
        except OSError as exc:
            if isinstance(exc, BagError):
                raise  # a registration conflict, not an I/O error: the file stays usable
            raise self._fail("write", exc) from exc

    # -- private ------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self._target.name} is closed")

    def _fail(self, action: str, exc: OSError) -> BagError:
        """An I/O error mid-write: abandon the file (atomic: remove the temp file)."""
        err = self._target.error(action, exc)
        self._discard()
        return err

    def _discard(self) -> None:
        self._closed = True
        self._target.discard()


def check_chunking(compression: object, chunk_size: object) -> None:
    """Check the chunk options every bag writer takes.

    Raises
    ------
    ParameterError
        On an unknown compression or a non-positive ``chunk_size``.
    """
    if compression not in _COMPRESSION:
        raise ParameterError(
            f"compression {compression!r}: must be one of {', '.join(_COMPRESSION)}"
        )
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ParameterError(f"chunk_size {chunk_size!r}: must be an integer >= 1 (bytes)")


def _time(value: object, name: str) -> int:
    return _uint(value, name, _U64, unit=" ns")


def _uint(value: object, name: str, limit: int, unit: str = "") -> int:
    if isinstance(value, bool):
        raise ParameterError(f"{name} {value!r}: must be an integer{unit}")
    try:
        v = operator.index(value)  # accepts numpy integers, rejects floats
    except TypeError:
        raise ParameterError(f"{name} {value!r}: must be an integer{unit}") from None
    if not 0 <= v < limit:
        raise ParameterError(f"{name} {v}: must be in [0, {limit}){unit}")
    return v
