"""speed_loop (MAIN.m's start-up PI) against its recurrence by hand; start_law's hand-over."""

from __future__ import annotations

import math

import pytest

from drillstring_common.errors import ConfigError
from drillstring_common.measurement import Measurement
from drillstring_control import registry
from drillstring_control.handover import HandOver
from drillstring_control.registry import ControllerSpec
from drillstring_control.speedloop import SpeedLoopController


def m(w: float) -> Measurement:
    return Measurement(0.0, 0.0, w, 0.0)


def test_speed_loop_is_mains_recurrence():
    law = SpeedLoopController(kp=2.0, ki=10.0, lag=0.5, period=0.1, vd=4.0, u0=1.0)
    # r_0 = 1 + (4 - 1) 0.1 / 0.5 = 1.6; e_0 = 1.6 - 1 = 0.6; u_0 = 2 (0.6) + 0 + 1 = 2.2
    assert law.update(0.0, 0.0, m(1.0)) == pytest.approx(2.2)
    # dt == 0: the same sample again, no step
    assert law.update(0.0, 0.0, m(1.0)) == pytest.approx(2.2)
    # r_1 = 1.6 + 2.4 · 0.2 = 2.08; I_1 = 0.1 · 0.6 = 0.06; e_1 = 2.08 - 1.5 = 0.58
    # u_1 = 2 (0.58) + 10 (0.06) + 1 = 2.76 (the step is the period, whatever dt says)
    assert law.update(0.1, 0.1000000001, m(1.5)) == pytest.approx(2.76)
    assert law.command(0.1, m(1.5)) == pytest.approx(2.76)
    # before t_on: u0; reset starts the ramp again from the measured speed
    late = SpeedLoopController(vd=4.0, u0=7.0, t_on=1.0)
    assert late.update(0.5, 0.0, m(0.0)) == 7.0
    law.reset()
    assert law.update(0.0, 0.0, m(1.0)) == pytest.approx(2.2)


def test_speed_loop_from_rest_gives_mains_first_torque():
    law = registry.build({"controller": "speed_loop", "vd": 40 / 60 * 2 * math.pi, "u0": 0.0})
    assert law.update(0.0, 0.0, m(0.0)) == pytest.approx(1591.7402778188283, rel=1e-12)


def test_speed_loop_saturates_without_winding_up():
    law = SpeedLoopController(kp=1.0, ki=100.0, lag=0.01, period=0.01, vd=10.0, u0=0.0,
                              torque_limit=5.0)
    us = [law.update(0.01 * k, 0.01 if k else 0.0, m(0.0)) for k in range(50)]
    assert max(us) == 5.0 and law.integral == 0.0  # every step would push further out


def test_bad_speed_loop_values_are_named():
    with pytest.raises(ConfigError, match="lag = 0.0"):
        ControllerSpec.from_params({"controller": "speed_loop", "speed_loop.lag": 0.0})


SOFT = {"controller": "softspeed", "start_law": "speed_loop", "u0": 0.0, "vd": 3.0,
        "t_on": 0.2, "softspeed.kp": 100.0, "softspeed.ki": 50.0, "speed_loop.kp": 500.0,
        "speed_loop.ki": 0.0}


def test_start_law_hands_over_bumplessly_at_t_on():
    law = registry.build(SOFT)
    assert isinstance(law, HandOver) and law.name == "softspeed" and law.reference == 3.0
    assert ControllerSpec.from_params(SOFT).t_on == 0.2
    start = SpeedLoopController(kp=500.0, ki=0.0, vd=3.0, u0=0.0)
    for k in range(2):  # the start law, as it would run alone
        assert law.update(0.1 * k, 0.1 * (k > 0), m(0.5)) == start.update(0.1 * k, 0.1 * (k > 0), m(0.5))
    last = start.command(0.1, m(0.5))
    # SoftSpeed's integral starts at the start law's last torque: u = P e + last
    assert law.update(0.2, 0.1, m(0.7)) == pytest.approx(100.0 * (3.0 - 0.7) + last)
    assert registry.build(registry.to_params(law)) == registry.build(SOFT)


def test_enable_switches_the_hand_over():
    law = registry.build({**SOFT, "t_on": math.inf})  # as the lockstep rig runs it
    u_start = law.update(0.0, 0.0, m(0.5))
    law.force = True  # controller/enable true: hand over now
    assert law.update(0.1, 0.1, m(0.5)) == pytest.approx(100.0 * 2.5 + u_start)
    law.force = False  # false: open loop, u0
    assert law.update(0.2, 0.1, m(0.5)) == 0.0


def test_a_law_without_t_on_cannot_take_over():
    with pytest.raises(ConfigError, match="'constant' has none"):
        registry.build({"controller": "constant", "start_law": "speed_loop"})
    with pytest.raises(ConfigError, match="start_law = 'pi'"):
        registry.build({"start_law": "pi"})
