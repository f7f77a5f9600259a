"""Wave physics of the distributed string against closed forms.

* a torsional wave takes ``Σ L_i sqrt(ρ_i / G_i)`` from the surface to the bit;
* the unforced, undamped, frictionless chain conserves the leapfrog's discrete energy
  exactly, and viscous damping removes exactly what the backward-Euler kick says;
* under a constant surface torque with the bit held, the string settles at the twist
  ``T Σ L_i / (G_i J_i)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drillstring_sim.physics.distributed import DistributedStepper
from drillstring_sim.physics.distributed_mesh import StringMesh
from drillstring_sim.physics.distributed_params import (
    Bit,
    DistributedString,
    TopDrive,
    WallFriction,
)
from drillstring_sim.physics.distributed_statics import static_twist
from drillstring_sim.physics.friction import FrictionParams
from drillstring_sim.physics.sections import Section

PIPE = Section("pipe", 2000.0, 0.127, 0.1086, 7850.0, 79.3e9)
BHA = Section("bha", 200.0, 0.1714, 0.0714, 7850.0, 79.3e9)
ALU = Section("alu_pipe", 800.0, 0.147, 0.125, 2700.0, 26e9)  # different wave speed
NO_WALL = WallFriction(mu_static=0.0, mu_dynamic=0.0)
STRINGS = {"pipe": (PIPE,), "pipe+bha": (PIPE, BHA), "steel+alu+bha": (PIPE, ALU, BHA)}


def _arrival(mesh: StringMesh, h: float, early: float | None = None) -> tuple[float, float]:
    """Time the bit first reaches half its speed after a unit speed step at the top
    (s, interpolated between sub-steps), and the cell travel time T / N. ``early``: check
    that the bit stays below this fraction of the plateau until 2 cells before T."""
    s = DistributedStepper(mesh, max_step=h)
    big_t = mesh.string.travel_time
    cell = big_t / mesh.cells
    n = int((big_t + 30 * cell) / h)
    t, b = np.empty(n), np.empty(n)
    for k in range(n):
        s.advance(s.t + h, 0.0, 0.0, top_speed=(1.0, 1.0))
        t[k], b[k] = s.t - 0.5 * h, s.omega[-1]  # kick speeds lag the angles by h / 2
    plateau = np.median(b[(t > big_t + 5 * cell) & (t < big_t + 25 * cell)])
    assert plateau > 0.3  # the transmitted wave, doubled at the free end
    if early is not None:
        assert np.all(np.abs(b[t < big_t - 2 * cell]) < early * plateau)
    k = int(np.argmax(b >= 0.5 * plateau))
    frac = (0.5 * plateau - b[k - 1]) / (b[k] - b[k - 1])
    return float(t[k - 1] + frac * (t[k] - t[k - 1])), cell


@pytest.mark.parametrize("name", sorted(STRINGS))
@pytest.mark.parametrize("cell_time", [5e-3, 1e-3, 2.5e-4])
def test_travel_time_within_a_cell_at_the_exact_step(name, cell_time):
    string = DistributedString(STRINGS[name], top_drive=TopDrive(1.0), wall=NO_WALL)
    mesh = StringMesh.at_cell_time(string, cell_time)
    assert mesh.substeps(cell_time) == 1
    # at the exact step the numerical domain of dependence is the physical one: nothing
    # reaches the bit early
    t_arr, cell = _arrival(mesh, cell_time, early=1e-6)
    assert abs(t_arr - string.travel_time) <= cell, (t_arr, string.travel_time, cell)


@pytest.mark.parametrize("name", sorted(STRINGS))
@pytest.mark.parametrize("cells, cfl", [(200, 0.5), (1000, 0.5), (1000, 0.8)])
def test_travel_time_below_the_cfl_limit(name, cells, cfl):
    # Below its stability limit the central scheme is dispersive: the front spreads over
    # ~N^(1/3) cells and its half-level point lags by up to about 2.5 cells (measured:
    # 0.8 to 2.3 cells here); the travel time itself is still the closed form.
    string = DistributedString(STRINGS[name], top_drive=TopDrive(1.0), wall=NO_WALL)
    mesh = StringMesh(string, cells)
    t_arr, cell = _arrival(mesh, cfl * mesh.max_stable_step())
    assert abs(t_arr - string.travel_time) <= 3.0 * cell


def _discrete_energy(mesh, phi, w_before, w_after) -> float:
    """The leapfrog's invariant ``½ ω⁺ᵀ M ω + ½ φᵀ K φ`` (ω, ω⁺ the speeds before and
    after the kick at φ)."""
    return 0.5 * float(mesh.mass @ (w_after * w_before)) + mesh.potential_energy(phi)


def _trajectory(mesh, x0, steps, h, torque=0.0):
    s = DistributedStepper(mesh, x0, max_step=h)
    phis, ws = [s.phi.copy()], [s.omega.copy()]
    for _ in range(steps):
        s.advance(s.t + h, torque, 0.0)
        phis.append(s.phi.copy())
        ws.append(s.omega.copy())
    return np.array(phis), np.array(ws)


@settings(max_examples=25, deadline=None)
@given(
    cells=st.integers(5, 300),
    n_sec=st.integers(1, 3),
    seed=st.integers(0, 2**31 - 1),
    cfl=st.floats(0.2, 0.999),
)
def test_unforced_undamped_energy_conserved_exactly(cells, n_sec, seed, cfl):
    rng = np.random.default_rng(seed)
    secs = tuple(STRINGS["steel+alu+bha"][:n_sec])
    string = DistributedString(secs, top_drive=TopDrive(float(rng.uniform(1.0, 3000.0))),
                               wall=NO_WALL)
    mesh = StringMesh(string, max(cells, n_sec))
    n = mesh.n_nodes
    x0 = np.concatenate([rng.normal(0.0, 0.1, n).cumsum(), rng.normal(0.0, 1.0, n)])
    h = cfl * mesh.max_stable_step()
    phis, ws = _trajectory(mesh, x0, 400, h)
    e = np.array([_discrete_energy(mesh, phis[k], ws[k], ws[k + 1])
                  for k in range(len(phis) - 1)])
    assert e.max() - e.min() <= 1e-11 * e[0]
    # the physical energy stays within the invariant's bounds: I = E − ½ Δt ωᵀ K φ and
    # |½ Δt ωᵀ K φ| <= ν E with ν = Δt ω_max / 2 (the CFL number), so no drift
    nu = h * mesh.omega_max / 2
    phys = np.array([mesh.kinetic_energy(w) + mesh.potential_energy(p)
                     for p, w in zip(phis[:-1], ws[:-1])])
    assert np.all(phys <= e[0] / (1 - nu) * (1 + 1e-9))
    assert np.all(phys >= e[0] / (1 + nu) * (1 - 1e-9))


def test_viscous_damping_removes_what_the_scheme_says():
    # backward-Euler kick: M(ω⁺ − ω) = −Δt K φ − Δt C ω⁺, so the invariant changes by
    # −½ Δt ω⁺ᵀ C (ω⁺ + ω⁺⁺) per step (C = k ρJ on the string, c_td at the top drive)
    string = DistributedString((PIPE, BHA), top_drive=TopDrive(500.0, damping=800.0),
                               wall=NO_WALL, damping_rate=0.7)
    mesh = StringMesh(string, 120)
    rng = np.random.default_rng(3)
    x0 = np.concatenate([rng.normal(0, 0.05, 121).cumsum(), rng.normal(0, 1.0, 121)])
    h = 0.9 * mesh.max_stable_step()
    phis, ws = _trajectory(mesh, x0, 600, h)
    c = 0.7 * mesh.string_mass
    c[0] += 800.0
    e = np.array([_discrete_energy(mesh, phis[k], ws[k], ws[k + 1]) for k in range(600)])
    loss = np.array([-0.5 * h * float(ws[k + 1] @ (c * (ws[k + 1] + ws[k + 2])))
                     for k in range(599)])
    np.testing.assert_allclose(np.diff(e), loss, rtol=1e-9, atol=1e-12 * abs(e[0]))
    assert e[-1] < 0.5 * e[0]  # and it does dissipate


@pytest.mark.parametrize("name", sorted(STRINGS))
@pytest.mark.parametrize("torque", [2000.0, -7500.0])
def test_static_twist_closed_form(name, torque):
    # bit on bottom and held (static rock torque far above the load), frictionless wall:
    # the string settles at T Σ L/(GJ); the rock carries the whole torque
    secs = STRINGS[name]
    string = DistributedString(
        secs, top_drive=TopDrive(20.0, damping=300.0), wall=NO_WALL, damping_rate=4.0,
        bit=Bit(radius=0.1, friction=FrictionParams(mu_static=0.8, mu_dynamic=0.5)))
    mesh = StringMesh(string, 150)
    s = DistributedStepper(mesh, max_step=2e-3)
    s.advance(60.0, torque, wob=1e6)  # slowest mode settles as exp(-0.4 t)
    want = static_twist(string, torque)
    assert s.phi[0] - s.phi[-1] == pytest.approx(want, rel=1e-7)
    assert s.surface_torque == pytest.approx(torque, rel=1e-7)
    assert s.bit_torque == pytest.approx(torque, rel=1e-7)
    assert s.stuck[-1] and abs(s.omega[-1]) == 0.0


def test_same_inputs_same_numbers_however_the_run_is_cut():
    string = DistributedString((PIPE, BHA), wall=WallFriction(mu_static=0.3, mu_dynamic=0.2),
                               damping_rate=0.05)
    mesh = StringMesh(string, 300)
    a = DistributedStepper(mesh, max_step=1e-3)
    b = DistributedStepper(mesh, max_step=1e-3)
    c = DistributedStepper(mesh, max_step=1e-3)
    for k in range(1, 301):  # 1 ms calls, the live plant's
        a.advance(k * 1e-3, 9000.0, 0.0)
    for k in range(1, 31):   # 10 ms calls
        b.advance(k * 1e-2, 9000.0, 0.0)
    c.advance(0.3, 9000.0, 0.0)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.x, c.x)
    assert a.n_substeps == b.n_substeps == c.n_substeps


@pytest.mark.parametrize("top, bit, modes", [
    ("fixed", "free", lambda n: (2 * n - 1) / 2),   # quarter-wave modes
    ("fixed", "fixed", lambda n: n),                # half-wave modes
    ("free", "free", lambda n: n - 1),              # rigid rotation, then half-wave modes
])
def test_natural_frequencies_closed_form(top, bit, modes):
    # a uniform pipe with a negligible top-drive inertia: ω_n = modes(n) π c / L; the
    # lumped chain's dispersion, (ω τ)² / 24 relative, is below 1e-4 on 2000 elements
    string = DistributedString((PIPE,), top_drive=TopDrive(1e-6), wall=NO_WALL)
    mesh = StringMesh(string, 2000)
    got = mesh.natural_frequencies(3, top=top, bit=bit)
    want = np.array([modes(n) for n in (1, 2, 3)]) * math.pi * PIPE.wave_speed / PIPE.length
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-9)
