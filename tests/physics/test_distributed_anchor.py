"""The distributed model against the anchor: Aarsnes & Shor (2018) on its own parameter files.

Reference values (drillstring_sim.wells.anchor, with sources): the notebook
``python/main.ipynb`` of Open-Source-Drilling-Community/Aarsnes-and-Shor-Torsional-Model
prints the break-away twist of Well B (cell 5) and stores the start-up's motor torque
(fig20); ``MAIN.m`` defines the break-away torque ``tauMax``. The anchor's string is rebuilt
from its parameter file (:func:`anchor_string`).

Tolerances (stated; justified by :func:`test_grid_convergence`, where halving the cells
and the step together on the exact-step grid, or halving the step alone, changes each
metric by less than its tolerance):

==========================  =========  ==========================================
metric                      tolerance  largest change when halving (measured)
==========================  =========  ==========================================
break-away torque, twist    1e-5       1.2e-8 (closed form, pieces halved)
wind-up torque at rotation  0.5 %      0.02 % (cells halved; error 0.09 %)
break-away rotation         1 %        0 (error 0.5 %, 0.1 rad/s drive)
early motor torque, ≤ 2 s   0.3 %      0.06 %
motor torque at 2.84 s      4 %        2.6 % (step halved: CFL 1 → 0.5)
mean of cycle maxima        2 %        0.4 %
mean of cycle minima        5 %        3.5 %
cycle period                2 %        1.0 %
==========================  =========  ==========================================
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drillstring_sim.physics.distributed import DistributedStepper
from drillstring_sim.physics.distributed_mesh import StringMesh
from drillstring_sim.physics.distributed_statics import break_away, wind_up
from drillstring_sim.wells.anchor import (
    WELL_B,
    WELL_B_CYCLE_MAXIMA,
    WELL_B_CYCLE_MINIMA,
    WELL_B_STARTUP_TORQUE,
    anchor_string,
    startup,
)
from drillstring_sim.wells.config import DistributedPlantConfig, load_well
from drillstring_sim.wells.runs import torque_cycles

WELLS = Path(__file__).resolve().parents[2] / "config" / "wells"
TOL = {"early": 3e-3, "k284": 0.04, "max": 0.02, "min": 0.05, "period": 0.02}


@pytest.fixture(scope="module")
def well_b():
    return load_well(WELLS / "aarsnes_shor_well_b.yaml")


def test_anchor_string_follows_the_parameter_file(well_b):
    # parameters_WellB.m, evaluated independently: component lengths, ODs and IDs
    lc = np.array([48.700, 114.800, 56.700, 38.880])
    od = np.array([0.150473, 0.187322, 0.209550, 0.247280])
    idd = np.array([0.096207, 0.098912, 0.071438, 0.123391])
    ac = np.sum(lc * np.pi * ((od / 2) ** 2 - (idd / 2) ** 2)) / lc.sum()
    jc = np.pi * np.sum(lc * np.pi * (od**4 - idd**4) / 32) / lc.sum()  # the file's extra π
    cro = np.sum(lc * od / 2) / lc.sum()
    pipe, bha = anchor_string(well_b.string).sections
    assert pipe.length == pytest.approx(2270.0) and bha.length == 230.0
    assert bha.area == pytest.approx(ac, rel=1e-12)
    assert bha.polar_moment == pytest.approx(jc, rel=1e-12)
    assert bha.contact_radius == pytest.approx(cro, rel=1e-12)
    # its scheme runs the collars at the pipe's wave speed sqrt(Gp / rho)
    assert bha.wave_speed == pytest.approx(math.sqrt(61e9 / 7850.0), rel=1e-12)
    assert bha.torsional_rigidity == pytest.approx(67e9 * jc, rel=1e-12)


def test_break_away_closed_form_matches_the_anchor(well_b):
    static = anchor_string(well_b.string, dynamic=False)
    torque, twist = break_away(static)
    assert torque == pytest.approx(WELL_B["break_away_torque"].value, rel=1e-5)
    assert twist == pytest.approx(-WELL_B["break_away_rotation"].value, rel=1e-5)
    fine = wind_up(static, max_piece=0.5)
    assert fine.rotation[-1] == pytest.approx(twist, rel=5e-8)
    assert fine.torque[-1] == pytest.approx(torque, rel=5e-8)


@pytest.mark.parametrize("cell_time", [4e-3, 2e-3])
def test_wind_up_simulated_matches_the_closed_form(well_b, cell_time):
    # turn the top drive slowly (0.1 rad/s: below the wall law's 1.5 rad/s threshold, so
    # the sliding parts keep the static level) and read torque against rotation
    static = anchor_string(well_b.string, dynamic=False)
    curve = wind_up(static)
    mesh = StringMesh.at_cell_time(static, cell_time)
    s = DistributedStepper(mesh, max_step=cell_time)
    speed, chunk = 0.1, 0.5
    got = []
    while s.phi[0] < 27.0:
        s.advance(s.t + chunk, 0.0, 0.0, top_speed=(speed, speed))
        got.append((float(s.phi[0]), s.surface_torque, float(s.omega[-1])))
    rot, torque, bit = np.array(got).T
    for theta in (3.0, 8.0, 15.0, 22.0, 26.5):
        want = np.interp(theta, curve.rotation, curve.torque)
        assert np.interp(theta, rot, torque) == pytest.approx(want, rel=5e-3)
    assert np.all(np.abs(bit[rot < 0.95 * curve.rotation[-1]]) < 1e-6)  # bit still held
    # ... and the whole string breaks away at the closed-form rotation
    while s.omega[-1] < 0.5 * speed and s.t < 400.0:
        s.advance(s.t + 0.1, 0.0, 0.0, top_speed=(speed, speed))
    assert s.phi[0] == pytest.approx(curve.rotation[-1], rel=0.01)


def _startup_metrics(cfg: DistributedPlantConfig) -> dict[str, float]:
    r = startup(cfg, 60.0)
    maxima, minima = torque_cycles(r.t, r.drive_torque, 18e3, 10e3)
    times = [t for t, _ in maxima]
    out = {f"k{k}": float(r.drive_torque[k]) for k in WELL_B_STARTUP_TORQUE}
    out["max"] = float(np.mean([v for _, v in maxima[:5]]))
    out["min"] = float(np.mean([v for _, v in minima[:5]]))
    out["period"] = (times[-1] - times[0]) / (len(times) - 1)
    out["torque_mean"] = float(r.drive_torque[r.t > 10.0].mean())
    return out


@pytest.fixture(scope="module")
def metrics(well_b):
    st = anchor_string(well_b.string)
    grids = {
        "2ms": {"cell_time": 2e-3, "physics_step": 2e-3},
        "1ms": {"cell_time": 1e-3, "physics_step": 1e-3},     # the preset resolution
        "0.5ms": {"cell_time": 5e-4, "physics_step": 5e-4},
        "1ms_h/2": {"cell_time": 1e-3, "physics_step": 5e-4},  # step halved alone
    }
    return {k: _startup_metrics(DistributedPlantConfig(st, **kw)) for k, kw in grids.items()}


def _anchor_metrics() -> dict[str, float]:
    out = {f"k{k}": v for k, v in WELL_B_STARTUP_TORQUE.items()}
    out["max"] = float(np.mean([v for _, v in WELL_B_CYCLE_MAXIMA[:5]]))
    out["min"] = float(np.mean([v for _, v in WELL_B_CYCLE_MINIMA[:5]]))
    times = [t for t, _ in WELL_B_CYCLE_MAXIMA]
    out["period"] = (times[-1] - times[0]) / (len(times) - 1)
    return out


def _tol(key: str) -> float:
    if key.startswith("k"):
        return TOL["k284"] if key == "k284" else TOL["early"]
    return TOL[key]


@pytest.mark.parametrize("key", ["k0", "k21", "k50", "k100", "k149", "k200", "k284",
                                 "max", "min", "period"])
def test_startup_matches_the_anchor(metrics, key):
    ours, ref = metrics["1ms"][key], _anchor_metrics()[key]
    assert ours == pytest.approx(ref, rel=_tol(key)), (key, ours, ref)


@pytest.mark.parametrize("fine, coarse", [("1ms", "2ms"), ("0.5ms", "1ms"), ("1ms_h/2", "1ms")])
@pytest.mark.parametrize("key", ["k21", "k100", "k200", "k284", "max", "min", "period"])
def test_grid_convergence(metrics, fine, coarse, key):
    a, b = metrics[fine][key], metrics[coarse][key]
    assert abs(a - b) <= _tol(key) * abs(b), (key, fine, a, coarse, b)


@pytest.mark.parametrize("fine, coarse", [("1ms", "2ms"), ("0.5ms", "1ms"), ("1ms_h/2", "1ms")])
def test_mean_torque_converged(metrics, fine, coarse):
    assert metrics[fine]["torque_mean"] == pytest.approx(metrics[coarse]["torque_mean"],
                                                         rel=0.01)


def test_the_preset_string_is_not_the_anchors(well_b):
    # the preset keeps the file's four BHA components and their true polar moment: a BHA
    # with a third of the anchor's inertia; its off-bottom cycle is much shorter
    ours = _startup_metrics(replace(well_b, cell_time=1e-3))
    assert ours["period"] < 0.85 * _anchor_metrics()["period"]
    assert ours["k200"] == pytest.approx(_anchor_metrics()["k200"], rel=TOL["early"])
