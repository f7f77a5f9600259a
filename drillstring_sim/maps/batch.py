"""Batched stick-slip maps: one sampled-mode scenario for many (WOB, vd) lanes at once.

Map-specific orchestration only; the physics and the figures live where single runs have
them:

* the lanes come from the grid: lane ``i`` is the scenario at ``(wob[i], vd[i])`` from rest;
* they are stepped by the lanes form of the scenario's string model
  (:mod:`drillstring_sim.maps._lanes`): for the 4-disk chain
  :class:`~drillstring_sim.physics.batched.BatchedStepper`, the single run's model
  functions over a lanes axis (a lane whose step holds a stick/slip event is taken by the
  single-run stepper); for a distributed string (a well)
  :class:`~drillstring_sim.physics.distributed_lanes.DistributedLanes`, the single run's
  leapfrog sub-step over a lanes axis;
* the controller is built fresh for all lanes from the scenario's controller spec
  (:meth:`~drillstring_control.registry.ControllerSpec.build_lanes`, one desired speed per
  lane) and evaluated once per control period for all of them, as ``simulate`` evaluates
  it for one;
* the figures are reduced by :mod:`drillstring_sim.metrics` (:func:`~metrics.severity_series`,
  :func:`~metrics.trailing_mean`) from the last seconds of each lane.

So a lane equals ``simulate(point_scenario(...))`` of its point: on the chain bit for bit
with the Coulomb law, and to the last bit of numpy's vectorised ``exp`` against ``math.exp``
with the Stribeck law (``drillstring_sim.physics.friction``), the tests compare to 1e-9. On
a distributed string (a well's map, ``simulate(map_point(...))``) bit for bit with either
law: its lanes take ``math.exp`` per lane in the rock-bit law
(:data:`~drillstring_sim.physics.distributed_lanes.EXP_PER_LANE`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

import numpy as np

from drillstring_common.errors import ConfigError, IntegrationError
from drillstring_common.timebase import ns_to_s, ns_to_s_array, s_to_ns
from drillstring_sim import metrics
from drillstring_sim.maps._lanes import lanes_for
from drillstring_sim.scenario import PRESETS, Scenario, load_scenario, scenario_from_mapping

#: Trailing windows of the map's figures, s (metrics' defaults; a shorter run uses all of it).
SEVERITY_WINDOW_S = 20.0
FINAL_WINDOW_S = 10.0


def map_scenario(controller: str, duration: float = 200.0, *,
                 plant: Mapping[str, object] | None = None, **ctrl: object) -> Scenario:
    """The map's scenario: the paper's chain from rest, the law on from t = 0, sampled at
    10 ms, ``rk4`` at 10 ms steps.

    ``plant``: overrides of the plant's parameters (``drillstring_plant`` names, e.g.
    ``{"friction.law": "karnopp_coulomb"}``); ``ctrl``: of the controller's.
    """
    return point_scenario(controller, None, None, duration, plant=plant, **ctrl)


def point_scenario(controller: str, wob: float | None, vd: float | None,
                   duration: float = 200.0, *, plant: Mapping[str, object] | None = None,
                   **ctrl: object) -> Scenario:
    """:func:`map_scenario` at one grid point, for a single run with ``simulate``."""
    c = {"controller": controller, "t_on": 0.0, **ctrl}
    if vd is not None:
        c["vd"] = float(vd)
    p = dict(plant or {})
    if wob is not None:
        p["wob"] = float(wob)
    doc = {
        "name": f"map_{controller}",
        "description": "stick-slip map point: from rest, law on at t = 0",
        "duration": float(duration),
        "physics_step": 0.01,
        "integrator": "rk4",
        "control_mode": "sampled",
        "control_period": 0.01,
        "controller": c,
        "plant": p,
    }
    assert "fig3_pd" in PRESETS  # the paper's parameters, as the presets use them
    return scenario_from_mapping(doc, where=f"<map {controller}>")


#: The start-up drive of a well (MAIN.m's speed loop): not a law a map is drawn for.
START_UP_DRIVE = "speed_loop"


def scenario_map(path: str, duration: float | None = None) -> Scenario:
    """The map's scenario of a scenario file: its plant (either string model) and its
    controller, from rest, the law on from t = 0, sampled at the scenario's control period.

    ``path``: a scenario file (``drillstring_sim.scenario``), e.g. a well's
    ``config/wells/scenarios/well_b_softspeed_from_rest.yaml``. A ``start_law`` (the well's
    speed loop until the law's ``t_on``, as in ``well_b_pd.yaml``) is dropped: a map point
    starts the law itself from rest. The grid gives each point its WOB (constant from
    t = 0, replacing the scenario's WOB schedule) and desired speed ``vd``. ``duration``:
    s, the scenario's by default.

    Raises
    ------
    ConfigError
        The file is not a scenario, or its controller is the start-up drive itself
        (``speed_loop``: a drive-only scenario such as ``well_b_stick_slip.yaml``).
    """
    sc = load_scenario(path)
    law = sc.controller.law
    if law == START_UP_DRIVE:
        raise ConfigError(
            f"{path}: a drive-only scenario (controller: {law}, the well's start-up speed loop, "
            "and no stick-slip law): a map runs a stick-slip law from rest; give a scenario "
            "whose controller is one (e.g. config/wells/scenarios/well_b_pd.yaml)")
    return Scenario(
        name=f"map_{sc.name}",
        description=f"stick-slip map point of {sc.name}: from rest, law on at t = 0",
        plant=replace(sc.plant, wob=0.0),
        controller=sc.controller.with_values({"t_on": 0.0, "start_law": "none"},
                                             where=f"{path}: controller"),
        duration=sc.duration if duration is None else duration,
        control_mode="sampled",
        control_period=sc.control_period,
    )


def map_point(sc: Scenario, wob: float, vd: float) -> Scenario:
    """A map scenario at one grid point, for a single run with ``simulate``: the plant's
    WOB and the law's desired speed set (the lanes' values)."""
    return replace(sc, plant=replace(sc.plant, wob=float(wob)),
                   controller=sc.controller.with_values({"vd": float(vd)}))


@dataclass(frozen=True)
class BatchResult:
    """Per-lane figures of a batch.

    Attributes
    ----------
    wob : (L,) N;  vd : (L,) rad/s
    severity : (L,)  severity index over the last ``SEVERITY_WINDOW_S``
        (:func:`~drillstring_sim.metrics.severity_index`'s last value)
    ss_error : (L,) rad/s   vd − mean bit speed over the last ``FINAL_WINDOW_S``
        (:func:`~drillstring_sim.metrics.steady_state_error`)
    peak_torque : (L,) N·m  largest |table torque| over the run
        (:func:`~drillstring_sim.metrics.peak_torque`)
    n_events : (L,) int     stick/slip events: on the chain located by the single-run
        stepper (``meta["n_events"]``); on a distributed string the bit's sticks and
        break-aways (``meta["n_bit_sticks"] + meta["n_bit_slips"]``)
    final_table_speed, final_bit_speed : (L,) rad/s
        mean speeds over the last ``FINAL_WINDOW_S`` (:func:`~drillstring_sim.metrics.final_speeds`)
    """

    wob: np.ndarray
    vd: np.ndarray
    severity: np.ndarray
    ss_error: np.ndarray
    peak_torque: np.ndarray
    n_events: np.ndarray
    final_table_speed: np.ndarray
    final_bit_speed: np.ndarray


def run_batch(sc: Scenario, wob, vd, progress: Callable[[float], None] | None = None,
              ) -> BatchResult:
    """Run ``sc`` for every lane (``wob[i]``, ``vd[i]``) from rest and reduce each lane to
    the map's figures; ``progress(t)``, if given, with the sim time all lanes have reached
    (s) at every publish period.

    ``sc``: sampled control, either string model (the 4-disk chain with a fixed-step
    Runge-Kutta integrator, :data:`~drillstring_sim.physics.batched.BATCHED_METHODS`), no
    WOB schedule, the publish
    period equal to the control period and dividing the duration. Its plant and its
    controller's law and parameters are used; the controller itself is rebuilt for the lanes
    (fresh state), so a controller that has run before changes nothing.
    """
    wob = np.asarray(wob, dtype=float).ravel()
    vd = np.asarray(vd, dtype=float).ravel()
    if wob.shape != vd.shape or wob.size == 0:
        raise ConfigError(f"wob has {wob.size} lanes, vd {vd.size}: must be equal and >= 1")
    if sc.control_mode != "sampled" or sc.wob_schedule:
        raise ConfigError(
            f"scenario {sc.name!r}: the batched engine runs sampled control and a constant "
            f"WOB (control_mode = {sc.control_mode!r}, {len(sc.wob_schedule)} WOB steps)"
        )
    pub_ns, ctrl_ns = s_to_ns(sc.plant.publish_period), s_to_ns(sc.control_period)
    end_ns = s_to_ns(sc.duration)
    if pub_ns != ctrl_ns or end_ns % pub_ns:
        raise ConfigError(
            f"scenario {sc.name!r}: the batched engine needs publish_period == control_period "
            f"({sc.plant.publish_period!r} s, {sc.control_period!r} s), dividing the duration "
            f"({sc.duration!r} s)"
        )
    lanes = wob.size
    plant = lanes_for(sc, wob)
    ctrl = sc.controller.build_lanes(vd)
    n_samples = end_ns // pub_ns + 1
    t = ns_to_s_array(np.arange(n_samples, dtype=np.int64) * pub_ns)
    sev_w = min(SEVERITY_WINDOW_S, sc.duration)
    fin_w = min(FINAL_WINDOW_S, sc.duration)
    # Keep the samples the trailing windows can reach (one spare against time rounding).
    first = max(0, int(np.searchsorted(t, t[-1] - max(sev_w, fin_w))) - 1)
    bit = np.empty((lanes, n_samples - first))
    table = np.empty_like(bit)
    # peak_torque over the whole run without keeping the run: a running maximum (max is
    # exact, so it is the same float as metrics.peak_torque of the samples).
    peak = np.zeros(lanes)
    for k in range(n_samples):
        tk = ns_to_s(k * pub_ns)
        if progress is not None:
            progress(tk)
        u = ctrl.update(tk, sc.control_period, plant.measurement())
        u = np.asarray(u, dtype=float)
        if u.shape != (lanes,):  # a law without feedback (constant) gives one torque for all
            u = np.broadcast_to(u, (lanes,))
        if not np.isfinite(u).all():
            bad = np.flatnonzero(~np.isfinite(u)).tolist()
            raise IntegrationError(f"non-finite table torque at t = {tk:.9g} s in lanes {bad}")
        np.maximum(peak, np.abs(u), out=peak)
        if k >= first:
            table[:, k - first], bit[:, k - first] = plant.speeds()
        if k + 1 < n_samples:
            plant.advance(ns_to_s((k + 1) * pub_ns), u)
    tail = t[first:]
    severity = metrics.severity_series(tail, bit, sev_w)[1][:, -1]
    w_bit = metrics.trailing_mean(tail, bit, fin_w)
    w_table = metrics.trailing_mean(tail, table, fin_w)
    return BatchResult(wob, vd, severity, vd - w_bit, peak, plant.n_events(), w_table, w_bit)


def with_duration(sc: Scenario, duration: float) -> Scenario:
    return replace(sc, duration=duration)
