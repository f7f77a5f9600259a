"""The controller node's core with explicit time: the enable switch and bit-exact commands."""

from __future__ import annotations

import math

import pytest

from drillstring_common.measurement import Measurement
from drillstring_control import ConstantTorque, PDController, PDGains
from drillstring_control.nodes._controller_core import (
    STATE_FIELDS,
    ControllerCore,
    measurement_from_joint_state,
)

M = Measurement(table_angle=10.0, bit_angle=9.0, table_speed=5.0, bit_speed=4.0)


def test_pd_law_worked_by_hand_and_the_enable_switch():
    # u = k1 (φt − φb) + k2 (vd − ωt) + k3 (vd − ωb) = 500·1 + 300·1 + 200·2 = 1200 N·m
    c = ControllerCore(PDController(PDGains(500, 300, 200), vd=6.0, u0=3450.0, t_on=math.inf))
    out = c.step(0.0, M)
    assert out.command == 3450.0 and not out.enabled  # t_on = inf: open loop
    c.on_enable(True)
    out = c.step(0.01, M)
    assert out.command == 1200.0 and out.enabled
    assert (out.reference, out.feedback, out.error) == (6.0, 4.0, 2.0)
    assert out.as_array() == [0.01, 6.0, 4.0, 2.0, 1200.0, 1.0]
    c.on_enable(False)
    assert c.step(0.02, M).command == 3450.0
    assert c.counts == {"measurements": 3, "rejected_measurements": 0, "enable_messages": 2,
                        "estimates": 0, "rejected_estimates": 0}
    assert len(STATE_FIELDS) == len(out.as_array())


def test_without_enable_the_law_switches_itself_at_t_on():
    c = ControllerCore(PDController(t_on=1.0))
    assert c.step(0.99, M).command == 3450.0
    out = c.step(1.0, M)
    assert out.command == 1200.0 and out.enabled


@pytest.mark.parametrize("limit", [None, 1000.0])
def test_enable_at_t_on_gives_the_same_floats_as_the_scheduled_law(limit):
    sched = PDController(t_on=0.05, torque_limit=limit)
    live = ControllerCore(PDController(t_on=math.inf, torque_limit=limit))
    for k in range(10):
        t = k * 0.01
        m = Measurement(0.1 * k + 0.3, 0.07 * k, 5.0 + 0.013 * k, 4.0 - 0.37 * k)
        if t >= 0.05 and live.enabled is None:
            live.on_enable(True)
        assert live.step(t, m).command == sched.update(t, 0.01, m)


def test_constant_law_ignores_enable():
    c = ControllerCore(ConstantTorque(u0=3450.0))
    c.on_enable(True)
    out = c.step(0.0, M)
    assert out.command == 3450.0 and math.isnan(out.reference)


def test_rejected_measurement_holds_the_last_command():
    c = ControllerCore(PDController(t_on=0.0))
    first = c.reject(0.0, "broken")
    assert first.command == 3450.0  # u0 before any command
    c.step(0.01, M)
    assert c.reject(0.02, "broken").command == 1200.0
    assert c.counts["rejected_measurements"] == 2
    assert sum("rejected measurement" in t for _, t in c.drain_logs()) == 2  # two incidents


@pytest.mark.parametrize(
    "pos, vel",
    [([1.0], [1.0]), ([1.0, 2.0], [1.0]), ([1.0, math.nan], [0.0, 0.0]), ([0, 0], [math.inf, 0])],
)
def test_bad_joint_states_are_refused(pos, vel):
    with pytest.raises(ValueError):
        measurement_from_joint_state(pos, vel)


def test_measurement_takes_table_first_and_bit_last():
    m = measurement_from_joint_state([1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0])
    assert m == Measurement(1.0, 4.0, 5.0, 8.0)


@pytest.mark.parametrize("law", ["pid", "softspeed", "ztorque"])
def test_stateful_laws_in_the_node_core_reproduce_the_offline_commands(law):
    """The node's core (as `drillstring-controller --controller LAW` builds it from the params
    file) fed the offline run's samples gives the offline commands, float for float: the
    stateful laws advance their state by the stamp difference, as the sampled simulator does."""
    from dataclasses import replace

    from drillstring_common.ros.topics import CONTROLLER_FQN
    from drillstring_control import registry
    from drillstring_sim.scenario import node_values, packaged_params, preset
    from drillstring_sim.simulate import simulate

    params = {**node_values(packaged_params(), CONTROLLER_FQN), "controller": law}
    base = preset("fig3_pd")
    sc = replace(base.with_overrides(duration=40.0, control_mode="sampled"),
                 controller=registry.build(params))
    r = simulate(sc)
    core = ControllerCore(registry.build(params), coupling=(700.0, 150.0))
    got = [
        core.step(float(t), measurement_from_joint_state(p, v, core.coupling)).command
        for t, p, v in zip(r.t, r.position, r.velocity)
    ]
    assert got == list(r.table_torque)
    assert len(set(got)) > 10  # a live law, not a constant


