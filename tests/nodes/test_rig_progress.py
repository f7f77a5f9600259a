"""drillstring-rig on a terminal: a progress bar in sim time, and none of it with -q.

The rig runs on a pseudo-terminal (``pty``) as from a shell. While the bar is up, the
launcher's log lines and its nodes' output are written above it; a line that ran into the
bar would stay on screen with a piece of bar in it. (Off a terminal there is no bar:
tests/nodes/test_interrupt.py checks the rig's output there.)
"""

from __future__ import annotations

import re
import sys

import pytest
from pty_run import run_on_pty, screen

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]

RIG = [sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd", "--backend", "dds"]
BAR = re.compile(r"fig3_pd \(lockstep\):\s+\d+%\|.*\| t = [\d.]+/(\d+) s \[.*x real time\]")


def test_on_a_terminal_the_rig_shows_sim_time_and_leaves_its_usual_output(h, tmp_path):
    rc, raw = run_on_pty([*RIG, "--duration", "20", "-o", "run.mcap"],
                         env=h.node_env(h.new_domain()), cwd=tmp_path, timeout=100)
    assert rc == 0, raw
    bars = BAR.findall(raw)
    assert bars and set(bars) == {"20"}, raw
    shown = screen(raw)
    assert not any("%|" in line for line in shown), "\n".join(shown)  # erased, never run into
    assert any(re.match(r"\[INFO\] .*drillstring_plant\]: stopped at t = 20\.000 s", line)
               for line in shown), "\n".join(shown)
    assert any(re.search(r"2001 of 2001 samples; stepping", line) for line in shown)
    # the summary, as off a terminal
    table = shown[shown.index("fig3_pd: 20 s, lockstep mode (metrics from run.mcap)"):]
    assert table[1].startswith("quantity") and table[-1] == "bag: run.mcap"


def test_quiet_rig_draws_no_bar_on_a_terminal(h, tmp_path):
    rc, raw = run_on_pty([*RIG, "--duration", "10", "-q"], env=h.node_env(h.new_domain()),
                         cwd=tmp_path, timeout=100)
    assert rc == 0, raw
    assert "1001 of 1001 samples" in raw and "%|" not in raw and "x real time" not in raw
