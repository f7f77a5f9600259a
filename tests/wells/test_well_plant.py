"""The distributed plant core: the 4-disk plant's shape (held inputs, samples, counters)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_common.errors import ParameterError
from drillstring_control.registry import ControllerSpec
from drillstring_control.softspeed import SoftSpeedController
from drillstring_sim.physics.model import SLIP_POS, STICK
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import controller_drive, measurement, run_well, torque_cycles

WELLS = Path(__file__).resolve().parents[2] / "config" / "wells"


@pytest.fixture(scope="module")
def cfg():
    return replace(load_well(WELLS / "aarsnes_shor_well_b.yaml"), cell_time=4e-3)


def test_sample_at_rest(cfg):
    core = DistributedPlantCore(cfg)
    s = core.sample()
    assert s.joint_names == ("top_drive", "torque_sub", "pipe_1000m", "bha_top", "bit")
    assert s.position == (0.0,) * 5 and s.velocity == (0.0,) * 5
    assert s.surface_torque == 0.0 and s.bit_torque == 0.0 and s.mode == STICK


def test_surface_torque_is_the_first_element(cfg):
    core = DistributedPlantCore(cfg)
    core.set_torque(15000.0)
    core.advance(2.0)
    phi = core.stepper.phi
    s = core.sample()
    assert s.surface_torque == pytest.approx(core.mesh.stiffness[0] * (phi[0] - phi[1]))
    assert s.drive_torque == 15000.0
    # probes interpolate the chain linearly along depth
    i = int(np.searchsorted(core.mesh.node_depth, 1000.0)) - 1
    d0, d1 = core.mesh.node_depth[i], core.mesh.node_depth[i + 1]
    w = (1000.0 - d0) / (d1 - d0)
    assert s.velocity[2] == pytest.approx((1 - w) * core.stepper.omega[i]
                                          + w * core.stepper.omega[i + 1])
    # effort: drive torque, the pipe's torque in the element holding each probe (the one
    # below for torque_sub at 0 m and for bha_top, which sits on the node at the pipe/BHA
    # boundary), rock torque
    k = core.mesh.stiffness
    j = int(np.flatnonzero(np.isclose(core.mesh.node_depth, 2240.92))[0])
    assert s.effort == (15000.0, k[0] * (phi[0] - phi[1]), k[i] * (phi[i] - phi[i + 1]),
                        k[j] * (phi[j] - phi[j + 1]), s.bit_torque)
    # the torque sub reads the surface torque float for float (what the controller node
    # takes from joint_states is what the offline measurement holds)
    assert s.effort[1] == s.surface_torque == core.measurement().surface_torque


def test_bit_on_bottom_reports_the_rock_torque(cfg):
    core = DistributedPlantCore(replace(cfg, wob=60e3))
    core.set_torque(30e3)
    core.advance(20.0)
    s = core.sample()
    bit = cfg.string.bit
    if s.mode == SLIP_POS:
        mu = bit.friction.mu_dynamic + (bit.friction.mu_static - bit.friction.mu_dynamic) * (
            math.exp(-bit.friction.stribeck_decay * abs(core.stepper.omega[-1])))
        assert s.bit_torque == pytest.approx(mu * 60e3 * bit.radius, rel=1e-9)
    else:
        assert abs(s.bit_torque) <= bit.static_torque(60e3) * (1 + 1e-12)
    core.set_wob(0.0)
    assert core.sample().bit_torque == 0.0


@pytest.mark.parametrize("call, needle", [
    (lambda c: c.set_torque(math.nan), "drive_torque"),
    (lambda c: c.set_wob(-1.0), "wob"),
    (lambda c: c.advance(-1.0), "before the plant's time"),
])
def test_bad_inputs_rejected(cfg, call, needle):
    core = DistributedPlantCore(cfg)
    with pytest.raises(ParameterError, match=needle):
        call(core)


def test_profile_and_counters(cfg):
    core = DistributedPlantCore(cfg)
    core.set_torque(10e3)
    core.advance(1.0)
    p = core.profile()
    assert p.depth.shape == p.speed.shape == (core.mesh.n_nodes,)
    assert p.torque.shape == (core.mesh.cells,)
    assert p.torque[0] == pytest.approx(core.sample().surface_torque)
    c = core.counters()
    assert c["n_steps"] == 1000 and c["n_substeps"] == 1000 * core.mesh.substeps(1e-3)


def test_run_well_records_the_held_command(cfg):
    core = DistributedPlantCore(cfg)
    law = SoftSpeedController(kp=1000.0, ki=3000.0, vd=5.0, u0=8000.0)
    r = run_well(core, controller_drive(law, 0.01), 3.0, 0.01, profile_period=0.5)
    assert r.t.shape == (301,) and r.velocity.shape == (301, 5)
    assert r.drive_torque[0] == pytest.approx(1000.0 * 5.0 + 8000.0)  # P e + I (= u0)
    assert r.profile_speed.shape == (7, core.mesh.n_nodes)
    m = measurement(core.sample())
    assert m.table_speed == core.sample().velocity[0] and m.surface_torque == r.surface_torque[-1]


def test_hand_over_is_bumpless(cfg):
    # a constant start law (u0) until t_on, then SoftSpeed (start_law, registry.build)
    law = ControllerSpec.from_params({"controller": "softspeed", "start_law": "constant",
                                      "u0": 12345.0, "vd": 5.0, "t_on": 1.0,
                                      "softspeed.kp": 1000.0, "softspeed.ki": 3000.0}).build()
    drive = controller_drive(law, 0.01)
    core = DistributedPlantCore(cfg)
    r = run_well(core, drive, 1.5, 0.01)
    k = int(np.argmax(r.t >= 1.0))
    # the law takes over from the drive's torque plus its own P term
    assert r.drive_torque[k - 1] == 12345.0
    e = 5.0 - r.velocity[k, 0]
    assert r.drive_torque[k] == pytest.approx(12345.0 + 1000.0 * e)


def test_torque_cycles_hysteresis():
    t = np.linspace(0, 30, 3001)
    y = 15 + 9 * np.sin(2 * np.pi * t / 10) + 1.5 * np.sin(2 * np.pi * t * 3)
    maxima, minima = torque_cycles(t, y, 18.0, 10.0)
    assert len(maxima) == 3 and len(minima) >= 2
    assert all(20 < v < 26 for _, v in maxima) and all(4 < v < 9 for _, v in minima)
    with pytest.raises(ParameterError):
        torque_cycles(t, y, 10.0, 18.0)
