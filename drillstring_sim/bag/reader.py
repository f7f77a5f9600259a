"""Read rosbag2 MCAP files, recovering truncated ones, and repair them.

A complete file (footer, summary, statistics) is read through ``mcap``'s ``SeekingReader`` with
chunk CRC validation, plus a check of the summary CRC. A file without a usable summary (a
recording killed mid-write) is scanned record by record up to its last complete record
(:mod:`drillstring_sim.bag._scan`); every complete, CRC-valid chunk is used, the rest is dropped
and reported with a :class:`~drillstring_common.errors.BagRecoveryWarning`. :func:`repair` rewrites such a file whole.

Message payloads stay CDR bytes here; decoding lives in :mod:`drillstring_sim.bag._decode`.
"""

from __future__ import annotations

import io
import os
import struct
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, NamedTuple

from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import CRCValidationError

from drillstring_common.errors import BagError, BagRecoveryWarning
from drillstring_sim.bag._scan import (
    Layout,
    ScanCounts,
    check_profile,
    iter_records,
    open_file,
    read_header,
    read_layout,
    read_summary,
)
from drillstring_sim.bag.qos_yaml import OfferedQos, parse_offered_qos
from drillstring_sim.bag.writer import BagWriter, Compression


class BagMessage(NamedTuple):
    """One recorded message, payload still serialized.

    Attributes
    ----------
    topic : str
    type_name : str
        ``pkg/msg/Type`` (the schema name).
    data : bytes
        CDR bytes including the 4-byte encapsulation header.
    log_time_ns : int, ns
        Receive time.
    publish_time_ns : int, ns
        Publish time.
    """

    topic: str
    type_name: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag.

    Attributes
    ----------
    name : str
    type_name : str
    message_count : int
    serialization_format : str
        Channel message encoding (``cdr``).
    qos : tuple of OfferedQos
        Parsed ``offered_qos_profiles``; empty if absent or unparseable.
    qos_error : str or None
        Why ``offered_qos_profiles`` could not be parsed, if it could not.
    type_hash : str or None
        ``topic_type_hash`` channel metadata (``RIHS01_...``).
    """

    name: str
    type_name: str
    message_count: int
    serialization_format: str
    qos: tuple[OfferedQos, ...]
    qos_error: str | None
    type_hash: str | None


@dataclass(frozen=True)
class BagInfo:
    """What :func:`open_bag` learns about a file without decoding messages.

    Attributes
    ----------
    path : Path
    size_bytes : int, bytes
    profile, library : str
        MCAP header fields.
    topics : tuple of TopicInfo
        Sorted by name.
    message_count : int
    start_ns, end_ns : int or None, ns
        First and last log time (``None`` for a bag without messages).
    chunk_count : int
    compression : tuple of str
        Chunk compressions in use (``""`` means uncompressed).
    recovered : bool
        True if the summary was missing or damaged and the data was scanned instead.
    dropped_bytes : int, bytes
        Trailing bytes that did not form a complete record (a chunk cut off mid-write).
    bad_chunks : int
        Complete chunks dropped for a CRC or decoding error.
    orphan_messages : int
        Messages dropped because their channel record was lost.
    """

    path: Path
    size_bytes: int
    profile: str
    library: str
    topics: tuple[TopicInfo, ...]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    chunk_count: int
    compression: tuple[str, ...]
    recovered: bool
    dropped_bytes: int = 0
    bad_chunks: int = 0
    orphan_messages: int = 0

    @property
    def duration_ns(self) -> int:
        """``end_ns - start_ns``, ns (0 without messages)."""
        return 0 if self.start_ns is None or self.end_ns is None else self.end_ns - self.start_ns

    @property
    def types(self) -> dict[str, str]:
        """Topic -> ``pkg/msg/Type``."""
        return {t.name: t.type_name for t in self.topics}

    @property
    def counts(self) -> dict[str, int]:
        """Topic -> message count."""
        return {t.name: t.message_count for t in self.topics}

    @property
    def qos(self) -> dict[str, tuple[OfferedQos, ...]]:
        """Topic -> offered QoS profiles."""
        return {t.name: t.qos for t in self.topics}

    def topic(self, name: str) -> TopicInfo:
        """The :class:`TopicInfo` of ``name``; :class:`KeyError` naming the known topics."""
        for t in self.topics:
            if t.name == name:
                return t
        known = ", ".join(t.name for t in self.topics) or "none"
        raise KeyError(f"topic {name!r} is not in {self.path} (topics: {known})")


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair` did.

    Attributes
    ----------
    src, dst : Path
    messages : int
        Messages written to ``dst``.
    data_complete : bool
        Whether ``src``'s data section was whole (only its summary was missing or damaged).
    dropped_bytes, bad_chunks, orphan_messages : int
        As in :class:`BagInfo`.
    """

    src: Path
    dst: Path
    messages: int
    data_complete: bool
    dropped_bytes: int
    bad_chunks: int
    orphan_messages: int


