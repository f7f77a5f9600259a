"""The batched map against single runs: every controller, both friction laws, other chains.

Two-path oracle: each lane of ``run_batch`` against ``simulate(point_scenario(...))`` of its
point reduced by ``metrics``. Inside ``numpy_exp()`` (``tests/lanes_oracle.py``) the single
runs use numpy's exp as the lanes do, so the operations are the same and the figures equal
bit for bit, except the severity index: its trapezoid sum starts at the first kept sample in
the map and at t = 0 in the single run's ``severity_index``, which rounds differently (it
equals ``severity_series`` of the single run's same samples bit for bit, and the full-run
value to 1e-12). As they are (math.exp in single runs), the figures agree to 1e-9.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from drillstring_common.errors import ConfigError
from drillstring_sim import metrics
from drillstring_sim.maps import map_scenario, point_scenario, run_batch
from drillstring_sim.simulate import simulate
from tests.lanes_oracle import numpy_exp

DURATION = 24.0  # the 20 s severity window and a cut-off start: the map keeps a tail
POINTS = [(50e3, 2.0), (20e3, 6.0), (8e3, 10.0)]  # stick-slip, smooth, fast
ACTUATOR = {"torque_limit": 9000.0, "actuator.slew_rate": 30000.0, "actuator.lag": 0.05,
            "actuator.delay": 0.02}
CONTROLLERS = {
    "pd": ("pd", {}),
    "pid": ("pid", {}),
    "constant": ("constant", {"u0": 4000.0}),
    "softspeed": ("softspeed", {}),
    "ztorque": ("ztorque", {}),
    "pd+actuator": ("pd", ACTUATOR),
    "pid+actuator": ("pid", ACTUATOR),
}
THREE_DISKS = {
    "inertia": [900.0, 1500.0, 400.0], "stiffness": [800.0, 950.0], "damping": [140.0, 170.0],
    "disk_names": ["table", "pipe", "bit"], "bit_damping": 60.0, "bit_radius": 0.12,
}
PLANTS = {
    "paper": ({}, {}),
    "coulomb": ({"friction.law": "karnopp_coulomb"}, {}),
    "3 disks, gamma 2.5, mu .7/.3": (
        {**THREE_DISKS, "friction.stribeck_decay": 2.5, "friction.mu_static": 0.7,
         "friction.mu_dynamic": 0.3}, {}),
    "heun, 2 base steps a period": ({"friction.stribeck_decay": 0.4},
                                    {"integrator": "heun", "physics_step": 0.005}),
}


def scenarios(ctrl: str, plant: str):
    """(map scenario, point scenario maker) for a table row."""
    law, kw = CONTROLLERS[ctrl]
    over, run = PLANTS[plant]

    def fix(sc):
        return replace(sc, plant=replace(sc.plant, **run)) if run else sc

    return (fix(map_scenario(law, DURATION, plant=over, **kw)),
            lambda w, v: fix(point_scenario(law, w, v, DURATION, plant=over, **kw)))


def compare(b, point, exact: bool) -> None:
    for i, (w, v) in enumerate(POINTS):
        r = simulate(point(w, v))
        sev = metrics.severity_index(r, 20.0)[1][-1]
        table, bit = metrics.final_speeds(r, 10.0)
        got = (b.ss_error[i], b.peak_torque[i], b.final_table_speed[i], b.final_bit_speed[i])
        # constant has no vd of its own: the map's error is against the grid's vd
        ss = v - bit if r.vd is None else metrics.steady_state_error(r, 10.0)
        want = (ss, metrics.peak_torque(r), table, bit)
        if exact:
            assert got == want, (w, v)
            # the samples the map keeps: the 20 s window and one more
            k = int(np.searchsorted(r.t, r.t[-1] - 20.0)) - 1
            assert b.severity[i] == metrics.severity_series(r.t[k:], r.bit_speed[k:],
                                                            20.0)[1][-1]
            assert abs(b.severity[i] - sev) <= 1e-12
            assert b.n_events[i] == r.meta["n_events"]
        else:
            assert abs(b.severity[i] - sev) <= 1e-9, (w, v, b.severity[i], sev)
            assert np.allclose(got, want, rtol=1e-9, atol=1e-9), (w, v, got, want)


#: Every controller with each friction law; the other chains and integrators with a law of
#: each kind (stateless, stateful behind the drive): the plant's lanes see a controller only
#: through its command, so the rows need not be the full cross product.
ROWS = [(c, p) for c in sorted(CONTROLLERS) for p in ("paper", "coulomb")] + [
    (c, p) for c in ("pd", "pid+actuator") for p in sorted(PLANTS) if p not in ("paper", "coulomb")
]


@pytest.mark.parametrize("ctrl, plant", ROWS)
def test_lanes_equal_single_runs_bit_for_bit(ctrl, plant):
    sc, point = scenarios(ctrl, plant)
    with numpy_exp():
        b = run_batch(sc, [p[0] for p in POINTS], [p[1] for p in POINTS])
        compare(b, point, exact=True)
    assert b.n_events.sum() > 0  # the stick-slip point goes through the event path


@pytest.mark.parametrize("ctrl", ["pd", "pid+actuator", "ztorque"])
def test_lanes_equal_single_runs_with_math_exp(ctrl):
    sc, point = scenarios(ctrl, "paper")
    compare(run_batch(sc, [p[0] for p in POINTS], [p[1] for p in POINTS]), point, exact=False)


def test_a_map_is_a_pure_function_of_its_scenario():
    """The map builds its lanes law afresh from the scenario's spec: a map, a single run of
    the scenario and the map again give the same arrays (pid: an integral that would carry)."""
    sc = map_scenario("pid", DURATION)
    wob, vd = [p[0] for p in POINTS], [p[1] for p in POINTS]
    first = run_batch(sc, wob, vd)
    simulate(sc)
    again = run_batch(sc, wob, vd)
    for f in ("severity", "ss_error", "peak_torque", "final_bit_speed"):
        assert np.array_equal(getattr(first, f), getattr(again, f)), f


def test_short_run_uses_the_whole_run_as_window():
    b = run_batch(map_scenario("pd", 8.0), [10e3, 40e3], [6.0, 3.0])
    for i, (w, v) in enumerate([(10e3, 6.0), (40e3, 3.0)]):
        r = simulate(point_scenario("pd", w, v, 8.0))
        sev = metrics.severity_index(r, 8.0)[1][-1]
        assert np.isfinite(sev) and abs(b.severity[i] - sev) <= 1e-9
        assert abs(b.ss_error[i] - metrics.steady_state_error(r, 8.0)) <= 1e-9


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"control_mode": "continuous"}, "sampled"),
        ({"wob_schedule": ((5.0, 1e4),)}, "WOB"),
        ({"control_period": 0.02}, "publish_period == control_period"),
        ({"duration": DURATION + 0.005}, "dividing the duration"),
    ],
)
def test_batch_refuses_what_it_cannot_run(change, needle):
    sc = replace(map_scenario("pd", DURATION), **change)
    with pytest.raises(ConfigError, match=needle):
        run_batch(sc, [1e4], [5.0])


def test_batch_refuses_expo_and_unequal_lanes():
    sc = map_scenario("pd", DURATION)
    with pytest.raises(ConfigError, match="expo"):
        run_batch(replace(sc, plant=replace(sc.plant, integrator="expo")), [1e4], [5.0])
    with pytest.raises(ConfigError, match="lanes"):
        run_batch(sc, [1e4, 2e4], [5.0])
