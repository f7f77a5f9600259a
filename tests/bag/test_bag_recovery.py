"""Truncated recordings (SIGKILL mid-write): recovery up to the last complete chunk, repair."""

from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

import drillstring_sim.bag
from drillstring_common.errors import BagError, BagRecoveryWarning
from drillstring_sim.bag.reader import open_bag, read_bag, repair

REPO = Path(drillstring_sim.bag.__file__).resolve().parents[2]


def _complete_bag(make_sample):
    buf = io.BytesIO()
    sample = make_sample(buf, n=30, flush_interval_s=0)  # flush after every message
    data = buf.getvalue()
    chunks = make_reader(io.BytesIO(data)).get_summary().chunk_indexes
    return data, sample, chunks


def _expected(sample, chunks, cut: int) -> list[tuple[str, bytes, int]]:
    """Messages of the chunks that end within the first ``cut`` bytes (one message each)."""
    whole = sum(1 for c in chunks if c.chunk_start_offset + c.chunk_length <= cut)
    return sample.messages[:whole]


def _recover(path: Path) -> tuple[list[tuple[str, bytes, int]], list[warnings.WarningMessage]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = [(m.topic, m.data, m.log_time_ns) for m in read_bag(path)]
    return got, [w for w in caught if issubclass(w.category, BagRecoveryWarning)]


def _cuts(chunks) -> dict[str, int]:
    c3 = chunks[3]
    end3 = c3.chunk_start_offset + c3.chunk_length
    return {
        "inside-chunk": c3.chunk_start_offset + c3.chunk_length // 2,
        "chunk-opcode-only": c3.chunk_start_offset + 1,
        "at-chunk-end": end3,
        "inside-message-index": end3 + 5,
        "after-message-index": end3 + c3.message_index_length,
    }


@pytest.mark.parametrize(
    "where",
    ["inside-chunk", "chunk-opcode-only", "at-chunk-end", "inside-message-index",
     "after-message-index"],
)
def test_truncation_points(tmp_path, make_sample, where):
    data, sample, chunks = _complete_bag(make_sample)
    cut = _cuts(chunks)[where]
    path = tmp_path / "killed.mcap"
    path.write_bytes(data[:cut])
    got, warned = _recover(path)
    assert got == _expected(sample, chunks, cut)
    assert len(got) == (3 if where in ("inside-chunk", "chunk-opcode-only") else 4)
    assert len(warned) == 1 and "recovered" in str(warned[0].message)
    with pytest.warns(BagRecoveryWarning):
        info = open_bag(path)
    assert info.recovered and info.message_count == len(got)
    assert info.dropped_bytes == cut - _record_end_before(data, chunks, cut)


def _record_end_before(data: bytes, chunks, cut: int) -> int:
    """Offset after the last complete record (chunk or its message indexes) before ``cut``."""
    ends = []
    for c in chunks:
        end_chunk = c.chunk_start_offset + c.chunk_length
        if end_chunk <= cut:
            ends.append(end_chunk)
        # Message index records follow the chunk; each is whole or not.
        pos = end_chunk
        for offset in sorted(c.message_index_offsets.values()):
            assert offset == pos
            rec_len = 9 + int.from_bytes(data[offset + 1:offset + 9], "little")
            if offset + rec_len <= cut:
                ends.append(offset + rec_len)
            pos = offset + rec_len
    return max(ends)


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(fraction=st.floats(0.0, 1.0))
def test_any_prefix_recovers_whole_chunks(tmp_path, make_sample, fraction):
    data, sample, chunks = _complete_bag(make_sample)
    # From just after the header record to the full file.
    lo = chunks[0].chunk_start_offset
    cut = lo + int(fraction * (len(data) - lo))
    path = tmp_path / "prefix.mcap"
    path.write_bytes(data[:cut])
    if cut == len(data):
        got, warned = _recover(path)
        assert not warned
        assert sorted(got, key=lambda m: m[2]) == sorted(sample.messages, key=lambda m: m[2])
        return
    got, warned = _recover(path)
    assert got == _expected(sample, chunks, cut)
    assert len(warned) == 1


def test_truncated_in_summary_keeps_everything(tmp_path, make_sample):
    data, sample, _ = _complete_bag(make_sample)
    # Footer: opcode, length, summary_start (u64), summary_offset_start, crc; then the magic.
    summary_start = int.from_bytes(data[-8 - 20:-8 - 12], "little")
    path = tmp_path / "summary.mcap"
    path.write_bytes(data[: summary_start + 10])
    got, warned = _recover(path)
    assert got == sample.messages
    assert "data section complete" in str(warned[0].message)


def test_truncated_inside_header_is_an_error(tmp_path, make_sample):
    data, _, _ = _complete_bag(make_sample)
    path = tmp_path / "tiny.mcap"
    path.write_bytes(data[:12])
    with pytest.raises(BagError, match="ends inside the MCAP header"):
        open_bag(path)


def test_damaged_chunk_in_truncated_file_is_skipped(tmp_path, make_sample):
    data, sample, chunks = _complete_bag(make_sample)
    raw = bytearray(data[: chunks[10].chunk_start_offset])
    c2 = chunks[2]
    raw[c2.chunk_start_offset + c2.chunk_length - 3] ^= 0x55  # inside compressed data
    path = tmp_path / "rot.mcap"
    path.write_bytes(bytes(raw))
    got, warned = _recover(path)
    assert got == sample.messages[:2] + sample.messages[3:10]
    assert "1 damaged chunk" in str(warned[0].message)


def test_repair_output_read_by_all_readers(tmp_path, make_sample):
    from mcap_ros2.reader import read_ros2_messages

    data, sample, chunks = _complete_bag(make_sample)
    cut = _cuts(chunks)["inside-chunk"] + 3 * (chunks[4].chunk_start_offset -
                                               chunks[3].chunk_start_offset)
    src, dst = tmp_path / "killed.mcap", tmp_path / "fixed.mcap"
    src.write_bytes(data[:cut])
    expected = _expected(sample, chunks, cut)
    report = repair(src, dst)
    assert report.messages == len(expected) and not report.data_complete
    assert report.dropped_bytes > 0
    with open(dst, "rb") as f:
        got = [(c.topic, m.data, m.log_time) for _, c, m in
               make_reader(f, validate_crcs=True).iter_messages(log_time_order=False)]
    assert got == expected
    assert len(list(read_ros2_messages(str(dst)))) == len(expected)
    with AnyReader([dst]) as reader:
        assert reader.message_count == len(expected)
    info = open_bag(dst)  # no warning: complete now
    assert not info.recovered
    src_channels = {c.topic: c.metadata for c in
                    make_reader(io.BytesIO(data)).get_summary().channels.values()}
    with open(dst, "rb") as f:
        dst_channels = {c.topic: c.metadata for c in
                        make_reader(f).get_summary().channels.values()}
    assert dst_channels == src_channels  # QoS and type hash copied verbatim


def test_repair_refuses_same_file(sample_bag):
    path, _ = sample_bag
    with pytest.raises(BagError, match="different file"):
        repair(path, path)


def test_sigkill_leaves_readable_file(tmp_path):
    path = tmp_path / "live.mcap"
    child = textwrap.dedent(
        f"""
        import struct, sys, time
        from drillstring_sim.bag.writer import BagWriter
        from drillstring_common.ros.qos import LATCHED
        bag = BagWriter({str(path)!r}, atomic=False, flush_interval_s=0)
        bag.add_topic("/drillstring/wob", "std_msgs/msg/Float64", LATCHED)
        for i in range(25):
            bag.write("/drillstring/wob", b"\\x00\\x01\\x00\\x00" + struct.pack("<d", i), i)
        print("ready", flush=True)
        time.sleep(60)
        """
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, env=env,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    with pytest.warns(BagRecoveryWarning):
        info = open_bag(path)
    assert info.message_count == 25 and info.dropped_bytes == 0
