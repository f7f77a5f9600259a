"""``drillstring-rig --foxglove --console`` starts both live views beside the nodes and stops
them with the run."""

import random
import re
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.timeout(120)]
# this module's own ROS domain id (the range given for this work: 170-189)
DOMAIN = random.SystemRandom().randint(180, 184)


def test_rig_starts_and_stops_the_live_views(h, tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "drillstring_sim.nodes.rig", "fig3_pd", "--duration", "1",
         "--foxglove", "--foxglove-port", "0", "--console", "--console-port", "0", "-q"],
        env=h.node_env(DOMAIN), cwd=tmp_path, capture_output=True, text=True, timeout=100,
        check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert re.search(r"^ready ws://127\.0\.0\.1:\d+$", done.stdout, re.MULTILINE), done.stdout
    assert re.search(r"^ready http://127\.0\.0\.1:\d+/$", done.stdout, re.MULTILINE), done.stdout
    forwarded = re.search(r"\[drillstring\.drillstring_foxglove\]: stopped: (\d+) samples",
                          done.stderr)
    assert forwarded and int(forwarded.group(1)) > 100, done.stderr[-3000:]
    assert "101 of 101 samples" in done.stderr  # lockstep undisturbed by the views
