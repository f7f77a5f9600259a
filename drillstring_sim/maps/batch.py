"""Batched runs: one sampled-mode scenario for many (WOB, vd) lanes at once, vectorised.

The lanes' states are one ``(lanes, 2N)`` array. Every physics step takes the ``rk4`` step of
:class:`~drillstring_sim.physics.stepper.HybridStepper` for all lanes with numpy, doing the
same floating-point operations in the same order as the scalar ``rhs`` / ``rk4`` (each lane
has its own bit mode and WOB). A lane whose step holds a stick/slip event is re-taken by the
scalar stepper's own ``_one_step`` from the same state (event location and mode switch exactly
as in a single run); events are rare, so this costs little. The controller is evaluated once
per control period for all lanes: the laws use elementwise arithmetic, so they accept
:class:`~drillstring_control.base.Measurement` fields that are arrays.

Only difference from a single run: numpy's vectorised ``exp`` (the Stribeck term) may differ
from ``math.exp`` in the last bit for some arguments; the test compares map values with single
runs (``simulate``) to 1e-9.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace

import numpy as np

from drillstring_common.errors import ConfigError, IntegrationError
from drillstring_common.measurement import Measurement
from drillstring_common.timebase import ns_to_s, ns_to_s_array, s_to_ns
from drillstring_control.actuator import Actuated
from drillstring_control.base import Controller
from drillstring_sim.physics.model import STICK, classify_mode
from drillstring_sim.physics.stepper import HybridStepper, held
from drillstring_sim.scenario import PRESETS, Scenario, scenario_from_mapping

#: Trailing windows of the map's figures, s (metrics' defaults).
SEVERITY_WINDOW_S = 20.0
FINAL_WINDOW_S = 10.0


def map_scenario(controller: str, duration: float = 200.0, **ctrl: object) -> Scenario:
    """The map's scenario: the paper's chain from rest, the law on from t = 0, sampled at
    10 ms, ``rk4`` at 10 ms steps (the integrator the batch mirrors)."""
    return point_scenario(controller, None, None, duration, **ctrl)


def point_scenario(controller: str, wob: float | None, vd: float | None,
                   duration: float = 200.0, **ctrl: object) -> Scenario:
    """:func:`map_scenario` at one grid point, for a single run with ``simulate``."""
    c = {"controller": controller, "t_on": 0.0, **ctrl}
    if vd is not None:
        c["vd"] = float(vd)
    doc = {
        "name": f"map_{controller}",
        "description": "stick-slip map point: from rest, law on at t = 0",
        "duration": float(duration),
        "physics_step": 0.01,
        "integrator": "rk4",
        "control_mode": "sampled",
        "control_period": 0.01,
        "controller": c,
        "plant": {} if wob is None else {"wob": float(wob)},
    }
    assert "fig3_pd" in PRESETS  # the paper's parameters, as the presets use them
    return scenario_from_mapping(doc, where=f"<map {controller}>")


@dataclass(frozen=True)
class BatchResult:
    """Per-lane figures of a batch.

    Attributes
    ----------
    wob : (L,) N;  vd : (L,) rad/s
    severity : (L,)  severity index over the last ``SEVERITY_WINDOW_S`` (metrics' convention)
    ss_error : (L,) rad/s   vd − mean bit speed over the last ``FINAL_WINDOW_S``
    peak_torque : (L,) N·m  largest |table torque| over the run
    n_events : (L,) int     stick/slip events taken by the scalar path
    """

    wob: np.ndarray
    vd: np.ndarray
    severity: np.ndarray
    ss_error: np.ndarray
    peak_torque: np.ndarray
    n_events: np.ndarray


def _lanes(ctrl: Controller, vd: np.ndarray) -> Controller:
    """A copy of ``ctrl`` whose desired speed is one value per lane (fresh state)."""
    c = copy.deepcopy(ctrl)
    target = c.inner if isinstance(c, Actuated) else c
    if hasattr(target, "vd"):
        object.__setattr__(target, "vd", vd)
    c.reset()
    return c


class _Rk4:
    """``rhs`` and ``rk4`` of the scalar stepper, on (lanes, 2N) arrays, same operation order."""

    def __init__(self, model, wob: np.ndarray) -> None:
        c = model.chain
        self.n = model.n
        self.k, self.d = c.stiffness, c.damping
        self.crt, self.crb = c.table_damping, c.bit_damping
        self.inv_j = model.inv_inertia
        self.wob = wob
        self.rb = c.bit_radius
        self.fp = model.friction
        self.law = model.friction_law
        if self.law not in ("karnopp_stribeck", "karnopp_coulomb"):
            raise ConfigError(f"friction law {self.law!r}: the batched engine has no array form")

    def _mu(self, speed: np.ndarray) -> np.ndarray:
        p = self.fp
        if self.law == "karnopp_coulomb":
            return np.full(speed.shape, p.mu_dynamic)
        return p.mu_dynamic + (p.mu_static - p.mu_dynamic) * np.exp(-p.stribeck_decay * speed)

    def f(self, x: np.ndarray, u: np.ndarray, mode_f: np.ndarray, stick: np.ndarray) -> np.ndarray:
        n, k, d, ij = self.n, self.k, self.d, self.inv_j
        out = np.empty_like(x)
        out[:, :n] = x[:, n:]
        tau = [k[i] * (x[:, i] - x[:, i + 1]) + d[i] * (x[:, n + i] - x[:, n + i + 1])
               for i in range(n - 1)]
        out[:, n] = (u - self.crt * x[:, n] - tau[0]) * ij[0]
        for i in range(1, n - 1):
            out[:, n + i] = (tau[i - 1] - tau[i]) * ij[i]
        wb = x[:, 2 * n - 1]
        friction = mode_f * self._mu(np.abs(wb)) * self.wob * self.rb
        out[:, 2 * n - 1] = (tau[n - 2] - self.crb * wb - friction) * ij[n - 1]
        out[stick, n - 1] = 0.0
        out[stick, 2 * n - 1] = 0.0
        return out

    def step(self, x, h, u, mode_f, stick):
        h2 = 0.5 * h
        k1 = self.f(x, u, mode_f, stick)
        k2 = self.f(x + h2 * k1, u, mode_f, stick)
        k3 = self.f(x + h2 * k2, u, mode_f, stick)
        k4 = self.f(x + h * k3, u, mode_f, stick)
        h6 = h / 6.0
        return x + h6 * (k1 + 2.0 * (k2 + k3) + k4)


def run_batch(sc: Scenario, wob, vd) -> BatchResult:
    """Run ``sc`` (sampled, ``rk4``, no WOB schedule) for every lane (``wob[i]``, ``vd[i]``)
    from rest, and reduce each lane to the map's figures."""
    wob = np.asarray(wob, dtype=float).ravel()
    vd = np.asarray(vd, dtype=float).ravel()
    if wob.shape != vd.shape:
        raise ConfigError(f"wob has {wob.size} lanes, vd {vd.size}: must be equal")
    if sc.control_mode != "sampled" or sc.plant.integrator != "rk4" or sc.wob_schedule:
        raise ConfigError("the batched engine mirrors sampled control with rk4 and constant WOB")
    pub_ns, ctrl_ns = s_to_ns(sc.plant.publish_period), s_to_ns(sc.control_period)
    end_ns = s_to_ns(sc.duration)
    if pub_ns != ctrl_ns or end_ns % pub_ns:
        raise ConfigError("the batched engine needs publish_period == control_period, "
                          "dividing the duration")
    lanes = wob.size
    model = sc.plant.model()
    nd = model.n
    rk = _Rk4(model, wob)
    scalar = HybridStepper(model, [0.0] * (2 * nd), wob=1.0, max_step=sc.plant.physics_step,
                           method="rk4")
    ctrl = _lanes(sc.controller.build(), vd)
    coupling = (model.chain.stiffness[0], model.chain.damping[0])
    x = np.zeros((lanes, 2 * nd))
    mode = np.array([classify_mode([0.0] * (2 * nd), float(w), model) for w in wob])
    ts = model.friction.mu_static * wob * model.chain.bit_radius
    kb, cb = model.chain.stiffness[-1], model.chain.damping[-1]
    n_samples = end_ns // pub_ns + 1
    t_grid = ns_to_s_array(np.arange(n_samples, dtype=np.int64) * pub_ns)
    dt = float(np.mean(np.diff(t_grid))) if n_samples > 1 else 1.0
    m_sev = min(round(SEVERITY_WINDOW_S / dt), n_samples - 1)
    final = t_grid >= t_grid[-1] - FINAL_WINDOW_S
    first_tail = min(n_samples - 1 - m_sev, int(np.flatnonzero(final)[0]))
    tail = np.empty((lanes, n_samples - first_tail))
    peak = np.zeros(lanes)
    events = np.zeros(lanes, dtype=np.int64)
    t_prev = 0.0
    for kk in range(n_samples):
        t = ns_to_s(kk * pub_ns)
        u = ctrl.update(t, sc.control_period, Measurement.from_state(x, coupling))
        u = np.broadcast_to(np.asarray(u, dtype=float), (lanes,)).copy()
        if not np.all(np.isfinite(u)):
            raise IntegrationError(f"non-finite table torque at t = {t:.9g} s")
        np.maximum(peak, np.abs(u), out=peak)
        if kk >= first_tail:
            tail[:, kk - first_tail] = x[:, -1]
        if kk + 1 == n_samples:
            break
        t_end = ns_to_s((kk + 1) * pub_ns)
        span = t_end - t_prev
        nb = max(1, math.ceil(span / sc.plant.physics_step - 1e-9))
        h = span / nb
        for _ in range(nb):
            stick = mode == STICK
            x1 = rk.step(x, h, u, mode.astype(float), stick)
            tr = kb * (x1[:, nd - 2] - x1[:, nd - 1]) + cb * (x1[:, 2 * nd - 2] - x1[:, 2 * nd - 1])
            g = np.where(stick, np.abs(tr) - ts, -mode * x1[:, -1])
            ok = (g < 0.0) | ((g == 0.0) & stick)
            x1[stick & ok, -1] = 0.0
            for i in np.flatnonzero(~ok):  # an event inside the step: the scalar path
                scalar.t, scalar.x, scalar.mode = t_prev, x[i].tolist(), int(mode[i])
                scalar._one_step(h, held(u[i]), float(wob[i]))
                x1[i] = scalar.x
                mode[i] = scalar.mode
                events[i] += 1
            x = x1
        t_prev = t_end
    if not np.all(np.isfinite(x)):
        raise IntegrationError("a lane's state became non-finite")
    w = tail[:, -(m_sev + 1):]
    w_mean = np.sum(0.5 * (w[:, 1:] + w[:, :-1]), axis=1) / m_sev
    sev = np.full(lanes, np.inf)
    pos = w_mean > 0
    sev[pos] = (w.max(axis=1)[pos] - w.min(axis=1)[pos]) / (2.0 * w_mean[pos])
    nf = int(final.sum())
    ss = vd - np.array([np.mean(row) for row in tail[:, -nf:]])
    return BatchResult(wob, vd, sev, ss, peak, events)


def with_duration(sc: Scenario, duration: float) -> Scenario:
    return replace(sc, duration=duration)
