"""The observer node's core without DDS: joint_states in, the offline observer's estimates out.

The plant is Well B on a coarse grid (one element per 4 ms of wave travel: 220 elements)
with a torque sub (a probe at 0 m), 15 s on bottom at 60 kN under MAIN.m's stiff speed
loop at 100 rpm: the bit stick-slips. Two paths: the core fed the plant's joint_states
(names, velocities, efforts) against :class:`BitSpeedObserver` fed the top-drive speed and
the surface torque directly.
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_common.errors import ParameterError
from drillstring_sim.nodes._observer_core import RESTART_S, ObserverCore
from drillstring_sim.wells.anchor import main_speed_loop
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.observer import BitSpeedObserver
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import controller_drive

WELL = Path(__file__).resolve().parents[2] / "config" / "wells" / "aarsnes_shor_well_b.yaml"
WOB, CELL_TIME = 60e3, 4e-3


def torque_sub_well():
    """Well B (its probe at 0 m is named ``torque_sub``) on the coarse grid."""
    cfg = load_well(WELL)
    assert ("torque_sub", 0.0) in cfg.string.probes
    return replace(cfg, cell_time=CELL_TIME)


def plant_samples(n: int) -> list:
    """The plant's first ``n`` samples, 10 ms apart, under the stiff loop at 100 rpm."""
    core = DistributedPlantCore(replace(torque_sub_well(), wob=WOB))
    drive = controller_drive(main_speed_loop(10.471975511965976), 0.01)
    out = []
    for k in range(n):
        s = core.sample()
        out.append(s)
        core.set_torque(drive(s.t, s))
        core.advance((k + 1) * 0.01)
    return out


@pytest.fixture(scope="module")
def samples():
    return plant_samples(1501)


def observer(wob: float = WOB) -> BitSpeedObserver:
    return BitSpeedObserver(torque_sub_well().string, cell_time=CELL_TIME, wob=wob)


def test_the_torque_sub_reads_the_surface_torque(samples):
    names = samples[0].joint_names
    assert names == ("top_drive", "torque_sub", "pipe_1000m", "bha_top", "bit")
    for s in samples[::50]:
        assert s.effort[1] == s.surface_torque
        assert s.effort[0] == s.drive_torque and s.effort[-1] == s.bit_torque
    assert max(abs(s.surface_torque) for s in samples) > 10e3  # the string is loaded
    assert sum(s.mode == 0 for s in samples[500:]) > 50        # and the bit sticks


def test_core_gives_the_offline_observers_estimates(samples):
    core, direct = ObserverCore(observer()), observer()
    got, want = [], []
    for s in samples:
        got.append(core.on_joint_state(s.t, s.joint_names, s.velocity, s.effort))
        want.append(direct.update(s.t, s.velocity[0], s.surface_torque))
    assert got == want  # same floats: the core adds nothing but the unpacking
    assert core.counts["estimates"] == len(samples) and core.counts["rejected_joint_states"] == 0
    # and the estimate is the bit's, not the surface's: it sees the stick phases
    est = np.array([e.bit_speed for e in got[500:]])
    bit = np.array([s.bit_speed for s in samples[500:]])
    top = np.array([s.velocity[0] for s in samples[500:]])
    assert np.sqrt(np.mean((est - bit) ** 2)) < 0.2 * np.sqrt(np.mean((top - bit) ** 2))


def _feed(core, samples):
    for s in samples:
        core.on_joint_state(s.t, s.joint_names, s.velocity, s.effort)


@pytest.mark.parametrize("change, needle", [
    (lambda s: (s.joint_names[:1] + s.joint_names[2:], s.velocity[:1] + s.velocity[2:],
                s.effort[:1] + s.effort[2:]), "need joints 'top_drive'.*'torque_sub'"),
    (lambda s: (s.joint_names, s.velocity, s.effort[:1]), "5 velocities and 1 efforts"),
    (lambda s: (s.joint_names, (math.nan, *s.velocity[1:]), s.effort), "surface_speed"),
    (lambda s: (s.joint_names, s.velocity, (0.0, math.inf, *s.effort[2:])), "surface_torque"),
])
def test_bad_samples_rejected_logged_once_last_estimate_kept(samples, change, needle):
    core = ObserverCore(observer())
    _feed(core, samples[:10])
    last = core.last
    for s in samples[10:13]:  # a run of three bad samples: one warning
        assert core.on_joint_state(s.t, *change(s)) is None
    assert core.last is last and core.counts["rejected_joint_states"] == 3
    logs = core.drain_logs()
    assert len(logs) == 1 and logs[0][0] == logging.WARNING
    assert re.search(needle, logs[0][1]), logs
    s = samples[13]
    assert core.on_joint_state(s.t, s.joint_names, s.velocity, s.effort) is not None
    assert core.drain_logs() == [(logging.INFO, "joint_states valid again")]


def test_stamps_going_back(samples):
    core = ObserverCore(observer())
    _feed(core, samples[:300])   # to 2.99 s
    s = samples[250]             # 0.5 s back: a stale sample, rejected
    assert 2.99 - s.t < RESTART_S
    assert core.on_joint_state(s.t, s.joint_names, s.velocity, s.effort) is None
    assert "before the observer's time" in core.drain_logs()[0][1]
    s = samples[0]               # 2.99 s back: a new run (a looping replay) restarts it
    e = core.on_joint_state(s.t, s.joint_names, s.velocity, s.effort)
    assert e is not None and e.t == 0.0 and core.counts["restarts"] == 1
    assert e == observer().update(0.0, s.velocity[0], s.surface_torque)
    assert core.on_joint_state(math.nan, s.joint_names, s.velocity, s.effort) is None
    assert "joint_states stamp = nan" in core.drain_logs()[-1][1]


def test_wob_setpoints(samples):
    core = ObserverCore(observer(wob=0.0))
    assert core.on_wob(20e3) and core.observer.wob == 20e3
    assert not core.on_wob(-1.0) and not core.on_wob(math.nan)
    assert core.observer.wob == 20e3  # the last valid one kept
    assert core.counts["wob_messages"] == 3 and core.counts["rejected_wob"] == 2
    assert all("keeping 20000 N" in text for _, text in core.drain_logs())


def test_bad_configuration_rejected():
    with pytest.raises(ParameterError, match="torque_joint"):
        ObserverCore(observer(), torque_joint="")
    with pytest.raises(ParameterError, match="BitSpeedObserver"):
        ObserverCore(object())
