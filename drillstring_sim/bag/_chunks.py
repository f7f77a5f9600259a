"""A chunked MCAP file built from whole arrays of message records, not one call per message.

:class:`ChunkedMcap` lays a file out exactly as ``mcap.writer.Writer`` does with the options
:class:`~drillstring_sim.bag.writer.BagWriter` sets (chunking, every index, statistics, summary
offsets, chunk and data-section CRCs, schemas and channels repeated in the summary), so the same
messages give the same bytes (tests/bag/test_bag_block_writer.py compares whole files):

* schema and channel records go into the chunk open when they are registered;
* a chunk is closed right after the message that takes its uncompressed records past
  ``chunk_size`` bytes, and at :meth:`finish`; a chunk without messages is never written;
* after each chunk record come its message indexes, one per channel in the order of the
  channel's first message in the chunk, entries ``(log_time, offset in the chunk)``;
* statistics count messages per channel in the order of each channel's first message.

Every record but the message records and message indexes is serialized by ``mcap.records``;
those two are built here with numpy, a whole block at a time (opcodes and field order from the
MCAP specification). The caller hands in message records already framed (see
:func:`message_dtype`), which is where the per-message work disappears.
"""

from __future__ import annotations

import struct
import threading
import zlib
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import IO

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

#: Message record head: opcode, record length, channel id, sequence, log time, publish time.
_MESSAGE_HEAD = [("opcode", "u1"), ("length", "<u8"), ("channel_id", "<u2"),
                 ("sequence", "<u4"), ("log_time", "<u8"), ("publish_time", "<u8")]
#: Bytes of the head counted in the record length (all but opcode and length).
_MESSAGE_FIELDS = 2 + 4 + 8 + 8
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, entries' bytes


def message_dtype(data_size: int) -> np.dtype:
    """numpy dtype of one MCAP Message record (packed) whose data is ``data_size`` bytes."""
    return np.dtype([*_MESSAGE_HEAD, ("data", "u1", (data_size,))])


def fill_message_head(rec: np.ndarray, channel_id: int, sequence, log_time, publish_time) -> None:
    """Fill the head of the message records ``rec`` (a :func:`message_dtype` array view)."""
    rec["opcode"] = Opcode.MESSAGE
    rec["length"] = _MESSAGE_FIELDS + rec.dtype["data"].shape[0]
    rec["channel_id"] = channel_id
    rec["sequence"] = sequence
    rec["log_time"] = log_time
    rec["publish_time"] = publish_time


def _compressor(compression: str) -> Callable[[bytes], bytes]:
    # The same compressors, with the same settings, as mcap.writer.Writer: same bytes out.
    if compression == "zstd":
        import zstandard

        local = threading.local()

        def compress(data: bytes) -> bytes:
            # zstandard.compress(data) makes a level-3 context per call; one per thread,
            # reused, gives the same bytes with ~12 % less CPU (measured on 1 MiB chunks).
            cctx = getattr(local, "cctx", None)
            if cctx is None:
                cctx = local.cctx = zstandard.ZstdCompressor(level=3)
            return cctx.compress(data)

        return compress
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    return bytes


class _OpenChunk:
    """The records of the chunk being filled: byte pieces and their messages' index data."""

    def __init__(self) -> None:
        self.pieces: list[memoryview | bytes] = []
        self.size = 0
        self.channel: list[np.ndarray] = []
        self.log_time: list[np.ndarray] = []
        self.offset: list[np.ndarray] = []  # record starts within the chunk
        self.n_messages = 0

    def add_bytes(self, data: bytes) -> None:
        self.pieces.append(data)
        self.size += len(data)

    def add_messages(self, data: memoryview, channel, log_time, starts) -> None:
        self.channel.append(channel)
        self.log_time.append(log_time)
        self.offset.append(starts + self.size)
        self.n_messages += len(channel)
        self.add_bytes(data)


class _SealedChunk:
    """A closed chunk's messages: channel, log time and offset of each, and its size."""

    def __init__(self, channel: np.ndarray, log_time: np.ndarray, offset: np.ndarray,
                 size: int) -> None:
        self.channel, self.log_time, self.offset, self.size = channel, log_time, offset, size

    def message_indexes(self) -> list[tuple[int, bytes]]:
        """``(channel id, MessageIndex record)`` per channel, in first-message order."""
        order = np.argsort(self.channel, kind="stable")  # by channel, file order within
        ids, start, count = np.unique(self.channel[order], return_index=True, return_counts=True)
        entries = np.empty((len(order), 2), dtype="<u8")
        entries[:, 0] = self.log_time[order]
        entries[:, 1] = self.offset[order]
        out = []
        for k in np.argsort(order[start], kind="stable"):  # channels by first message
            cid = int(ids[k])
            body = entries[start[k]:start[k] + count[k]].tobytes()
            head = _MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 2 + 4 + len(body), cid,
                                            len(body))
            out.append((cid, head + body))
        return out


