"""Low-level MCAP file access: opening, the summary of complete files, and sequential,
truncation-tolerant scanning of files without one.

A recorder killed with SIGKILL leaves an MCAP file without summary and footer, usually ending in
the middle of a record. ``mcap``'s readers either need the footer (``SeekingReader``) or raise
on the short read (``StreamReader``), so this module frames the records itself: it reads each
record's opcode and length, stops at the first record that does not fit in the file, and parses
complete records with ``mcap.records`` (chunks decompressed and CRC-checked by
``mcap.stream_reader.breakup_chunk``). A chunk whose CRC fails is skipped and counted, never
half-used.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Header, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.summary import Summary

from drillstring_common.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, crc


@dataclass(frozen=True)
class Frame:
    """One complete record: opcode and the byte range of its body."""

    opcode: int
    offset: int
    length: int


@dataclass
class Layout:
    """Record framing of a file, up to the end of its data section or its last whole record.

    Attributes
    ----------
    header : mcap.records.Header
    frames : list of Frame
        Complete records after the header, in file order, up to (excluding) DataEnd.
    data_complete : bool
        Whether the DataEnd record was reached (the data section is whole).
    data_end : int, bytes
        Offset just past the last complete data-section record.
    dropped_bytes : int, bytes
        Bytes after ``data_end`` that do not form a complete record (0 if data_complete).
    """

    header: Header
    frames: list[Frame]
    data_complete: bool
    data_end: int
    dropped_bytes: int


@dataclass
class ScanCounts:
    """What a scan could not use."""

    bad_chunks: int = 0
    orphan_messages: int = 0
    errors: list[str] = field(default_factory=list)


def read_header(f: IO[bytes], path: object) -> tuple[Header, int]:
    """Check the magic and parse the Header record; return it and the offset after it.

    Raises
    ------
    BagError
        If the file is not MCAP, or ends inside the header.
    """
    f.seek(0)
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        raise BagError(f"{path} is not an MCAP file (no MCAP magic at its start)")
    head = f.read(_RECORD_HEAD.size)
    if len(head) < _RECORD_HEAD.size:
        raise BagError(f"{path} ends inside the MCAP header: nothing to read or recover")
    opcode, length = _RECORD_HEAD.unpack(head)
    if opcode != Opcode.HEADER:
        raise BagError(f"{path}: first MCAP record has opcode {opcode:#04x}, expected a Header")
    body = f.read(length)
    if len(body) < length:
        raise BagError(f"{path} ends inside the MCAP header: nothing to read or recover")
    try:
        header = Header.read(ReadDataStream(io.BytesIO(body)))
    except (McapError, struct.error, UnicodeDecodeError) as exc:
        raise BagError(f"{path}: malformed MCAP header ({exc})") from None
    return header, len(MAGIC) + _RECORD_HEAD.size + length


def read_layout(f: IO[bytes], path: object) -> Layout:
    """Frame every complete record from the header to DataEnd or the truncation point."""
    header, pos = read_header(f, path)
    size = f.seek(0, io.SEEK_END)
    frames: list[Frame] = []
    while True:
        f.seek(pos)
        head = f.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            return Layout(header, frames, False, pos, size - pos)
        opcode, length = _RECORD_HEAD.unpack(head)
        body_start = pos + _RECORD_HEAD.size
        if length > size - body_start:
            return Layout(header, frames, False, pos, size - pos)
        if opcode in (Opcode.DATA_END, Opcode.FOOTER):
            return Layout(header, frames, True, pos, 0)
        frames.append(Frame(opcode, body_start, length))
        pos = body_start + length


def iter_records(
    f: IO[bytes], layout: Layout, counts: ScanCounts
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """Yield ``(schema, channel, message)`` in file order from the framed records."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}

    def handle(record: object) -> Iterator[tuple[Schema | None, Channel, Message]]:
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                counts.orphan_messages += 1
                return
            yield schemas.get(channel.schema_id), channel, record

    for frame in layout.frames:
        if frame.opcode not in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE, Opcode.CHUNK):
            continue  # indexes, attachments, metadata: not needed to recover messages
        f.seek(frame.offset)
        stream = ReadDataStream(io.BytesIO(f.read(frame.length)))
        try:
            if frame.opcode == Opcode.SCHEMA:
                records: list[object] = [Schema.read(stream)]
            elif frame.opcode == Opcode.CHANNEL:
                records = [Channel.read(stream)]
            elif frame.opcode == Opcode.MESSAGE:
                records = [Message.read(stream, frame.length)]
            else:
                records = breakup_chunk(Chunk.read(stream), validate_crc=True)
        except Exception as exc:  # noqa: BLE001
            # CRC mismatch, malformed record, or the decompressor's own error class
            # (zstandard.ZstdError, lz4's RuntimeError): drop the chunk whole, so that no
            # message from a damaged chunk is trusted.
            counts.bad_chunks += 1
            counts.errors.append(f"record at byte {frame.offset}: {exc}")
            continue
        for record in records:
            yield from handle(record)


