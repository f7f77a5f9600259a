"""Write a bag from whole blocks of samples: the file :class:`BagWriter` writes, without a call per message.

An offline run knows every sample up front. :class:`BagBlockWriter` takes them as rows, one row
per sample time holding one fixed-size CDR payload per topic (e.g. the arrays of
:class:`drillstring_common.ros.codec.JointStateLayout`), frames the MCAP message records of a
whole block with numpy and hands them to :class:`~drillstring_sim.bag._chunks.ChunkedMcap`,
which cuts chunks by the same size rule as ``mcap.writer.Writer``. Given the same topics and
messages in the same order, the file is byte for byte the one :class:`BagWriter` writes with
``flush_interval_s=None`` (header, schemas, channels and their QoS metadata, chunk boundaries,
message indexes, statistics, summary, CRCs).

Chunks are closed by size only: there is no wall-clock flush, so the file is a function of its
inputs alone (an offline bag is an atomic write; no reader sees it before it is complete).
Memory is one block of rows, the open chunk and at most ``2 * threads`` chunks waiting for
compression, whatever the length of the run. ``zstandard`` and ``lz4`` are mcap's own
dependencies, called as mcap calls them.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING

import numpy as np

from drillstring_common.errors import BagError, ParameterError
from drillstring_common.ros import cdr
from drillstring_common.ros.qos import QosProfile
from drillstring_sim.bag import rosbag2_metadata
from drillstring_sim.bag._chunks import ChunkedMcap, fill_message_head, message_dtype
from drillstring_sim.bag._target import BagTarget
from drillstring_sim.bag._topics import TopicTable, topic_entry
from drillstring_sim.bag.writer import (
    LIBRARY,
    Compression,
    _uint,
    check_chunking,
)

if TYPE_CHECKING:  # typing.Self is 3.11+; annotations are strings at runtime
    from typing_extensions import Self


class BagBlockWriter:
    """Write a rosbag2-compatible MCAP file from blocks of rows; use as a context manager.

    Parameters
    ----------
    target : str, os.PathLike or binary stream
        Output file path, or a writable binary stream, which the writer flushes but never
        closes; a stream behaves like ``atomic=False``.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    chunk_size : int, bytes
        A chunk is closed once its uncompressed records exceed this size.
    atomic : bool
        Path targets only: write to a temporary file and rename on success; an exception
        inside the ``with`` block removes it and leaves the target untouched. With
        ``atomic=False`` the file is finished (summary, footer) and the exception propagates.
    threads : int
        Threads compressing chunks while the next block is framed (0: compress inline).
        The file's bytes do not depend on it.

    Raises
    ------
    BagError
        If the file cannot be created, naming the path and the OS reason.
    ParameterError
        On an unknown compression or a non-positive ``chunk_size``.

    Examples
    --------
    >>> import io
    >>> import numpy as np
    >>> from drillstring_common.ros import codec
    >>> from drillstring_common.ros.qos import DEFAULT
    >>> buf = io.BytesIO()
    >>> t_ns = np.arange(3) * 10_000_000  # three samples at 100 Hz
    >>> with BagBlockWriter(buf) as bag:
    ...     _ = bag.add_topic("/drillstring/bit_velocity", "std_msgs/msg/Float64", DEFAULT)
    ...     bag.write_rows(t_ns, {"/drillstring/bit_velocity":
    ...                           codec.encode_float64_array([0.0, 0.5, 1.0])})
    3
    >>> bag.message_count
    3
    """

    def __init__(
        self,
        target: str | os.PathLike[str] | IO[bytes],
        *,
        compression: Compression = "zstd",
        chunk_size: int = 1024 * 1024,
        atomic: bool = True,
        threads: int = 1,
    ) -> None:
        check_chunking(compression, chunk_size)
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
            raise ParameterError(f"threads {threads!r}: must be an integer >= 0")
        self._target = BagTarget(target, atomic)
        self._count = 0
        self._closed = False
        try:
            self._mcap = ChunkedMcap(self._target.stream, chunk_size=chunk_size,
                                     compression=compression, threads=threads)
            self._mcap.start(profile="ros2", library=LIBRARY)
        except OSError as exc:
            self._discard()
            raise self._target.error("write", exc) from exc
        except BaseException:
            self._discard()  # e.g. a compression library missing: leave no temporary file
            raise
        self._topics = TopicTable(self._mcap)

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
        """Register a topic exactly as :meth:`BagWriter.add_topic` does; returns its channel id.

        Raises
        ------
        ParameterError, UnknownNameError, BagError
            As :meth:`BagWriter.add_topic`.
        """
        self._check_open()
        try:
            return self._topics.register(*topic_entry(topic, type_name, qos))
        except OSError as exc:
            if isinstance(exc, BagError):
                raise
            raise self._fail(exc) from exc

    def write_rows(
        self,
        log_time_ns: np.ndarray,
        payloads: Mapping[str, np.ndarray],
        *,
        present: Mapping[str, np.ndarray] | None = None,
        publish_time_ns: np.ndarray | None = None,
        sequence: int = 0,
    ) -> int:
        """Append ``len(log_time_ns)`` rows: for each row, one message per topic, in order.

        Row ``k`` writes, for each topic of ``payloads`` in the mapping's order whose
        ``present[topic][k]`` is true (every row if the topic is not in ``present``), the
        message ``payloads[topic][k]`` stamped ``log_time_ns[k]``: what the same calls of
        :meth:`BagWriter.write`, row after row, would write.

        Parameters
        ----------
        log_time_ns : (n,) integer array, ns
            Receive time (sim time) of each row's messages; ``ros2 bag play`` paces by it.
        payloads : mapping of topic to (n, L) uint8 array
            Serialized messages of a registered topic, classic CDR with its 4-byte header,
            ``L`` bytes each (the size may differ between topics).
        present : mapping of topic to (n,) bool array, optional
            Rows where a topic has a message (e.g. a latched setpoint written on change).
        publish_time_ns : (n,) integer array or None, ns
            Publish times; default ``log_time_ns``.
        sequence : int
            Publisher sequence number of every message, 0 if unknown.

        Returns
        -------
        int
            Messages written.

        Raises
        ------
        UnknownNameError
            If a topic was not registered.
        ParameterError
            If a shape does not match, a present payload is not classic CDR, or a time is not
            an integer in [0, 2**64).
        BagError
            If the writer is closed, or on an I/O error (the file is abandoned).
        """
        self._check_open()
        log = _times(log_time_ns, "log_time_ns")
        n = len(log)
        pub = log if publish_time_ns is None else _times(publish_time_ns, "publish_time_ns", n)
        seq = _uint(sequence, "sequence", 2**32)
        present = dict(present or {})
        unknown = set(present) - set(payloads)
        if unknown:
            raise ParameterError(
                f"present has topics without payloads: {', '.join(sorted(unknown))}"
            )
        columns = []
        for topic, data in payloads.items():
            cid = self._topics.channel_id(topic)
            mask = _mask(present.get(topic), n, topic)
            data = _payload(data, n, mask, topic)
            if mask is None or mask.any():  # a topic absent from the whole block costs nothing
                columns.append((cid, data, mask))
        if not columns or n == 0:
            return 0
        rows = np.empty(n, dtype=[(f"m{i}", message_dtype(c[1].shape[1]))
                                  for i, c in enumerate(columns)])
        for i, (cid, data, _) in enumerate(columns):
            rec = rows[f"m{i}"]
            fill_message_head(rec, cid, seq, log, pub)
            rec["data"] = data
        sizes = np.array([rows.dtype[i].itemsize for i in range(len(columns))], dtype=np.int64)
        ids = np.array([c[0] for c in columns], dtype=np.uint16)
        flat = rows.view(np.uint8)
        if all(c[2] is None for c in columns):
            channel = np.tile(ids, n)
            times = np.repeat(log, len(columns))
            ends = np.cumsum(np.tile(sizes, n))
        else:
            keep = np.stack([np.ones(n, bool) if c[2] is None else c[2] for c in columns], 1)
            flat = flat.reshape(n, -1)[np.repeat(keep, sizes, axis=1)]
            channel = np.broadcast_to(ids, keep.shape)[keep]
            times = np.broadcast_to(log[:, None], keep.shape)[keep]
            ends = np.cumsum(np.broadcast_to(sizes, keep.shape)[keep])
        try:
            self._mcap.add_records(flat, ends, channel, times)
        except OSError as exc:
            raise self._fail(exc) from exc
        self._count += len(ends)
        return len(ends)

    def close(self) -> None:
        """Write the last chunk, summary and footer; for an atomic path, fsync and rename.

        Idempotent. Raises :class:`BagError` on an I/O error, after removing the temporary
        file of an atomic write.
        """
        if self._closed:
            return
        try:
            m = self._mcap
            topic = self._topics.topic_of()
            m.add_metadata(rosbag2_metadata.NAME, rosbag2_metadata.record(
                self._target.file_name, self._topics.described(),
                {topic[c]: n for c, n in m._counts.items()},
                m._t_min if m._n_messages else None, m._t_max if m._n_messages else None))
            m.finish()
            self._target.commit()
        except OSError as exc:
            raise self._fail(exc) from exc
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
            # Non-atomic: keep what was written readable; the original exception wins.
            try:
                self.close()
            except Exception:  # noqa: BLE001 - already propagating the first error
                self._discard()

    def __repr__(self) -> str:
        t = self._target
        where = t.path if t.path is not None else type(t.stream).__name__
        state = "closed" if self._closed else "open"
        return (f"<BagBlockWriter {where} {state}, {len(self._topics)} topics, "
                f"{self._count} msgs>")

    # -- private ------------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f"bag {self._target.name} is closed")

    def _fail(self, exc: OSError) -> BagError:
        err = self._target.error("write", exc)
        self._discard()
        return err

    def _discard(self) -> None:
        self._closed = True
        mcap = getattr(self, "_mcap", None)
        if mcap is not None:
            mcap.abandon()
        self._target.discard()


def _times(values: object, name: str, n: int | None = None) -> np.ndarray:
    a = np.asarray(values)
    if a.ndim != 1 or not (np.issubdtype(a.dtype, np.integer) or a.size == 0):
        raise ParameterError(
            f"{name} of shape {a.shape} and dtype {a.dtype}: must be a 1-D integer array (ns)"
        )
    if n is not None and len(a) != n:
        raise ParameterError(f"{name} has {len(a)} times for {n} rows")
    if a.size and np.issubdtype(a.dtype, np.signedinteger) and a.min() < 0:
        raise ParameterError(f"{name} {int(a.min())}: must be in [0, {2**64}) ns")
    return a.astype(np.uint64, copy=False)


def _mask(values: object, n: int, topic: str) -> np.ndarray | None:
    if values is None:
        return None
    m = np.asarray(values)
    if m.dtype != np.bool_ or m.shape != (n,):
        raise ParameterError(
            f"present[{topic!r}] of shape {m.shape} and dtype {m.dtype}: must be ({n},) bool"
        )
    return None if m.all() else m


def _payload(values: object, n: int, mask: np.ndarray | None, topic: str) -> np.ndarray:
    a = np.asarray(values)
    if a.dtype != np.uint8 or a.ndim != 2 or a.shape[0] != n or a.shape[1] < 4:
        raise ParameterError(
            f"payloads for {topic} of shape {a.shape} and dtype {a.dtype}: must be ({n}, L) "
            "uint8, one serialized message of L >= 4 bytes per row"
        )
    cdr.check_rows(a, f"data for {topic}", mask)
    return a