class ChunkedMcap:
    """Write a chunked MCAP file to ``stream`` from blocks of framed message records.

    Parameters
    ----------
    stream : binary stream
        Written from its current position; offsets in the file count from there.
    chunk_size : int, bytes
        A chunk is closed once its uncompressed records exceed this size.
    compression : {"zstd", "lz4", "none"}
        Chunk compression.
    threads : int
        Threads compressing chunks beside the caller's (zstd, lz4 and crc32 release the GIL),
        so the next block is framed while the last chunk compresses; 0 compresses inline.
        Chunks are written in order whatever the timing: the bytes do not depend on it.

    Notes
    -----
    ``OSError`` from the stream propagates; the caller then calls :meth:`abandon`.
    """

    def __init__(
        self, stream: IO[bytes], *, chunk_size: int, compression: str, threads: int = 1
    ) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._compression = "" if compression == "none" else compression
        self._compress = _compressor(compression)
        self._pos = 0
        self._data_crc = 0
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._n_messages = 0
        self._t_min = 0
        self._t_max = 0
        self._open = _OpenChunk()
        self._pool = ThreadPoolExecutor(threads, "bag-chunks") if threads > 0 else None
        self._max_pending = 2 * threads  # chunks compressing or compressed, not yet written
        # (compressed bytes or their future, crc, message indexes, chunk), in file order
        self._pending: deque[tuple[Future | bytes, int, list, _SealedChunk]] = deque()

    # -- the mcap.writer.Writer calls BagWriter makes ----------------------------------------

    def start(self, profile: str, library: str) -> None:
        self._write_data(MCAP0_MAGIC)
        self._write_data(_record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas.append(schema)
        self._add_to_chunk(_record(schema))
        return schema.id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str]
    ) -> int:
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=dict(metadata))
        self._channels.append(channel)
        self._add_to_chunk(_record(channel))
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A Metadata record in the data section now, as ``mcap.Writer.add_metadata`` puts it:
        after the chunks closed so far (written out first), before the open one."""
        self._drain(0)
        offset = self._pos
        record = _record(Metadata(name=name, metadata=dict(data)))
        self._write_data(record)
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=len(record),
                                                    name=name))

    def finish(self) -> None:
        """Close the open chunk, write data end, summary, footer and the closing magic."""
        self._close_chunk()
        self._drain(0)
        self._write_data(_record(DataEnd(self._data_crc)))
        self._write_summary()
        self.abandon()

    def abandon(self) -> None:
        """Stop the compression threads (after :meth:`finish`, or to drop the file)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        self._pending.clear()

    # -- bulk messages ---------------------------------------------------------------------

    def add_records(
        self, records: np.ndarray, ends: np.ndarray, channel: np.ndarray, log_time: np.ndarray
    ) -> None:
        """Append message records, in order, splitting them into chunks by size.

        Parameters
        ----------
        records : (B,) uint8 array
            Framed message records (:func:`message_dtype`), back to back.
        ends : (m,) int64 array
            End offset of each record in ``records`` (increasing; ``ends[-1] == B``).
        channel : (m,) integer array
            Each record's channel id.
        log_time : (m,) uint64 array, ns
            Each record's log time.
        """
        m = len(ends)
        if m == 0:
            return
        self._count(channel, log_time)
        data = memoryview(records)
        starts = np.concatenate(([0], ends[:-1]))
        pos = 0
        while pos < m:
            base = int(starts[pos])
            # mcap closes the chunk after the first message that takes it past chunk_size.
            limit = base + self._chunk_size - self._open.size
            last = max(pos, int(np.searchsorted(ends, limit, side="right")))
            stop = min(last + 1, m)
            end = int(ends[stop - 1])
            self._open.add_messages(data[base:end], channel[pos:stop], log_time[pos:stop],
                                    starts[pos:stop] - base)
            if last < m:
                self._close_chunk()
            pos = stop

    # -- private ---------------------------------------------------------------------------

    def _count(self, channel: np.ndarray, log_time: np.ndarray) -> None:
        ids, first, counts = np.unique(channel, return_index=True, return_counts=True)
        for k in np.argsort(first, kind="stable"):  # statistics keep first-message order
            cid = int(ids[k])
            self._counts[cid] = self._counts.get(cid, 0) + int(counts[k])
        lo, hi = int(log_time.min()), int(log_time.max())
        self._t_min = lo if self._n_messages == 0 else min(self._t_min, lo)
        self._t_max = max(self._t_max, hi)
        self._n_messages += len(channel)

    def _add_to_chunk(self, record: bytes) -> None:
        self._open.add_bytes(record)
        if self._open.n_messages and self._open.size > self._chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        chunk, self._open = self._open, _OpenChunk()
        if chunk.n_messages == 0:
            return
        data = b"".join(chunk.pieces)
        sealed = _SealedChunk(
            np.concatenate(chunk.channel),
            np.concatenate(chunk.log_time).astype("<u8", copy=False),
            np.concatenate(chunk.offset).astype("<u8", copy=False),
            len(data),
        )
        # Compression, the bulk of the work, goes to the thread; the CRC and the indexes are
        # done here meanwhile (measured: this balances the two threads best).
        job = self._compress(data) if self._pool is None else self._pool.submit(
            self._compress, data)
        self._pending.append((job, zlib.crc32(data), sealed.message_indexes(), sealed))
        self._drain(self._max_pending)


    def _drain(self, keep: int) -> None:
        """Write finished chunks in order, waiting until at most ``keep`` are pending."""
        while self._pending:
            job = self._pending[0][0]
            if isinstance(job, Future):
                if len(self._pending) <= keep and not job.done():
                    return
                job = job.result()
            _, crc, indexes, sealed = self._pending.popleft()
            self._write_chunk(job, crc, indexes, sealed)

    def _write_chunk(
        self, compressed: bytes, crc: int, indexes: list[tuple[int, bytes]], sealed: _SealedChunk
    ) -> None:
        record = Chunk(
            compression=self._compression,
            data=compressed,
            message_start_time=int(sealed.log_time.min()),
            message_end_time=int(sealed.log_time.max()),
            uncompressed_crc=crc,
            uncompressed_size=sealed.size,
        )
        chunk_start = self._pos
        self._write_data(_record(record))
        index_start = self._pos
        offsets: dict[int, int] = {}
        at = index_start
        for cid, index in indexes:
            offsets[cid] = at
            at += len(index)
            self._write_data(index)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=record.message_start_time,
            message_end_time=record.message_end_time,
            chunk_start_offset=chunk_start,
            chunk_length=index_start - chunk_start,
            message_index_offsets=offsets,
            message_index_length=at - index_start,
            compression=record.compression,
            compressed_size=len(compressed),
            uncompressed_size=record.uncompressed_size,
        ))

    def _write_data(self, data: bytes) -> None:
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._write(data)

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._pos += len(data)

    def _write_summary(self) -> None:
        summary_start = self._pos
        out = RecordBuilder()
        offsets: list[SummaryOffset] = []
        statistics = Statistics(
            attachment_count=0,
            channel_count=len(self._channels),
            channel_message_counts=self._counts,
            chunk_count=len(self._chunk_indexes),
            message_count=self._n_messages,
            metadata_count=len(self._metadata_indexes),
            message_start_time=self._t_min,
            message_end_time=self._t_max,
            schema_count=len(self._schemas),
        )
        groups = [
            (Opcode.SCHEMA, self._schemas),
            (Opcode.CHANNEL, self._channels),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.ATTACHMENT_INDEX, []),  # none, but the group is announced (as mcap does)
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ]
        for opcode, records in groups:
            start = out.count
            for r in records:
                r.write(out)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=out.count - start))
        offset_start = summary_start + out.count
        for r in offsets:
            r.write(out)
        summary = out.end()
        crc = zlib.crc32(summary)
        # The footer's CRC covers the summary and the footer up to the CRC field itself.
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                     offset_start), crc)
        self._write(summary)
        self._write(_record(Footer(summary_start=summary_start,
                                   summary_offset_start=offset_start, summary_crc=crc)))
        self._write(MCAP0_MAGIC)


def _record(record) -> bytes:
    out = RecordBuilder()
    record.write(out)
    return out.end()
