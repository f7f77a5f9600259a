"""drillstring-bag: info, export, repair; one-line errors with exit status 2; Ctrl-C."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import drillstring_sim.bag
from drillstring_sim.bag import cli

REPO = Path(drillstring_sim.bag.__file__).resolve().parents[2]


def test_info(sample_bag, capsys):
    bag, sample = sample_bag
    assert cli.main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "Files:             run.mcap" in out
    assert f"Messages:          {len(sample.messages)}" in out
    assert "Duration:          0.490000000s" in out
    assert "Start:             Jan 01 1970 00:00:00.000000000 (0.000000000)" in out
    assert (
        "Topic: /drillstring/wob | Type: std_msgs/msg/Float64 | Count: 2 | "
        "Serialization Format: cdr | QoS: reliable, transient_local, keep_last 1"
    ) in out
    assert "Topic: /drillstring/joint_states | Type: sensor_msgs/msg/JointState" in out


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda d: d / "missing.mcap", "cannot open bag"),
        (lambda d: _write(d / "junk.mcap", b"not an mcap"), "is not an MCAP file"),
        (lambda d: _foreign(d / "foxglove.mcap"), "MCAP profile ''"),
        (lambda d: d, "no .mcap file"),  # a directory that is no ros2 bag record
    ],
    ids=["missing", "not-mcap", "wrong-profile", "directory"],
)
@pytest.mark.parametrize("command", ["info", "export", "repair"])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, make, needle, command):
    path = make(tmp_path)
    argv = {"info": ["info", str(path)],
            "export": ["export", str(path), "--csv", str(tmp_path / "csv")],
            "repair": ["repair", str(path), "-o", str(tmp_path / "fixed.mcap")]}[command]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drillstring-bag: error: ")
    assert needle in err
    assert not (tmp_path / "fixed.mcap").exists()


def _write(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


def _foreign(path: Path) -> Path:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        w.finish()
    return path


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["frobnicate"])
    assert info.value.code == 2
    assert "drillstring-bag: error:" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        cli.main(["export", "x.mcap"])  # --csv is required
    assert info.value.code == 2


def test_export(sample_bag, tmp_path, capsys):
    bag, _ = sample_bag
    out = tmp_path / "csv"
    assert cli.main(["export", str(bag), "--csv", str(out), "--topics", "/drillstring/wob"]) == 0
    assert os.listdir(out) == ["drillstring__wob.csv"]
    assert capsys.readouterr().out.strip() == str(out / "drillstring__wob.csv")


def test_repair_default_output_and_recovered_info(tmp_path, make_sample, capsys):
    src = tmp_path / "live.mcap"
    make_sample(src, n=20, flush_interval_s=0)
    data = src.read_bytes()
    src.write_bytes(data[: len(data) // 3])
    assert cli.main(["info", str(src)]) == 0
    captured = capsys.readouterr()
    assert "drillstring-bag: warning:" in captured.err and "truncated" in captured.err
    assert "Recovered:         yes" in captured.out
    assert cli.main(["repair", str(src)]) == 0
    fixed = tmp_path / "live.repaired.mcap"
    assert fixed.exists()
    assert "messages (dropped" in capsys.readouterr().out
    assert cli.main(["info", str(fixed)]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "Recovered" not in captured.out


def test_ctrl_c_is_clean(monkeypatch, sample_bag, capsys):
    def interrupted(*_args, **_kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "open_bag", interrupted)
    assert cli.main(["info", str(sample_bag[0])]) == 130
    assert capsys.readouterr().err == "drillstring-bag: interrupted\n"


def test_python_m_entry_point(sample_bag):
    bag, _ = sample_bag
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.bag.cli", "info", str(bag)],
        capture_output=True, text=True, timeout=60, env=env, check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "Messages:" in done.stdout and "/drillstring/joint_states" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.bag.cli", "info", str(bag) + ".missing"],
        capture_output=True, text=True, timeout=60, env=env, check=False,
    )
    assert done.returncode == 2
    assert done.stderr.startswith("drillstring-bag: error: cannot open bag")
