"""write_result_bag (blocks) against write_result_bag_per_message (the old path, kept as reference).

On the same result, the block path must write what the per-message path writes: message for
message (topic, log time, publish time, sequence, data) with the same header, schemas,
channels (QoS metadata, type hashes) and statistics; and byte for byte the same file when the
per-message path also chunks by size only (``flush_interval_s=None``; its default also closes a
chunk every wall-clock second, which moves chunk boundaries, never messages).
"""

from __future__ import annotations

import io
from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

from drillstring_common.errors import ParameterError
from drillstring_sim.bag.result_bag import write_result_bag, write_result_bag_per_message
from drillstring_sim.joint_states import efforts, efforts_array
from drillstring_sim.physics.params import ChainParams
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate


def _three_disk_sampled():
    chain = ChainParams(inertia=(900.0, 3000.0, 450.0), stiffness=(800.0, 900.0),
                        damping=(150.0, 180.0), table_damping=410.0, bit_damping=80.0,
                        bit_radius=0.15, disk_names=("top_drive", "drill_string_µ", "b"))
    sc = preset("fig3_pd").with_overrides(duration=60.0, control_mode="sampled")
    return replace(sc, plant=replace(sc.plant, chain=chain))


CASES = {
    "fig3_pd": lambda: preset("fig3_pd").with_overrides(duration=60.0),
    # both WOB steps (200 s, 350 s): the latched topic is written on change only
    "fig5_wob_steps": lambda: preset("fig5_wob_steps").with_overrides(duration=400.0),
    # other disk count and names (non-ASCII: other string padding), sampled control: the
    # table's effort is the previous command, not table_torque
    "3-disk chain, sampled": _three_disk_sampled,
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    result = simulate(CASES[request.param]())
    old, old_by_size = io.BytesIO(), io.BytesIO()
    n_old = write_result_bag_per_message(result, old)
    write_result_bag_per_message(result, old_by_size, flush_interval_s=None)
    return request.param, result, old.getvalue(), old_by_size.getvalue(), n_old


def _contents(data: bytes) -> dict:
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    summary = reader.get_summary()
    stats = summary.statistics
    return {
        "header": (reader.get_header().profile, reader.get_header().library),
        "schemas": {i: (s.name, s.encoding, s.data) for i, s in summary.schemas.items()},
        "channels": {i: (c.topic, c.message_encoding, c.schema_id, c.metadata)
                     for i, c in summary.channels.items()},
        "metadata": [(m.name, m.metadata) for m in reader.iter_metadata()],
        "attachments": list(reader.iter_attachments()),
        "statistics": (stats.message_count, stats.schema_count, stats.channel_count,
                       stats.message_start_time, stats.message_end_time,
                       dict(stats.channel_message_counts), stats.metadata_count,
                       stats.attachment_count),
        # file order, not log-time order: the order the messages were written in
        "messages": [(c.topic, m.log_time, m.publish_time, m.sequence, m.data)
                     for _, c, m in reader.iter_messages(log_time_order=False)],
    }


def test_messages_channels_schemas_metadata_equal_the_old_path(case):
    _, result, old, _, n_old = case
    buf = io.BytesIO()
    assert write_result_bag(result, buf) == n_old
    new, ref = _contents(buf.getvalue()), _contents(old)
    assert new.keys() == ref.keys()
    for key in new:
        assert new[key] == ref[key], key
    assert len(new["messages"]) == n_old


# 5000: fig5's WOB steps (samples 20000 and 35000) fall on the first row of a block
@pytest.mark.parametrize("block_rows", [997, 4096, 5000])
def test_file_is_byte_for_byte_the_per_message_file(case, block_rows):
    _, result, _, old_by_size, _ = case
    buf = io.BytesIO()
    write_result_bag(result, buf, block_rows=block_rows)
    assert buf.getvalue() == old_by_size


def test_wob_is_written_when_it_changes(case):
    name, result, _, _, _ = case
    buf = io.BytesIO()
    write_result_bag(result, buf)
    wob = [(m.log_time, m.data) for _, c, m in make_reader(io.BytesIO(buf.getvalue()))
           .iter_messages(log_time_order=False) if c.topic == "/drillstring/wob"]
    steps = [0, 200_000_000_000, 350_000_000_000] if name == "fig5_wob_steps" else [0]
    assert [t for t, _ in wob] == steps
    # Float64 payload: CDR header, then the force in N
    assert [np.frombuffer(d[4:], "<f8")[0] for _, d in wob] == \
        ([30e3, 20e3, 10e3] if name == "fig5_wob_steps" else [30e3])


def test_a_file_target_is_written_atomically(case, tmp_path):
    _, result, _, _, _ = case
    path = tmp_path / "run.mcap"
    write_result_bag(result, path)
    # the reference to the same file name (the rosbag2 record names the bag's file)
    (tmp_path / "ref").mkdir()
    ref = tmp_path / "ref" / "run.mcap"
    write_result_bag_per_message(result, ref, flush_interval_s=None)
    assert path.read_bytes() == ref.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref", "run.mcap"]


@pytest.mark.parametrize("n", [1, 2, 4])
def test_efforts_array_is_efforts_row_by_row(n):
    drive, bit = np.array([1.5, -2.0, 0.0]), np.array([7.0, 8.0, -0.0])
    got = efforts_array(drive, bit, n)
    assert got.tolist() == [efforts(d, b, n) for d, b in zip(drive, bit)]


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_block_rows_must_be_a_positive_integer(bad):
    result = simulate(preset("fig3_pd").with_overrides(duration=1.0))
    with pytest.raises(ParameterError, match="block_rows"):
        write_result_bag(result, io.BytesIO(), block_rows=bad)


def test_independent_readers_read_the_block_bag(case, tmp_path):
    """rosbags (bare MCAP, QoS from the channel metadata) and our reader on a block-written bag."""
    from rosbags.highlevel import AnyReader

    from drillstring_sim.bag.reader import open_bag

    _, result, _, _, n_old = case
    path = tmp_path / "run.mcap"
    write_result_bag(result, path)
    n = len(result.t)
    with AnyReader([path]) as reader:
        counts = {t: info.msgcount for t, info in reader.topics.items()}
        [js] = [c for c in reader.connections if c.topic == "/drillstring/joint_states"]
        [wob] = [c for c in reader.connections if c.topic == "/drillstring/wob"]
        [qos] = wob.ext.offered_qos_profiles
        assert (qos.durability.name, qos.depth) == ("TRANSIENT_LOCAL", 1)
        k = n // 2
        for i, (_, t_ns, raw) in enumerate(reader.messages(connections=[js])):
            if i == k:
                msg = reader.deserialize(raw, js.msgtype)
                break
    assert sum(counts.values()) == n_old and counts["/drillstring/joint_states"] == n
    assert list(msg.name) == list(result.disk_names)
    assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t_ns
    np.testing.assert_array_equal(msg.position, result.position[k])
    np.testing.assert_array_equal(msg.velocity, result.velocity[k])
    info = open_bag(path)
    assert not info.recovered and info.counts == counts
