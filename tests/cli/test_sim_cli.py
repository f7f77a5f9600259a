"""drillstring-sim end to end: bag contents equal the offline result; bad input exits 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap_ros2.reader import read_ros2_messages

from drillstring_sim.bag.to_result import result_from_bag
from drillstring_sim.cli.sim import main
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    bag, fig = d / "run.mcap", d / "run.png"
    rc = main(["fig3_pd", "--duration", "40", "-o", str(bag), "--plot", str(fig), "-q"])
    assert rc == 0
    return bag, fig, simulate(preset("fig3_pd").with_overrides(duration=40.0))


def test_bag_reads_back_as_the_result(short_run):
    bag, _, expected = short_run
    got = result_from_bag(bag)
    np.testing.assert_array_equal(got.t, expected.t)
    np.testing.assert_array_equal(got.position, expected.position)
    np.testing.assert_array_equal(got.velocity, expected.velocity)
    np.testing.assert_array_equal(got.table_torque, expected.table_torque)
    np.testing.assert_array_equal(got.bit_torque, expected.bit_torque)
    np.testing.assert_array_equal(got.wob, expected.wob)


def test_bag_topics_types_and_stamps_by_independent_reader(short_run):
    bag, _, expected = short_run
    counts: dict[str, int] = {}
    stamps = []
    with open(bag, "rb") as f:
        for m in read_ros2_messages(f):
            counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
            if m.channel.topic == "/drillstring/joint_states":
                js = m.ros_msg
                assert list(js.name) == ["rotary_table", "drill_pipe", "drill_collar", "bit"]
                stamps.append(js.header.stamp.sec * 10**9 + js.header.stamp.nanosec)
                assert m.log_time_ns == stamps[-1]
            assert m.schema.name in ("sensor_msgs/msg/JointState", "std_msgs/msg/Float64")
    n = len(expected.t)
    assert counts == {
        "/drillstring/joint_states": n,
        "/drillstring/table_velocity": n,
        "/drillstring/bit_velocity": n,
        "/drillstring/table_torque": n,
        "/drillstring/wob": 1,
    }
    # Exact multiples of the 10 ms publish period.
    assert stamps == [k * 10_000_000 for k in range(n)]


def test_figure_is_png(short_run):
    _, fig, _ = short_run
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_json_metrics(capsys):
    assert main(["fig2_open_loop", "--duration", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "fig2_open_loop"
    assert out["peak_bit_speed"] == pytest.approx(3.53, abs=0.05)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["no_such_scenario"], "no_such_scenario"),
        (["fig3_pd", "--duration", "-1"], "duration"),
        (["fig3_pd", "--duration", "0.005"], "publish period"),
        (["fig3_pd", "--physics-step", "0"], "physics_step"),
        (["fig3_pd", "-o", "/nonexistent/dir/run.mcap"], "does not exist"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("drillstring-sim: error:") and needle in err
    assert "\n" not in err


def test_failed_run_leaves_no_file(tmp_path, capsys):
    out = tmp_path / "x.mcap"
    assert main(["fig3_pd", "--physics-step", "-1", "-o", str(out)]) == 2
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_console_entry_runs_as_module(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.cli.sim", "fig2_open_loop", "--duration", "5",
         "-q"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert r.returncode == 0, r.stderr


def test_sigterm_while_writing_the_bag_exits_143_and_leaves_no_file(tmp_path):
    import signal
    import time

    # 2 h of continuous control: solved in well under a second, its bag (100 MB) in about one
    p = subprocess.Popen([sys.executable, "-m", "drillstring_sim.cli.sim", "fig3_pd",
                          "--duration", "7200", "-o", "run.mcap"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".run.mcap.*.part")):  # the write has begun
            assert p.poll() is None and time.monotonic() < deadline, p.communicate()
            time.sleep(0.02)
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert p.returncode == 143 and err == "drillstring-sim: terminated\n" and out == ""
    assert list(tmp_path.iterdir()) == []  # the temporary file went with it