# --- the torque sub and the bit-speed estimate -----------------------------------------------

NAMES = ("top_drive", "torque_sub", "pipe_1000m", "bit")


def test_the_torque_sub_joint_gives_the_surface_torque():
    pos, vel, eff = [1.0, 0.9, 0.5, 0.2], [5.0, 5.1, 5.2, 4.0], [9000.0, 8123.5, 7000.0, 2.0]
    # the joint's effort wins over the coupling model: (700, 150) would give 70 + 15 N·m here
    m = measurement_from_joint_state(pos, vel, (700.0, 150.0), names=NAMES, effort=eff)
    assert m.surface_torque == 8123.5 and (m.table_speed, m.bit_speed) == (5.0, 4.0)
    # without one: the 4-disk chain's model, k (φ0 − φ1) + c (ω0 − ω1)
    m = measurement_from_joint_state(pos, vel, (700.0, 150.0), names=("a", "b", "c", "d"),
                                     effort=eff)
    assert m.surface_torque == pytest.approx(700.0 * 0.1 + 150.0 * -0.1)
    with pytest.raises(ValueError, match="non-finite surface torque"):
        measurement_from_joint_state(pos, vel, names=NAMES, effort=[0.0, math.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="1 efforts: none for joint 'torque_sub'"):
        measurement_from_joint_state(pos, vel, names=NAMES, effort=[0.0])


def test_the_estimate_replaces_the_bit_speed_and_its_integral_the_bit_angle():
    # u = k1 (φt − φb) + k2 (vd − ωt) + k3 (vd − ωb), vd = 6, k = (100, 300, 200)
    c = ControllerCore(PDController(PDGains(100, 300, 200), vd=6.0, u0=0.0, t_on=0.0),
                       bit_speed_source="estimate")
    m0 = Measurement(table_angle=2.0, bit_angle=-99.0, table_speed=5.0, bit_speed=-99.0)
    with pytest.raises(ValueError, match="no bit_velocity_estimate yet"):
        c.with_estimate(0.0, m0)
    assert not c.on_estimate(math.nan) and not c.on_estimate(True)
    assert c.on_estimate(3.0)
    # t = 0: bit angle = table angle (untwisted), bit speed 3: 0 + 300·1 + 200·3 = 900
    assert c.step(0.0, c.with_estimate(0.0, m0)).command == 900.0
    # t = 0.5 s: bit angle 2 + 0.5·3 = 3.5; table angle 4.5: twist 1; estimate now 4:
    # 100·1 + 300·1 + 200·2 = 800
    assert c.on_estimate(4.0)
    m1 = m0._replace(table_angle=4.5)
    out = c.step(0.5, c.with_estimate(0.5, m1))
    assert out.command == 800.0 and out.feedback == 4.0
    assert c.counts["estimates"] == 2 and c.counts["rejected_estimates"] == 2
    with pytest.raises(ValueError, match="bit_speed_source = 'bit'"):
        ControllerCore(PDController(), bit_speed_source="bit")


def test_bit_speed_source_is_a_checked_controller_parameter():
    from drillstring_common.errors import ConfigError
    from drillstring_control import registry

    assert registry.bit_speed_source({}) == "measured"
    assert registry.DEFAULTS["sensor.bit_speed_source"] == "measured"
    spec = registry.ControllerSpec.from_params({"sensor.bit_speed_source": "estimate"})
    assert spec.values()["sensor.bit_speed_source"] == "estimate"
    with pytest.raises(ConfigError, match="sensor.bit_speed_source = 'guess': must be one of "
                       "measured, estimate"):
        registry.ControllerSpec.from_params({"sensor.bit_speed_source": "guess"})


def test_a_measurement_waits_for_its_estimate_up_to_the_wait():
    from drillstring_control.nodes._controller_core import EstimatePairing

    p = EstimatePairing(0.2)
    p.on_measurement(10.0, "js0")
    assert p.ready(10.1) == []                  # its estimate is due: wait
    p.on_estimate(3.0)
    assert p.ready(10.1) == [("js0", [3.0])]    # paired
    p.on_measurement(10.2, "js1")
    p.on_measurement(10.21, "js2")
    p.on_estimate(4.0)
    # one estimate for two measurements: the first takes it, the second waits for its own
    assert p.ready(10.25) == [("js1", [4.0])]
    assert p.ready(10.42) == [("js2", [])] and p.stale == 1   # waited 0.21 s: the last one
    p.on_estimate(5.0)
    p.on_estimate(6.0)
    p.on_measurement(11.0, "js3")
    assert p.ready(11.0) == [("js3", [5.0, 6.0])]   # late estimates: handed over in order
    with pytest.raises(ValueError, match="estimate wait -1"):
        EstimatePairing(-1)
