"""The registry: every law builds from parameters and turns back into them; scenarios are data."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_common.errors import ConfigError
from drillstring_control import registry
from drillstring_control.actuator import Actuated
from drillstring_control.registry import ControllerSpec
from drillstring_sim.scenario import load_scenario, scenario_from_mapping
from drillstring_sim.simulate import simulate

LAWS = list(registry.LAWS)


def test_every_parameter_has_one_default_and_a_unit():
    names = [q.name for q in registry.PARAMETERS]
    assert len(names) == len(set(names))  # declared once
    for q in registry.PARAMETERS:
        assert "(" in q.description and q.description.endswith(")"), q.name
    # a law's own parameters are under its name, and the defaults are the laws' own
    for name, cls in registry.LAWS.items():
        assert all(q.name.startswith(name + ".") for q in cls.own)
        law = cls.from_params(registry.DEFAULTS)
        assert law == cls(), name  # the dataclass defaults are the parameter defaults


positive = st.floats(1e-3, 1e4, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(law=st.sampled_from(LAWS), data=st.data())
def test_from_params_and_to_params_are_inverse(law, data):
    cls = registry.LAWS[law]
    p = {"controller": law}
    for q in (*cls.own, *(s for s in registry.PARAMETERS if s.name in cls.shared)):
        if q.name == "t_on":
            p[q.name] = data.draw(st.one_of(st.just(math.inf), st.floats(-10, 100)))
        elif q.name == "torque_limit":
            p[q.name] = data.draw(st.one_of(st.just(0.0), positive))
        elif q.name in ("vd", "u0"):
            p[q.name] = data.draw(st.floats(-1e4, 1e4))
        else:
            p[q.name] = data.draw(positive)
    ctrl = registry.build(p)
    assert type(ctrl) is cls
    back = registry.to_params(ctrl)
    assert {k: back[k] for k in p} == pytest.approx(p)
    assert registry.build(back) == ctrl


def test_the_drive_wraps_any_law_and_round_trips():
    p = {"controller": "softspeed", "actuator.lag": 0.1, "actuator.slew_rate": 5e4,
         "torque_limit": 9e3}
    ctrl = registry.build(p)
    assert isinstance(ctrl, Actuated) and ctrl.inner.name == "softspeed"
    assert ctrl.reference == 6.0 and ctrl.torque_limit == 9e3
    assert registry.build(registry.to_params(ctrl)) == ctrl


@pytest.mark.parametrize(("params", "match"), [
    ({"controller": "lqr"}, "lqr.*valid: pd, constant, pid"),
    ({"pd.kd": 1.0}, "unknown controller parameter.*pd.kd"),
    ({"vd": "fast"}, "vd = 'fast'"),
    ({"controller": "pid", "pid.ki": -1.0}, "ki = -1.0: must be >= 0"),
    ({"actuator.lag": -1.0}, "actuator.lag = -1.0"),
    ({"torque_limit": -5.0}, "torque_limit = -5.0"),
])
def test_bad_parameters_name_what_is_wrong(params, match):
    with pytest.raises(ConfigError, match=match):
        ControllerSpec.from_params(params, where="here")


def _sampled(law: str, **extra) -> object:
    return scenario_from_mapping({
        "name": f"twice_{law}", "duration": 60.0, "physics_step": 0.01,
        "control_mode": "sampled", "control_period": 0.01,
        "controller": {"controller": law, "t_on": 5.0, **extra},
        "wob_schedule": [[30.0, 20000.0]]})


@pytest.mark.parametrize(("law", "extra"), [*((law, {}) for law in LAWS),
                                            ("pd", {"actuator.lag": 0.05}),
                                            ("pid", {"actuator.delay": 0.02,
                                                     "actuator.slew_rate": 2e4})])
def test_simulate_is_a_pure_function_of_the_scenario(law, extra):
    # a scenario once held the live law: the second run of a pid scenario started from the
    # first run's integral (bit speeds 3.39 rad/s and torques 3331 N·m apart)
    sc = _sampled(law, **extra)
    a, b = simulate(sc), simulate(sc)
    for name in ("position", "velocity", "table_torque", "bit_torque", "mode"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert sc == _sampled(law, **extra)  # and the scenario is unchanged data


def test_control_period_in_continuous_mode_is_refused_not_ignored(tmp_path):
    with pytest.raises(ConfigError, match="control_period = 0.02 has no effect in continuous"):
        scenario_from_mapping({"name": "x", "control_mode": "continuous",
                               "control_period": 0.02})
    done = subprocess.run([sys.executable, "-m", "drillstring_sim.cli.sim", "fig3_pd",
                           "--control-period", "0.02", "--duration", "1"],
                          capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2 and "--control-mode sampled" in done.stderr
    assert load_scenario("fig3_pd").control_mode == "continuous"