def bag_file(path: str | os.PathLike[str]) -> Path:
    """The MCAP file of a bag: ``path`` itself, or the one file of a ``ros2 bag record``
    directory (``metadata.yaml``'s ``relative_file_paths``; a directory without one holding a
    single ``.mcap`` file is taken too).

    Raises
    ------
    BagError
        A directory that is no rosbag2 MCAP bag, or a split bag of several files.
    """
    p = Path(path)
    if not p.is_dir():
        return p
    meta = p / "metadata.yaml"
    if meta.is_file():
        import yaml

        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            storage, files = info["storage_identifier"], list(info["relative_file_paths"])
        except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
            raise BagError(f"bag directory {p}: unreadable metadata.yaml ({exc})") from None
        if storage != "mcap":
            raise BagError(f"bag directory {p}: storage {storage!r}, only mcap bags are read")
    else:
        files = sorted(f.name for f in p.glob("*.mcap"))
    if len(files) != 1:
        what = "no .mcap file" if not files else f"{len(files)} files ({', '.join(files)})"
        raise BagError(f"bag directory {p}: {what}; pass one .mcap file of it instead")
    return p / files[0]


def open_file(path: str | os.PathLike[str]) -> tuple[IO[bytes], Path]:
    """Open a bag (a file, or a ``ros2 bag record`` directory: :func:`bag_file`) for reading;
    :class:`BagError` naming the path and the OS reason."""
    p = bag_file(path)
    try:
        return open(p, "rb"), p  # the caller closes it
    except OSError as exc:
        raise BagError(f"cannot open bag {p}: {exc.strerror or exc}") from None


def check_profile(profile: str, path: Path) -> None:
    """Reject MCAP files that are not rosbag2 recordings (header profile other than ros2)."""
    if profile != "ros2":
        raise BagError(f"{path}: MCAP profile {profile!r}, expected 'ros2' (a rosbag2 recording)")


def read_summary(f: IO[bytes]) -> Summary | None:
    """The summary of a complete file with statistics and a valid summary CRC, else None."""
    size = f.seek(0, io.SEEK_END)
    if size < 2 * len(MAGIC) + _FOOTER.size:
        return None
    f.seek(size - len(MAGIC) - _FOOTER.size)
    tail = f.read(_FOOTER.size + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC:
        return None
    opcode, _length, summary_start, _offsets, crc = _FOOTER.unpack(tail[: _FOOTER.size])
    footer_start = size - len(MAGIC) - _FOOTER.size
    if opcode != Opcode.FOOTER or summary_start == 0 or summary_start > footer_start:
        return None
    if crc != 0:
        # The footer's CRC covers the summary section and the footer up to the CRC field.
        f.seek(summary_start)
        covered = f.read(size - len(MAGIC) - 4 - summary_start)
        if zlib.crc32(covered) != crc:
            return None
    try:
        f.seek(0)
        summary = SeekingReader(f, validate_crcs=True).get_summary()
    except (McapError, struct.error, ValueError, UnicodeDecodeError):
        return None
    if summary is None or summary.statistics is None:
        return None
    return summary