def open_bag(path: str | os.PathLike[str]) -> BagInfo:
    """Summarise a bag: topics, types, counts, QoS, start, end, duration.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.mcap`` file with profile ``ros2``.

    Returns
    -------
    BagInfo

    Raises
    ------
    BagError
        If the file is missing or unreadable, not MCAP, or not profile ``ros2``.

    Warns
    -----
    BagRecoveryWarning
        If the summary is missing or damaged and the file was scanned instead.
    """
    f, p = open_file(path)
    with f:
        header, _ = read_header(f, p)
        check_profile(header.profile, p)
        size = f.seek(0, io.SEEK_END)
        summary = read_summary(f)
        if summary is not None:
            stats = summary.statistics
            assert stats is not None  # _summary guarantees it
            counts = {cid: n for cid, n in stats.channel_message_counts.items()}
            empty = stats.message_count == 0
            return BagInfo(
                path=p,
                size_bytes=size,
                profile=header.profile,
                library=header.library,
                topics=_topics(summary.channels.values(), summary.schemas, counts),
                message_count=stats.message_count,
                start_ns=None if empty else stats.message_start_time,
                end_ns=None if empty else stats.message_end_time,
                chunk_count=stats.chunk_count,
                compression=tuple(sorted({c.compression for c in summary.chunk_indexes})),
                recovered=False,
            )
        layout = read_layout(f, p)
        scan = ScanCounts()
        channels: dict[int, Channel] = {}
        schemas: dict[int, Schema] = {}
        per_channel: dict[int, int] = {}
        start: int | None = None
        end: int | None = None
        total = 0
        for schema, channel, message in iter_records(f, layout, scan):
            channels[channel.id] = channel
            if schema is not None:
                schemas[schema.id] = schema
            per_channel[channel.id] = per_channel.get(channel.id, 0) + 1
            total += 1
            t = message.log_time
            start = t if start is None else min(start, t)
            end = t if end is None else max(end, t)
        _warn_recovered(p, layout, scan, total)
        chunks = [fr for fr in layout.frames if fr.opcode == Opcode.CHUNK]
        return BagInfo(
            path=p,
            size_bytes=size,
            profile=header.profile,
            library=header.library,
            topics=_topics(channels.values(), schemas, per_channel),
            message_count=total,
            start_ns=start,
            end_ns=end,
            chunk_count=len(chunks) - scan.bad_chunks,
            compression=(),
            recovered=True,
            dropped_bytes=layout.dropped_bytes,
            bad_chunks=scan.bad_chunks,
            orphan_messages=scan.orphan_messages,
        )


def read_bag(
    path: str | os.PathLike[str], topics: str | Iterable[str] | None = None
) -> Iterator[BagMessage]:
    """Iterate over a bag's messages, payloads as CDR bytes.

    The file is opened and checked when this function is called (so a bad path fails here,
    not at the first ``next``), and closed when the iterator is exhausted or closed.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.mcap`` file with profile ``ros2``.
    topics : str, iterable of str, or None
        Only these topics (all if ``None``); names not in the bag simply match nothing.

    Returns
    -------
    iterator of BagMessage
        In log-time order for a complete file; in file order for a recovered one (the same
        order for files this project writes, whose log times never decrease).

    Raises
    ------
    BagError
        If the file is missing, not MCAP, not profile ``ros2``, or (while iterating) a chunk
        of a complete file fails its CRC.

    Warns
    -----
    BagRecoveryWarning
        If the file had to be recovered by scanning.
    """
    want = None if topics is None else ({topics} if isinstance(topics, str) else set(topics))
    f, p = open_file(path)
    try:
        header, _ = read_header(f, p)
        check_profile(header.profile, p)
        if read_summary(f) is not None:
            return _iter_complete(f, p, want)
        layout = read_layout(f, p)
    except BaseException:
        f.close()
        raise
    return _iter_recovered(f, p, layout, want)


