"""pid, softspeed, ztorque and the actuator: arithmetic by hand with explicit time, closed loops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drillstring_common.errors import ConfigError, ParameterError
from drillstring_common.measurement import Measurement, SurfaceMeasurement
from drillstring_control import registry
from drillstring_control.actuator import Actuated
from drillstring_control.pd import PDGains
from drillstring_control.pid import PIDController
from drillstring_control.softspeed import SoftSpeedController
from drillstring_control.ztorque import ZTorqueController
from drillstring_sim.scenario import PRESETS, scenario_from_mapping
from drillstring_sim.simulate import simulate
from drillstring_sim.tuning import pipe_impedance, stick_slip_frequency

M = Measurement(table_angle=2.0, bit_angle=0.5, table_speed=4.0, bit_speed=1.0, surface_torque=100.0)


def test_pid_by_hand():
    c = PIDController(gains=PDGains(500.0, 300.0, 200.0), ki=10.0, t_on=1.0)
    # before t_on: u0, integral untouched
    assert c.update(0.5, 0.01, M) == 3450.0 and c.integral == 0.0
    # PD part as in test_pd_law_by_hand: 750 + 600 + 1000 = 2350; e = 6 − 1 = 5 rad/s
    # t = 1.0, dt = 0.1: I = 0 + 0.1 · 5 = 0.5 rad → + 10 · 0.5 = 5 → 2355
    assert c.update(1.0, 0.1, M) == pytest.approx(2355.0, abs=1e-12)
    # dt = 0: no state change
    assert c.update(1.0, 0.0, M) == pytest.approx(2355.0, abs=1e-12)
    # t = 1.1, dt = 0.1: I = 1.0 → 2360
    assert c.update(1.1, 0.1, M) == pytest.approx(2360.0, abs=1e-12)
    assert c.integral == pytest.approx(1.0)
    assert c.command(5.0, M) == pytest.approx(2360.0)  # command does not advance
    with pytest.raises(ParameterError, match="dt"):
        c.update(1.2, -0.01, M)
    c.reset()
    assert c.integral == 0.0


def test_pid_conditional_integration_by_hand():
    c = PIDController(gains=PDGains(500.0, 300.0, 200.0), ki=10.0, torque_limit=2000.0)
    # unsaturated 2350 + 10·I > 2000 and e = 5 > 0: the step is discarded, I stays 0
    assert c.update(0.0, 0.1, M) == 2000.0
    assert c.integral == 0.0
    # error of the other sign (bit at 8 rad/s: e = −2) winds the integral down even in saturation
    m = M._replace(bit_speed=8.0)  # PD: 750 + 600 + 200·(−2) = 950
    assert c.update(0.1, 0.5, m) == pytest.approx(950.0 + 10.0 * (-1.0))
    assert c.integral == pytest.approx(-1.0)


def test_tuning_rules_by_hand():
    # ζ = sqrt(kp · J1) = sqrt(700 · 2800) = sqrt(1 960 000) = 1400 N·m·s/rad
    assert pipe_impedance() == 1400.0
    # table and bit held: [[kp + kr, −kr], [−kr, kr + kb]] / diag(J1, Jr)
    k = np.array([[1780.0, -1080.0], [-1080.0, 1990.0]]) / np.array([[2800.0], [750.0]])
    assert stick_slip_frequency() == pytest.approx(math.sqrt(min(np.linalg.eigvals(k))), rel=1e-12)
    s = SoftSpeedController()
    assert s.kp == 1400.0
    assert s.ki == pytest.approx(910.0 * stick_slip_frequency() ** 2, rel=1e-6)
    # the laws' defaults are numbers (the laws know no chain): exactly the paper chain's tuning
    from drillstring_control import softspeed, ztorque
    from drillstring_sim.physics.params import paper_chain

    assert softspeed.PIPE_IMPEDANCE == round(pipe_impedance(), 6)
    assert softspeed.TABLE_INERTIA_TIMES_WS2 == round(
        paper_chain().inertia[0] * stick_slip_frequency() ** 2, 6)
    assert ztorque.TWO_OVER_WS == round(2.0 / stick_slip_frequency(), 6)


def test_softspeed_by_hand():
    c = SoftSpeedController(kp=1000.0, ki=200.0, vd=6.0, u0=3000.0, t_on=0.0)
    # first sample on: integral starts at u0 = 3000, no step; P: 1000 · (6 − 4) = 2000 → 5000
    assert c.update(0.0, 0.01, M) == 5000.0
    # dt = 0.5: integral 3000 + 200 · 0.5 · 2 = 3200 → 5200
    assert c.update(0.5, 0.5, M) == 5200.0
    assert c.update(0.5, 0.0, M) == 5200.0  # dt = 0: unchanged


def test_ztorque_by_hand():
    c = ZTorqueController(kp=1000.0, ki=200.0, impedance=50.0, tau_f=1.0, u0=3000.0, t_on=0.0)
    # first sample: T_lp = T = 100 → T_hp = 0, e = 6 − 4 = 2 → 3000 + 2000 = 5000
    assert c.update(0.0, 0.01, M) == 5000.0
    # next: T = 200, dt = ln 2 s → T_lp = 100 + (1 − 1/2)(200 − 100) = 150, T_hp = 50,
    # e = 2 − 50/50 = 1; integral 3000 + 200 · ln2 · 1; u = 1000 · 1 + integral
    m = M._replace(surface_torque=200.0)
    u = c.update(1.0, math.log(2.0), m)
    assert c.t_lp == pytest.approx(150.0, rel=1e-12)
    assert u == pytest.approx(1000.0 + 3000.0 + 200.0 * math.log(2.0), rel=1e-12)


@pytest.mark.parametrize("cls", [SoftSpeedController, ZTorqueController])
def test_surface_laws_cannot_read_bit_states(cls):
    a, b = cls(t_on=0.0), cls(t_on=0.0)
    m1 = M
    m2 = M._replace(bit_angle=math.nan, bit_speed=math.nan)  # bit side garbage
    for k in range(5):
        assert a.update(0.01 * k, 0.01, m1) == b.update(0.01 * k, 0.01, m2)
    # the law is only ever given the surface view, which has no bit fields
    s = SurfaceMeasurement.of(M)
    assert not hasattr(s, "bit_speed") and not hasattr(s, "bit_angle")
    with pytest.raises(AttributeError):
        s.bit_speed  # noqa: B018


def test_actuator_by_hand():
    from drillstring_control import ConstantTorque

    # slew 1000 N·m/s, dt 0.1 → at most 100 N·m per update; first command is taken as is
    a = Actuated(ConstantTorque(1000.0), slew_rate=1000.0)
    assert a.update(0.0, 0.1, M) == 1000.0
    a.inner = ConstantTorque(2000.0)
    assert a.update(0.1, 0.1, M) == 1100.0
    assert a.update(0.2, 0.1, M) == 1200.0
    # lag τ = 1 s, dt = ln 2: half-way each update; limit 1500 clips the 2000 command first
    b = Actuated(ConstantTorque(0.0), lag=1.0, torque_limit=1500.0)
    assert b.update(0.0, 0.01, M) == 0.0
    b.inner = ConstantTorque(2000.0)
    assert b.update(1.0, math.log(2.0), M) == pytest.approx(750.0)
    assert b.update(2.0, math.log(2.0), M) == pytest.approx(1125.0)
    # delay 0.2 s at dt 0.1: the law sees the measurement of two updates ago
    seen = []

    class Spy(ConstantTorque):
        def command(self, t, m):
            seen.append(m.table_speed)
            return 0.0

    d = Actuated(Spy(0.0), delay=0.2)
    for k in range(5):
        d.update(0.1 * k, 0.1, M._replace(table_speed=float(k)))
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0]


def test_params_build_every_law_and_actuator():
    for name in ("pd", "pid", "softspeed", "ztorque", "constant"):
        assert registry.build({"controller": name}).name == name
    a = registry.build({"controller": "pid", "actuator.lag": 0.1, "torque_limit": 9e3})
    assert isinstance(a, Actuated) and a.lag == 0.1 and a.torque_limit == 9e3 and a.reference == 6.0
    with pytest.raises(ConfigError, match="lag"):
        registry.build({"actuator.lag": -1.0})
    with pytest.raises(ConfigError, match="pid.kd"):
        registry.build({"pid.kd": 1.0})
    with pytest.raises(ConfigError, match="sampled"):
        scenario_from_mapping({"name": "x", "controller": {"controller": "pid"}})


def _run(name: str, preset: str = "fig5_wob_steps", **ctrl):
    doc = dict(PRESETS[preset])
    doc["controller"] = {"controller": name, "t_on": 33.0, **ctrl}
    doc["control_mode"] = "sampled"
    doc["control_period"] = 0.01
    return simulate(scenario_from_mapping(doc))


def _window(r, t_end, span=5.0):
    return r.bit_speed[(r.t >= t_end - span) & (r.t < t_end)]


def test_pid_reaches_vd_at_30_20_10_kN():
    r = _run("pid")
    for t_end in (200.0, 350.0, 500.0):  # the ends of the 30, 20 and 10 kN steps
        w = _window(r, t_end)
        assert np.max(np.abs(w - 6.0)) < 1e-3, (t_end, np.max(np.abs(w - 6.0)))


def test_pid_antiwindup_saturated_start_recovers_without_overshoot():
    # From rest with the law on at t = 0 and a drive limit of 5.5 kN·m (the steady torque is
    # ~4.97 kN·m): the output saturates for ~8 s. Bound: the bit never exceeds vd by more
    # than 1 % (measured: it never exceeds vd at all) and settles within 1e-3 by 150 s.
    r = _run("pid", "fig3_pd", t_on=0.0, torque_limit=5500.0)
    assert np.any(np.abs(r.table_torque) >= 5500.0 - 1e-9)
    assert r.bit_speed.max() <= 6.0 * 1.01
    assert np.max(np.abs(r.bit_speed[r.t >= 150.0] - 6.0)) < 1e-3


@pytest.mark.parametrize("name", ["softspeed", "ztorque"])
def test_surface_laws_closed_loop_on_paper_preset(name):
    r = _run(name)
    for t_end in (200.0, 350.0, 500.0):
        w = _window(r, t_end)
        assert np.max(np.abs(w - 6.0)) < 1e-3  # table speed PI: the bit follows to vd
        assert np.ptp(w) < 1e-3  # no stick-slip left at the end of each step
