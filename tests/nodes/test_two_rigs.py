"""Two rigs in /rig1 and /rig2 on one DDS domain run side by side without crosstalk.

Each rig's plant, controller and launcher are remapped into its own namespace (the launcher
passes ``-r __ns:=`` to its nodes). The rigs run different scenarios in lockstep at the same
time; if a command, an ack or a WOB of one rig reached the other, its lockstep run would
stop matching the offline simulation of its own scenario, number for number.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests.nodes.test_rig_lockstep import assert_same, offline

pytestmark = [pytest.mark.dds, pytest.mark.timeout(150)]

RIG1 = """\
name: rig1
duration: 6.0
physics_step: 0.01
controller: {controller: pd, u0: 3450.0, t_on: 1.0}
"""
RIG2 = """\
name: rig2
duration: 6.0
physics_step: 0.01
plant: {wob: 15000.0}
controller: {controller: pd, u0: 2000.0, t_on: 2.0}
wob_schedule: [[4.0, 25000.0]]
"""


def test_two_namespaced_rigs_do_not_cross_talk(h, tmp_path):
    env = h.node_env(h.new_domain())  # one domain for both rigs
    procs = {}
    for ns, text in (("/rig1", RIG1), ("/rig2", RIG2)):
        scen = tmp_path / f"{ns[1:]}.yaml"
        scen.write_text(text)
        procs[ns] = (scen, subprocess.Popen(
            [sys.executable, "-m", "drillstring_sim.nodes.rig", str(scen), "--namespace", ns,
             "--save-result", str(tmp_path / f"{ns[1:]}.npz"), "-q"],
            env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ))
    for ns, (scen, p) in procs.items():
        out, err = p.communicate(timeout=140)
        assert p.returncode == 0, f"{ns}: {out}{err}"
    for ns, (scen, _) in procs.items():
        live = dict(np.load(tmp_path / f"{ns[1:]}.npz"))
        assert_same(live, offline(str(scen)))
    # The two runs really differ (so equality above is not trivially shared data).
    a, b = (dict(np.load(tmp_path / f"{n}.npz")) for n in ("rig1", "rig2"))
    assert not np.array_equal(a["commands"], b["commands"])