def repair(
    src: str | os.PathLike[str],
    dst: str | os.PathLike[str],
    *,
    compression: Compression = "zstd",
) -> RepairReport:
    """Rewrite a (possibly truncated) bag whole: every recoverable message, new summary.

    Schemas and channel metadata (QoS, type hash) are copied verbatim; ``dst`` is written
    atomically through :class:`~drillstring_sim.bag.writer.BagWriter`.

    Parameters
    ----------
    src : str or os.PathLike
        The damaged (or intact) bag.
    dst : str or os.PathLike
        Output path; must differ from ``src``.
    compression : {"zstd", "lz4", "none"}

    Returns
    -------
    RepairReport

    Raises
    ------
    BagError
        If ``src`` cannot be read as a ros2 MCAP, ``dst`` equals ``src``, or ``dst`` cannot be
        written (in which case no file is left at ``dst``).
    """
    src_p, dst_p = Path(src), Path(dst)
    if dst_p.exists() and src_p.exists() and os.path.samefile(src_p, dst_p):
        raise BagError(f"repair {src_p}: output must be a different file from the input")
    f, p = open_file(src_p)
    with f:
        header, _ = read_header(f, p)
        check_profile(header.profile, p)
        layout = read_layout(f, p)
        scan = ScanCounts()
        with BagWriter(dst_p, compression=compression, flush_interval_s=None) as out:
            registered: set[int] = set()
            for schema, channel, message in iter_records(f, layout, scan):
                if channel.id not in registered:
                    if schema is None:
                        raise BagError(
                            f"{p}: channel {channel.topic} has no schema; rosbag2 needs one"
                        )
                    out._register(  # package-internal: copy the schema and metadata verbatim
                        channel.topic,
                        schema.name,
                        schema.encoding,
                        schema.data,
                        channel.metadata,
                        channel.message_encoding,
                    )
                    registered.add(channel.id)
                out.write(
                    channel.topic,
                    message.data,
                    message.log_time,
                    message.publish_time,
                    sequence=message.sequence,
                )
            written = out.message_count
    return RepairReport(
        src=src_p,
        dst=dst_p,
        messages=written,
        data_complete=layout.data_complete,
        dropped_bytes=layout.dropped_bytes,
        bad_chunks=scan.bad_chunks,
        orphan_messages=scan.orphan_messages,
    )


# -- helpers -----------------------------------------------------------------------------------


def _topics(
    channels: Iterable[Channel], schemas: dict[int, Schema], counts: dict[int, int]
) -> tuple[TopicInfo, ...]:
    by_name: dict[str, TopicInfo] = {}
    for ch in channels:
        schema = schemas.get(ch.schema_id)
        count = counts.get(ch.id, 0)
        if ch.topic in by_name:
            # Several channels on one topic (another writer's file): one entry, summed count.
            t = by_name[ch.topic]
            by_name[ch.topic] = TopicInfo(
                t.name, t.type_name, t.message_count + count, t.serialization_format,
                t.qos, t.qos_error, t.type_hash,
            )
            continue
        qos: tuple[OfferedQos, ...] = ()
        qos_error = None
        if "offered_qos_profiles" in ch.metadata:
            try:
                qos = tuple(parse_offered_qos(ch.metadata["offered_qos_profiles"]))
            except BagError as exc:
                qos_error = str(exc)
        by_name[ch.topic] = TopicInfo(
            name=ch.topic,
            type_name=schema.name if schema is not None else "",
            message_count=count,
            serialization_format=ch.message_encoding,
            qos=qos,
            qos_error=qos_error,
            type_hash=ch.metadata.get("topic_type_hash"),
        )
    return tuple(by_name[k] for k in sorted(by_name))


def _message(schema: Schema | None, channel: Channel, message: Message) -> BagMessage:
    return BagMessage(
        channel.topic,
        schema.name if schema is not None else "",
        message.data,
        message.log_time,
        message.publish_time,
    )


def _iter_complete(f: IO[bytes], p: Path, want: set[str] | None) -> Iterator[BagMessage]:
    with f:
        try:
            f.seek(0)
            reader = SeekingReader(f, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(topics=want):
                yield _message(schema, channel, message)
        except (CRCValidationError, McapError, struct.error) as exc:
            raise BagError(f"{p}: damaged MCAP data ({exc}); try drillstring-bag repair") from exc


def _iter_recovered(
    f: IO[bytes], p: Path, layout: Layout, want: set[str] | None
) -> Iterator[BagMessage]:
    with f:
        scan = ScanCounts()
        total = 0
        for schema, channel, message in iter_records(f, layout, scan):
            total += 1
            if want is None or channel.topic in want:
                yield _message(schema, channel, message)
        _warn_recovered(p, layout, scan, total)


def _warn_recovered(p: Path, layout: Layout, scan: ScanCounts, total: int) -> None:
    if layout.data_complete and not scan.bad_chunks and not scan.orphan_messages:
        what = "summary missing or damaged; data section complete"
    else:
        parts = []
        if layout.dropped_bytes:
            parts.append(f"{layout.dropped_bytes} trailing bytes of an unfinished record")
        if scan.bad_chunks:
            parts.append(f"{scan.bad_chunks} damaged chunk(s)")
        if scan.orphan_messages:
            parts.append(f"{scan.orphan_messages} message(s) without a channel")
        what = "truncated recording; dropped " + (", ".join(parts) or "nothing")
    warnings.warn(
        f"{p}: {what}; recovered {total} message(s) (drillstring-bag repair rewrites it whole)",
        BagRecoveryWarning,
        stacklevel=3,
    )
