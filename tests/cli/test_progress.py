"""Progress bars: drawn on a terminal only, never with -q, and the output around them unchanged.

The module is tested on a stream that says it is a terminal; the commands on a real
pseudo-terminal (``pty``), against the same command with its output on pipes.
"""

from __future__ import annotations

import io
import logging
import re
import subprocess
import sys

import numpy as np
import pytest
from pty_run import run_on_pty, screen

from drillstring_common import progress as progress_mod
from drillstring_common.progress import progress
from drillstring_sim.bag.result_bag import write_result_bag
from drillstring_sim.maps.cli import compute_map
from drillstring_sim.scenario import preset
from drillstring_sim.simulate import simulate

BAR = re.compile(r"\d+%\|")


class Tty(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


@pytest.fixture
def at_once(monkeypatch):
    """Bars drawn from the first update on, and every update (no delay, no rate limit)."""
    monkeypatch.setattr(progress_mod, "DELAY_S", 0.0)
    monkeypatch.setattr(progress_mod, "REFRESH_S", 0.0)


# --- the module ------------------------------------------------------------------------------


@pytest.mark.parametrize("stream, quiet", [(io.StringIO(), False), (Tty(), True)],
                         ids=["not a terminal", "-q on a terminal"])
def test_no_bar_off_a_terminal_or_with_quiet(stream, quiet, at_once):
    with progress(10.0, "run", stream=stream, quiet=quiet) as bar:
        assert not bar.active
        for x in range(11):
            bar.update_to(float(x))
        bar.write("a line")
    assert stream.getvalue() == "a line\n"  # the lines, and nothing else


def test_sim_time_bar_shows_time_and_speed_and_is_erased(at_once):
    tty = Tty()
    with progress(500.0, "fig3_pd", stream=tty) as bar:
        assert bar.active
        for x in range(0, 501, 25):
            bar.update_to(float(x))
    text = tty.getvalue()
    assert re.search(r"fig3_pd:\s+\d+%\|.*\| t = \d+\.\d/500 s \[", text), text
    assert "x real time]" in text
    assert screen(text) == []  # nothing of it stays on screen


def test_count_bar_shows_count_and_rate(at_once):
    tty = Tty()
    with progress(40, "pd map", unit="points", stream=tty) as bar:
        for x in range(0, 41, 4):
            bar.update_to(x)
    assert re.search(r"\| \d+/40 points \[.*points/s\]", tty.getvalue()), tty.getvalue()


def test_lines_and_log_records_land_above_the_bar(at_once):
    log = logging.getLogger("test.progress.node")  # a node's logger: it does not propagate
    log.propagate = False
    console = logging.StreamHandler(sys.stderr)
    log.handlers = [console]
    try:
        tty = Tty()
        with progress(10.0, "run", stream=tty, loggers=[log]) as bar:
            bar.update_to(5.0)
            bar.write("from a child")
            log.warning("from the node")
            assert console not in log.handlers
        assert log.handlers == [console]  # put back as it was
        assert screen(tty.getvalue()) == ["from a child", "from the node"]
    finally:
        log.handlers = []


# --- where the work reports its progress -----------------------------------------------------


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_simulate_reports_sim_time_and_its_result_is_unchanged(mode):
    sc = preset("fig3_pd").with_overrides(duration=40.0, control_mode=mode)
    times: list[float] = []
    got = simulate(sc, progress=times.append)
    want = simulate(sc)
    assert times[0] == 0.0 and times[-1] == 40.0 and np.all(np.diff(times) >= 0)
    assert 33.0 in times  # the controller switch is an interval boundary in both modes
    if mode == "sampled":
        assert len(times) >= 4001  # every control sample
    for name in ("t", "position", "velocity", "table_torque", "bit_torque", "wob", "mode"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name


def test_bag_writer_reports_blocks_and_writes_the_same_bytes():
    result = simulate(preset("fig3_pd").with_overrides(duration=100.0))
    times: list[float] = []
    with_progress, without = io.BytesIO(), io.BytesIO()
    write_result_bag(result, with_progress, block_rows=1000, progress=times.append)
    write_result_bag(result, without, block_rows=1000)
    assert with_progress.getvalue() == without.getvalue()
    assert times == [float(result.t[min(k + 999, len(result.t) - 1)])
                     for k in range(0, len(result.t), 1000)]


def test_map_reports_points_done_and_its_result_is_unchanged():
    wob, vd = np.array([10e3, 20e3, 30e3]), np.array([4.0, 6.0])
    done: list[float] = []
    got = compute_map("pd", wob, vd, duration=5.0, batch_size=4, progress=done.append)
    want = compute_map("pd", wob, vd, duration=5.0, batch_size=4)
    assert done[-1] == 6 and np.all(np.diff(done) >= 0) and 4.0 in done  # two batches: 4, 2
    assert np.array_equal(got.severity, want.severity)
    assert np.array_equal(got.peak_torque, want.peak_torque)


# --- the commands on a terminal and off it ---------------------------------------------------

SIM = [sys.executable, "-m", "drillstring_sim.cli.sim", "fig3_pd", "--control-mode", "sampled",
       "--duration", "1000"]
#: The one line of the summary that differs from run to run.
TIMING = re.compile(r"simulated in [\d.]+ s \(\d+x real time\)")


def _pipes(argv, tmp_path):
    p = subprocess.run(argv, capture_output=True, text=True, cwd=tmp_path, timeout=120,
                       check=False)
    assert p.returncode == 0, p.stderr
    return p.stdout, p.stderr


def test_sim_on_a_terminal_shows_a_bar_and_leaves_the_same_output(tmp_path):
    rc, raw = run_on_pty([*SIM, "-o", "pty.mcap"], cwd=tmp_path, timeout=120)
    assert rc == 0, raw
    assert re.search(r"fig3_pd:\s+\d+%\|.*\| t = [\d.]+/1000 s .*x real time\]", raw), raw
    out, err = _pipes([*SIM, "-o", "pty.mcap"], tmp_path)
    assert err == "" and "\r" not in out and not BAR.search(out)
    shown = [TIMING.sub("", line) for line in screen(raw)]
    assert shown == [TIMING.sub("", line) for line in out.splitlines()]


def test_sim_quiet_prints_nothing_on_a_terminal_nor_off_it(tmp_path):
    rc, raw = run_on_pty([*SIM, "-q"], cwd=tmp_path, timeout=120)
    assert rc == 0 and raw == ""
    assert _pipes([*SIM, "-q"], tmp_path) == ("", "")


def test_off_a_terminal_the_bar_library_is_not_even_loaded(tmp_path):
    code = ("import sys; from drillstring_sim.cli.sim import main; rc = main(['fig3_pd', "
            "'--duration', '20']); sys.stdout.flush(); print(rc, 'tqdm' in sys.modules, "
            "file=sys.stderr)")
    out, err = _pipes([sys.executable, "-c", code], tmp_path)
    assert err == "0 False\n" and out.startswith("fig3_pd: 20 s simulated in ")


def test_map_and_compare_off_a_terminal_print_no_bar_and_with_quiet_nothing(tmp_path, capsys):
    from drillstring_sim.cli.compare import main as compare
    from drillstring_sim.maps.cli import main as map_main

    args = ["--wob", "10kN:20kN:2", "--vd", "4:6:2", "--duration", "5"]
    assert map_main(args) == 0
    out, err = capsys.readouterr()
    assert err == "" and out.startswith("pd: 4 points (2 WOB x 2 vd) of 5 s in ")
    assert map_main([*args, "-q"]) == 0
    fig, table = tmp_path / "c.png", tmp_path / "c.csv"
    assert compare(["--controllers", "pd", *args, "-o", str(fig), "--table", str(table),
                    "-q"]) == 0
    assert capsys.readouterr() == ("", "")
    assert fig.stat().st_size > 1000 and table.read_text().startswith("controller,")
