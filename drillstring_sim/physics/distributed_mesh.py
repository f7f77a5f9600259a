"""The distributed string on a grid: a lumped chain of N elements built from its sections.

Discretisation (the choice, and why)
-----------------------------------
Each section is cut into equal elements; element ``e`` (length ``Δx``) is a torsional
spring ``k_e = G J / Δx`` between two nodes, and its inertia ``ρ J Δx`` is lumped half on
each node (mass-lumped linear finite elements: a lumped N-element chain built from the
sections). Node 0 is the top drive (its inertia plus half the first element), node N the
bit (half the last element plus the bit's own inertia). Wall friction and viscous damping
act on the nodes, each carrying the friction of the string within half an element of it.

Why a lumped chain rather than finite volumes on the Riemann invariants (the anchor's
upwind scheme): integrated with the leapfrog (Störmer-Verlet) scheme of
:mod:`drillstring_sim.physics.distributed`, the chain conserves a discrete energy exactly
(an energy balance that closes to round-off), it is second-order accurate in space and
time where upwind is first order and smears fronts (numerical diffusion ``c Δx (1 − CFL)
/ 2``), at a time step equal to a cell's travel time it transports waves exactly (the
"magic time step" of the central scheme), its static twist is exact on any grid (springs
in series), and its state is the 4-disk chain's (node angles and speeds, top first), so
the measurement and control code reads both.

Cells are shared out between sections in proportion to their travel time, so every
element has nearly the same travel time ``Δx / c`` and the time-step limit is not set by a
short stiff section.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import eigvalsh_tridiagonal

from drillstring_common.checks import positive
from drillstring_common.errors import ParameterError
from drillstring_sim.physics.distributed_params import DistributedString

#: Gauss-Legendre nodes and weights on [0, 1] for the wall-load integrals.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def allocate_cells(travel_times, cells: int) -> list[int]:
    """Cells per section: in proportion to travel time, at least one each, ``cells`` in all
    (largest remainders get the rounding)."""
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)):
        raise ParameterError(f"cells = {cells!r}: must be an integer")
    n_sec = len(travel_times)
    if cells < n_sec:
        raise ParameterError(f"cells = {cells!r}: the string has {n_sec} sections, need >= one "
                             "cell per section")
    tt = np.asarray(travel_times, dtype=float)
    share = tt / tt.sum() * cells
    n = np.maximum(1, np.floor(share).astype(int))
    while n.sum() > cells:  # minimum of one cell pushed the sum over: take from the largest
        n[np.argmax(np.where(n > 1, share / n, -1.0))] -= 1
    order = np.argsort(-(share - n), kind="stable")
    for i in order[: cells - n.sum()]:
        n[i] += 1
    return [int(v) for v in n]


@dataclass(frozen=True)
class StringMesh:
    """The chain built from a :class:`DistributedString` and a cell count.

    Parameters
    ----------
    string : DistributedString
    cells : int
        Number of elements N (>= number of sections); the chain has N + 1 nodes.
    section_cells : tuple of int, optional
        Elements per section (summing to ``cells``); by default shared out by travel time
        (:func:`allocate_cells`). :meth:`at_cell_time` builds the grid on which the
        leapfrog runs at its exact step.

    Attributes (derived, arrays are read-only)
    ------------------------------------------
    node_depth : (N+1,) m
    element_length : (N,) m
    element_section : (N,) int, index of the section an element belongs to
    stiffness : (N,) N·m/rad, ``G J / Δx``
    mass : (N+1,) kg·m², node inertia (top drive and bit lumps included)
    string_mass : (N+1,) kg·m², node inertia of the string alone (viscous damping acts on it)
    wall_static : (N+1,) N·m, static wall-friction torque each node can hold
    omega_max : rad/s, highest natural frequency of the free, undamped chain
    """

    string: DistributedString
    cells: int
    section_cells: tuple[int, ...] | None = None
    node_depth: np.ndarray = field(init=False, repr=False, compare=False)
    element_length: np.ndarray = field(init=False, repr=False, compare=False)
    element_section: np.ndarray = field(init=False, repr=False, compare=False)
    stiffness: np.ndarray = field(init=False, repr=False, compare=False)
    mass: np.ndarray = field(init=False, repr=False, compare=False)
    string_mass: np.ndarray = field(init=False, repr=False, compare=False)
    wall_static: np.ndarray = field(init=False, repr=False, compare=False)
    omega_max: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.string, DistributedString):
            raise ParameterError(f"string = {self.string!r}: must be a DistributedString")
        secs = self.string.sections
        if self.section_cells is None:
            per = allocate_cells([s.travel_time for s in secs], self.cells)
            object.__setattr__(self, "section_cells", tuple(per))
        else:
            per = [int(n) for n in self.section_cells]
            if len(per) != len(secs) or any(n < 1 for n in per) or sum(per) != self.cells:
                raise ParameterError(
                    f"section_cells = {self.section_cells!r}: need {len(secs)} counts >= 1 "
                    f"summing to cells = {self.cells!r}"
                )
        bounds = self.string.section_bounds()
        depth = [np.array([0.0])]
        dx, idx = [], []
        for i, (s, n) in enumerate(zip(secs, per)):
            edges = np.linspace(bounds[i], bounds[i + 1], n + 1)
            depth.append(edges[1:])
            dx.append(np.diff(edges))
            idx.append(np.full(n, i))
        node_depth = np.concatenate(depth)
        node_depth[-1] = self.string.length
        dx = np.concatenate(dx)
        idx = np.concatenate(idx)
        rig = np.array([s.torsional_rigidity for s in secs])[idx]
        rho_j = np.array([s.inertia_per_length for s in secs])[idx]
        k = rig / dx
        half = 0.5 * rho_j * dx
        string_mass = np.zeros(len(dx) + 1)
        string_mass[:-1] += half
        string_mass[1:] += half
        mass = string_mass.copy()
        mass[0] += self.string.top_drive.inertia
        mass[-1] += self.string.bit.inertia
        wall = self._wall_static(node_depth, dx, idx)
        omega_max = _highest_frequency(k, mass)
        for key, value in (("node_depth", node_depth), ("element_length", dx),
                           ("element_section", idx), ("stiffness", k), ("mass", mass),
                           ("string_mass", string_mass), ("wall_static", wall)):
            value.setflags(write=False)
            object.__setattr__(self, key, value)
        object.__setattr__(self, "omega_max", omega_max)

    def _wall_static(self, node_depth, dx, idx) -> np.ndarray:
        """Static wall torque per node: the wall load integrated over the node's two half
        elements (4-point Gauss per half element; exact section lever arms)."""
        st = self.string
        per_section = st.section_wall_load()[idx]
        out = np.zeros(len(dx) + 1)
        for lo, sign in ((node_depth[:-1], 0), (node_depth[:-1] + 0.5 * dx, 1)):
            # half element [lo, lo + dx/2]: belongs to node e (first half) or e + 1 (second)
            pts = lo[:, None] + 0.5 * dx[:, None] * _GL_X[None, :]
            share = per_section * 0.5 * dx * (np.sin(st.inclination.at(pts)) @ _GL_W)
            out[sign: len(dx) + sign] += share
        return out

    @classmethod
    def at_cell_time(cls, string: DistributedString, cell_time: float) -> StringMesh:
        """The grid whose elements each take at least ``cell_time`` s for a torsional wave,
        as close to it as whole elements per section allow.

        With the leapfrog sub-step equal to ``cell_time`` the scheme then runs at (just
        under) its stability limit, where it transports waves without dispersion: the
        "magic" time step of the central scheme. Use ``cell_time = physics_step / n``.
        """
        tau = positive("cell_time", cell_time)
        per = tuple(max(1, math.floor(s.travel_time / tau * (1.0 - 1e-9)))
                    for s in string.sections)
        return cls(string, sum(per), per)

    @property
    def n_nodes(self) -> int:
        return self.cells + 1

    def max_stable_step(self) -> float:
        """Largest leapfrog step of the undamped chain, ``2 / ω_max``, s."""
        return 2.0 / self.omega_max

    def substeps(self, h: float) -> int:
        """Leapfrog sub-steps that a step of ``h`` s needs to stay stable (``ω_max Δt < 2``)."""
        return max(1, math.ceil(h * self.omega_max / (2.0 * (1.0 - 1e-9))))

    def interpolation(self, depths) -> tuple[np.ndarray, np.ndarray]:
        """Node index ``i`` and weight ``w`` per depth: a value there is
        ``(1 − w) v[i] + w v[i + 1]`` (linear along the chain)."""
        d = np.asarray(depths, dtype=float)
        i = np.clip(np.searchsorted(self.node_depth, d, side="right") - 1, 0, self.cells - 1)
        w = (d - self.node_depth[i]) / (self.node_depth[i + 1] - self.node_depth[i])
        return i, np.clip(w, 0.0, 1.0)

    def natural_frequencies(self, count: int = 1, *, top: str = "fixed", bit: str = "free"
                            ) -> np.ndarray:
        """Lowest ``count`` natural angular frequencies (rad/s) of the undamped chain, with
        the top drive and the bit each ``fixed`` (held) or ``free``.

        ``top fixed, bit free`` is the string a stiff speed-controlled drive rings in while
        the bit slides; ``top fixed, bit fixed`` its stuck-bit mode (the stick-slip tuning
        frequencies of SoftSpeed-type drives).
        """
        for key, v in (("top", top), ("bit", bit)):
            if v not in ("fixed", "free"):
                raise ParameterError(f"{key} = {v!r}: must be 'fixed' or 'free'")
        k, m = self.stiffness, self.mass
        diag = np.zeros(len(m))
        diag[:-1] += k
        diag[1:] += k
        lo = 1 if top == "fixed" else 0
        hi = len(m) - 1 if bit == "fixed" else len(m)
        mm = m[lo:hi]
        d = diag[lo:hi] / mm
        e = -k[lo:hi - 1] / np.sqrt(mm[:-1] * mm[1:])
        n = min(int(count), len(mm))
        lam = eigvalsh_tridiagonal(d, e, select="i", select_range=(0, n - 1))
        return np.sqrt(np.maximum(lam, 0.0))

    def kinetic_energy(self, omega: np.ndarray) -> float:
        """``½ Σ m ω²``, J."""
        return 0.5 * float(self.mass @ (omega * omega))

    def potential_energy(self, phi: np.ndarray) -> float:
        """``½ Σ k (φ_i − φ_{i+1})²``, J."""
        tw = phi[:-1] - phi[1:]
        return 0.5 * float(self.stiffness @ (tw * tw))


def _highest_frequency(k: np.ndarray, m: np.ndarray) -> float:
    """Largest ω with ``K v = ω² M v`` for the free chain (symmetric tridiagonal form)."""
    diag = np.zeros(len(m))
    diag[:-1] += k
    diag[1:] += k
    d = diag / m
    e = -k / np.sqrt(m[:-1] * m[1:])
    n = len(m) - 1
    lam = eigvalsh_tridiagonal(d, e, select="i", select_range=(n, n))
    return float(math.sqrt(max(lam[-1], 0.0)))
