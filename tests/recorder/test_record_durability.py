"""The recorder under stress: SIGKILL, SIGINT/SIGTERM, unwritable outputs, a full disk.

SIGKILL: the recorder flushes a chunk at least every second (plus at most one 10 ms poll
slice and the 0.1 s sim-time hold), so the recovered file must hold every step published
more than LOSS_BOUND_S before the kill, with no gap; ``drillstring-bag repair`` must turn it
into a file that ``mcap`` (CRC-validated), ``mcap_ros2`` and ``rosbags`` all read.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import time
import warnings
from collections import defaultdict

import pytest
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rec_helpers import child_env, recorder_args, start_publisher
from rosbags.highlevel import AnyReader

from drillstring_common.errors import BagRecoveryWarning
from drillstring_common.ros import msgs
from drillstring_sim.bag import open_bag, read_bag

pytestmark = [pytest.mark.dds, pytest.mark.timeout(90)]

NS = "/drillstring"
#: flush interval 1 s + poll period 0.01 s + sim-time hold 0.1 s, and scheduling slack
LOSS_BOUND_S = 1.25


def js_steps(path) -> list[int]:
    """Step numbers of the joint_states messages in a (possibly truncated) bag."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BagRecoveryWarning)
        return [
            round(msgs.decode(m.type_name, m.data).position[3] - 1.0)
            for m in read_bag(path, topics=f"{NS}/joint_states")
        ]


def test_sigkill_loses_at_most_about_a_second(procs, tmp_path):
    out = tmp_path / "killed.mcap"
    pub = start_publisher(procs, 4000, 0.001)  # 1 kHz steps for 4 s
    rec = procs(recorder_args(out))
    rec.expect("ready", timeout=30)
    pub.send("go")
    pub.expect("progress 2000", timeout=40)
    time.sleep(0.37)  # somewhere between two flushes
    killed_at = time.time()
    rec.proc.kill()
    assert rec.wait() == -signal.SIGKILL
    sent = pub.expect("sent", timeout=30).split()
    t_start = float(sent[1])
    pub.send("quit")

    with pytest.warns(BagRecoveryWarning):
        info = open_bag(out)
    assert info.recovered
    steps = js_steps(out)
    assert steps, "nothing recovered"
    assert steps == list(range(len(steps))), "a gap in the recovered data"
    # the publisher paces step k at t_start + k ms (wall)
    last_recovered = t_start + steps[-1] * 1e-3
    lost_s = killed_at - last_recovered
    print(f"SIGKILL: recovered {len(steps)} steps, lost the last {lost_s:.3f} s")
    assert lost_s <= LOSS_BOUND_S, f"lost {lost_s:.3f} s of data"
    counts = info.counts
    for topic in ("table_velocity", "bit_velocity", "table_torque"):
        assert abs(counts[f"{NS}/{topic}"] - len(steps)) <= 1
    assert counts[f"{NS}/wob"] == 1

    repaired = tmp_path / "repaired.mcap"
    done = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.bag.cli", "repair", str(out), "-o", str(repaired)],
        check=False, capture_output=True, text=True, env=child_env(), timeout=60,
    )
    assert done.returncode == 0, done.stderr
    total = info.message_count
    assert f"{total} messages" in done.stdout
    with open(repaired, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == total
        assert sum(1 for _ in reader.iter_messages()) == total
    assert sum(1 for _ in read_ros2_messages(str(repaired))) == total
    with AnyReader([repaired]) as reader:
        per = defaultdict(int)
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            per[conn.topic] += 1
    assert dict(per) == {k: v for k, v in counts.items() if v}
    assert js_steps(repaired) == steps


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_finish_the_file(procs, tmp_path, sig):
    out = tmp_path / "run.mcap"
    pub = start_publisher(procs, 300, 0.001)
    rec = procs(recorder_args(out))
    rec.expect("ready", timeout=30)
    pub.send("go")
    pub.expect("sent", timeout=40)
    time.sleep(0.3)
    assert rec.stop(sig) == 0, rec.stderr
    pub.send("quit")
    with open(out, "rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    assert summary is not None and summary.statistics.message_count == 5 * 300 + 2 + 3
    assert "finished" in rec.stderr and "NOT ALL WRITTEN" not in rec.stderr


@pytest.mark.parametrize("target", ["missing", "directory", "devfull"])
def test_unwritable_output_is_exit_2_with_one_line(tmp_path, target):
    path = {
        "missing": tmp_path / "no" / "such" / "dir" / "run.mcap",
        "directory": tmp_path,
        "devfull": "/dev/full",
    }[target]
    done = subprocess.run(recorder_args(path), check=False, capture_output=True, text=True,
                          env=child_env(), timeout=30)
    assert done.returncode == 2
    assert done.stdout == ""  # never "ready"
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("drillstring-record: error: ")
    assert str(path) in lines[0]


def test_unknown_topic_is_exit_2(tmp_path):
    done = subprocess.run(recorder_args(tmp_path / "x.mcap", "no_such_topic"),
                          check=False, capture_output=True, text=True, env=child_env(), timeout=30)
    assert done.returncode == 2 and "not a rig topic" in done.stderr


def _small_file_limit() -> None:
    # The file-size limit stands in for a full disk: write(2) fails with EFBIG
    # (Python ignores SIGXFSZ), exactly like ENOSPC for the writer. 100 kB holds the first
    # one-second chunks (~35 kB each at this rate) but not the whole 6 s run.
    resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, 100_000))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs preexec_fn")
def test_write_error_mid_run_stops_cleanly_with_exit_1(procs, tmp_path):
    out = tmp_path / "full.mcap"
    pub = start_publisher(procs, 6000, 0.001)
    rec = procs(recorder_args(out), preexec_fn=_small_file_limit)
    rec.expect("ready", timeout=30)
    pub.send("go")
    rc = rec.wait(timeout=40)
    pub.send("quit")
    assert rc == 1, rec.stderr
    assert "File too large" in rec.stderr and "recording stopped after" in rec.stderr
    steps = js_steps(out)  # readable up to the last flushed chunk
    assert steps and steps == list(range(len(steps)))


def test_clock_wall_with_use_sim_time_is_exit_2_naming_both(tmp_path):
    out = tmp_path / "x.mcap"
    done = subprocess.run([*recorder_args(out), "--clock", "wall", "--ros-args", "-p",
                           "use_sim_time:=true"], check=False, capture_output=True, text=True,
                          env=child_env(), timeout=30)
    assert done.returncode == 2, done.stderr
    assert "--clock wall" in done.stderr and "use_sim_time" in done.stderr
    assert not out.exists()  # refused before anything was written
