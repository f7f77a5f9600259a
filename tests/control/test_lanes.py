"""Controllers for lanes: ``ControllerSpec.build_lanes`` builds one fresh law with a desired
speed per lane, and its outputs equal one controller per lane, float for float."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drillstring_common.errors import ConfigError, ParameterError
from drillstring_common.measurement import Measurement
from drillstring_control import registry
from drillstring_control.actuator import Actuated
from drillstring_control.registry import ControllerSpec

ACTUATOR = {"torque_limit": 7000.0, "actuator.slew_rate": 40000.0, "actuator.lag": 0.05,
            "actuator.delay": 0.03}
#: Every registered law at its defaults (a new law is checked too), and variants.
LAWS = {
    **{name: {"controller": name} for name in registry.LAWS},
    "pd, torque limit": {"controller": "pd", "torque_limit": 5000.0},
    "pid, torque limit": {"controller": "pid", "torque_limit": 6000.0},
    "constant, u0": {"controller": "constant", "u0": 2500.0},
    "softspeed, t_on": {"controller": "softspeed", "t_on": 0.5},
    "pd, actuator": {"controller": "pd", **ACTUATOR},
    "pid, actuator": {"controller": "pid", **ACTUATOR},
    "ztorque, actuator": {"controller": "ztorque", **ACTUATOR},
}
VD = np.array([1.0, 4.5, 6.0, 9.0, 12.0])


def measurements(k: int, lanes: int) -> Measurement:
    """A measurement per lane at control period k (deterministic, lane-dependent)."""
    i = np.arange(lanes)
    tk = 0.01 * k
    return Measurement(
        table_angle=tk * (4.0 + i) + 0.3 * np.sin(tk + i),
        bit_angle=tk * (4.0 + i) - 0.2 * np.cos(0.7 * tk * (i + 1)),
        table_speed=4.0 + i + 0.5 * np.sin(3.0 * tk + i),
        bit_speed=np.maximum(0.0, 4.0 + i + 3.0 * np.sin(1.3 * tk * (i + 1))),
        surface_torque=3000.0 + 800.0 * np.sin(2.0 * tk + 0.5 * i),
    )


def lane(m: Measurement, i: int) -> Measurement:
    return Measurement(*(float(f[i]) for f in m))


@pytest.mark.parametrize("name", sorted(LAWS))
def test_lanes_law_equals_one_law_per_lane(name):
    spec = ControllerSpec.from_params(LAWS[name])
    lanes = spec.build_lanes(VD)
    singles = [spec.with_values({"vd": float(v)}).build() for v in VD]
    assert type(lanes) is type(singles[0])
    for k in range(400):
        m = measurements(k, VD.size)
        u = np.broadcast_to(np.asarray(lanes.update(0.01 * k, 0.01, m), dtype=float), VD.shape)
        want = [c.update(0.01 * k, 0.01, lane(m, i)) for i, c in enumerate(singles)]
        assert u.tolist() == want, k
    if spec.reference is not None:
        assert len(set(u.tolist())) > 1  # the lanes' desired speeds do matter
        law = lanes.inner if isinstance(lanes, Actuated) else lanes
        assert law.reference.tolist() == VD.tolist()


@pytest.mark.parametrize("name", ["pid, torque limit", "ztorque, actuator"])
def test_build_lanes_starts_fresh(name):
    """Each call is a new law in its initial state: one that has run changes nothing."""
    spec = ControllerSpec.from_params(LAWS[name])
    used = spec.build_lanes(VD)
    for k in range(300):
        used.update(0.01 * k, 0.01, measurements(k, VD.size))
    fresh, new = spec.build_lanes(VD), spec.build_lanes(VD.copy())
    for k in range(50):
        m = measurements(k, VD.size)
        assert fresh.update(0.01 * k, 0.01, m).tolist() == new.update(0.01 * k, 0.01, m).tolist()


@pytest.mark.parametrize(
    "vd, needle",
    [
        (np.array([[1.0, 2.0]]), "shape"),
        (np.array([], dtype=float), "not empty"),
        (np.array([1.0, math.nan]), "finite"),
        (np.array(["a", "b"]), "dtype"),
        ([1.0, 2.0], "numpy array"),
        (6.0, "numpy array"),
    ],
)
def test_lane_speeds_are_checked(vd, needle):
    spec = ControllerSpec.from_params({"controller": "pid"})
    with pytest.raises(ConfigError, match=needle):
        spec.build_lanes(vd)


def test_a_spec_holds_one_desired_speed():
    """Lanes are a build of a spec, never its data (a spec is compared, hashed, saved)."""
    spec = ControllerSpec.from_params({"controller": "pd"})
    with pytest.raises(ConfigError, match="build_lanes"):
        spec.with_values({"vd": VD})
    with pytest.raises(ConfigError, match="vd"):
        ControllerSpec.from_params({"controller": "pd", "vd": [1.0, 2.0]})
    with pytest.raises(ParameterError, match="one vd per lane"):
        ControllerSpec.of(spec.build_lanes(VD))
