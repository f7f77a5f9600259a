"""Controller arithmetic, worked by hand, with explicit time."""

from __future__ import annotations

import math

import pytest

from drillstring_common.errors import ParameterError, UnknownNameError
from drillstring_common.measurement import Measurement
from drillstring_control import ConstantTorque, PDController, PDGains, registry


def test_pd_law_by_hand():
    # twist φt − φb = 2.0 − 0.5 = 1.5 rad → k1 term 500 · 1.5 = 750
    # table error vd − ωt = 6 − 4 = 2 rad/s → k2 term 300 · 2 = 600
    # bit error vd − ωb = 6 − 1 = 5 rad/s → k3 term 200 · 5 = 1000
    # u = 750 + 600 + 1000 = 2350 N·m
    c = PDController(t_on=33.0)
    m = Measurement(table_angle=2.0, bit_angle=0.5, table_speed=4.0, bit_speed=1.0)
    assert c.command(40.0, m) == 2350.0
    assert c.command(33.0, m) == 2350.0  # on from t_on inclusive
    assert c.command(32.99, m) == 3450.0  # u0 before


def test_pd_saturation_by_hand():
    c = PDController(t_on=0.0, torque_limit=2000.0)
    m = Measurement(2.0, 0.5, 4.0, 1.0)  # unsaturated 2350 (above)
    assert c.command(1.0, m) == 2000.0
    m_neg = Measurement(0.0, 10.0, 6.0, 6.0)  # 500 · (−10) = −5000
    assert c.command(1.0, m_neg) == -2000.0


def test_on_interval_keeps_branch_up_to_switch():
    c = PDController(t_on=33.0)
    m = Measurement(2.0, 0.5, 4.0, 1.0)
    before = c.on_interval(32.99)
    assert before(33.0, m) == 3450.0  # end-of-interval stage still sees u0
    assert c.on_interval(33.0)(33.0, m) == 2350.0
    assert c.breakpoints() == (33.0,)
    assert PDController(t_on=math.inf).breakpoints() == ()


def test_update_dt_semantics():
    c = PDController()
    m = Measurement(0.0, 0.0, 6.0, 6.0)
    assert c.update(1.0, 0.0, m) == c.command(1.0, m)  # dt == 0: recompute, no state
    with pytest.raises(ParameterError, match="dt"):
        c.update(1.0, -0.01, m)


def test_constant():
    assert ConstantTorque(3450.0).command(123.0, Measurement(0, 0, 0, 0)) == 3450.0


@pytest.mark.parametrize(
    "kw, needle",
    [({"vd": math.nan}, "vd"), ({"u0": math.inf}, "u0"), ({"t_on": math.nan}, "t_on"),
     ({"torque_limit": -1.0}, "torque_limit"), ({"torque_limit": 0.0}, "torque_limit")],
)
def test_pd_rejects_bad_values(kw, needle):
    with pytest.raises(ParameterError, match=needle):
        PDController(**kw)


def test_gains_rejected():
    with pytest.raises(ParameterError, match="k2"):
        PDGains(k2=-1.0)


def test_registry():
    assert registry.law_class("pd") is PDController
    assert list(registry.LAWS) == ["pd", "constant", "pid", "softspeed", "ztorque",
                                   "speed_loop"]
    with pytest.raises(UnknownNameError, match="lqr.*valid: pd, constant"):
        registry.law_class("lqr")