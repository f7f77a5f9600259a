"""Precomputed linear operators of the ``expo`` method (see ``_expo``): private.

For one mode kind (bit stuck or sliding), feedback gain and base step ``h`` the chain with
polynomial friction forcing is the linear system ``y' = M y`` of the augmented state
``y = (x, β_t, w, w', ..., w^(m-1))``. Its propagator over ``j`` base steps is kept in two
levels, so that a step of up to ``J_MAX`` base steps reads a few hundred kB rather than a
stack of ``J_MAX`` matrices (memory traffic, not arithmetic, bounds these steps):

* fine: ``exp(M r h)`` for ``r = 0..K`` (top 2N rows, plus a column that adds the angle
  reference exactly, see ``Ops.states``),
* coarse: ``exp(M c K h)`` for ``c = 0..C``, grown by doubling when a longer step needs it.

The state at ``j = c K + r`` is ``fine_r · coarse_c · y0``; a whole step's samples are one
matrix product of the fine block with the coarse states.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cache

import numpy as np
import scipy.linalg

from drillstring_common.errors import ParameterError
from drillstring_sim.physics.model import DrillStringModel

#: Fine block length (base steps).
K_FINE = 32
_CACHE_SIZE = 16
_COLLOC_KEEP = 64


def chain_matrix(model: DrillStringModel, stick: bool, gain: tuple[float, ...]) -> np.ndarray:
    """``A`` (2N × 2N, 1/s and 1/s²) of the chain with table-torque feedback ``gain``."""
    c = model.chain
    n = c.n_disks
    inv_j = model.inv_inertia
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    for i, (k, d) in enumerate(zip(c.stiffness, c.damping)):
        for row, sign in ((i, -1.0), (i + 1, 1.0)):
            # Spring-damper i pulls disk i back and disk i+1 forward.
            a[n + row, i] += sign * k * inv_j[row]
            a[n + row, i + 1] -= sign * k * inv_j[row]
            a[n + row, n + i] += sign * d * inv_j[row]
            a[n + row, n + i + 1] -= sign * d * inv_j[row]
    a[n, n] -= c.table_damping * inv_j[0]
    a[2 * n - 1, 2 * n - 1] -= c.bit_damping * inv_j[-1]
    if gain:
        a[n] += np.asarray(gain) * inv_j[0]
    if stick:
        a[n - 1] = 0.0
        a[2 * n - 1] = 0.0
    return a


def augmented(model: DrillStringModel, stick: bool, gain: tuple[float, ...], m: int) -> np.ndarray:
    """``M`` of ``y' = M y``, y = (x, β_t, w, w', ..., w^(m-1)); no ``w`` part when stuck."""
    n2 = 2 * model.n
    ny = n2 + 1 + (0 if stick else m)
    big = np.zeros((ny, ny))
    big[:n2, :n2] = chain_matrix(model, stick, gain)
    big[model.n, n2] = 1.0  # β_t drives the table acceleration
    if not stick:
        big[n2 - 1, n2 + 1] = 1.0  # w drives the bit acceleration
        for k in range(m - 1):
            big[n2 + 1 + k, n2 + 2 + k] = 1.0  # (w^(k))' = w^(k+1)
    return big


@dataclass
class Colloc:
    """Collocation data for steps of ``J`` base steps.

    The polynomial ``w`` is carried by its Chebyshev coefficients on the step: rounding
    in the (ill-conditioned) Taylor form then only ever multiplies those coefficients,
    which are tiny wherever the step is accurate.
    """

    J: int
    H: float
    m: int  # nodes used (fewer than the maximum on short steps)
    rz: np.ndarray  # (m, 2N+1): ω_b at the nodes from (x0, β_t)
    w1: np.ndarray  # (m,): ω_b at the nodes from a constant w = 1
    wc: np.ndarray  # (m, m): ω_b at the nodes per Chebyshev coefficient
    w: np.ndarray  # (m, m): wc @ tinv, per node value (Newton's Jacobian only)
    tinv: np.ndarray  # (m, m): Chebyshev coefficients from node values
    taylor: np.ndarray  # (m_max, m): Taylor coefficients (y0's tail) per Chebyshev coefficient
    lg: np.ndarray  # (J, m): Chebyshev polynomials at the base-grid points 1..J
    eye: np.ndarray  # (m, m) identity


def nodes_for(j: int, m_max: int) -> np.ndarray:
    """Base-grid indices of the collocation nodes of a ``j``-step: Chebyshev-Lobatto points
    rounded to the grid, as many (<= ``m_max``) as stay distinct."""
    for m in range(m_max, 2, -1):
        theta = 0.5 * (1.0 - np.cos(np.pi * np.arange(m) / (m - 1)))
        nodes = np.rint(theta * j).astype(int)
        if len(set(nodes.tolist())) == m:
            return nodes
    raise ParameterError(f"{j} base steps are too few to collocate")


@cache
def _cheb_monomials(m: int) -> np.ndarray:
    """Monomial coefficients in θ of ``T_l(2θ − 1)``, l < m: column l, rows by power.

    By the recurrence ``T_{l+1} = 2 (2θ − 1) T_l − T_{l−1}`` (integer coefficients, exact).
    """
    out = np.zeros((m, m))
    out[0, 0] = 1.0
    if m > 1:
        out[:2, 1] = (-1.0, 2.0)
    for ell in range(1, m - 1):
        nxt = -2.0 * out[:, ell] - out[:, ell - 1]
        nxt[1:] += 4.0 * out[:-1, ell]
        out[:, ell + 1] = nxt
    return out


def _cheb_taylor(m: int, m_max: int, h_len: float) -> np.ndarray:
    """Derivatives at s = 0 of ``T_l(2 s / H − 1)``, l < m: column l holds orders 0..m_max−1."""
    out = np.zeros((m_max, m))
    scale = np.array([math.factorial(p) / h_len**p for p in range(m)])
    out[:m] = scale[:, None] * _cheb_monomials(m)
    return out


#: Lobatto nodes of the one-base-step scheme (order 6 at the step end).
_SHORT_THETA = (0.0, 0.5 - 0.5 / math.sqrt(5.0), 0.5 + 0.5 / math.sqrt(5.0), 1.0)


@dataclass
class Short:
    """One base step by collocation at 4 Lobatto nodes (for steps too short to batch).

    With ``z = (x0, β_t)`` and ``f_l`` the friction term at node ``l``: the bit speed at node
    ``k`` (1..3) is ``rz[k] · z + Σ_l w[k][l] f_l``, the end state ``b @ (z, f, ref)``
    (``ref`` the angle reference, added to the angles by an exact column of ones).
    """

    rz: np.ndarray  # (3, 2N+1)
    w: tuple[tuple[float, ...], ...]  # 3 x 4
    b: np.ndarray  # (2N, 2N+1+4+1)


def _build_short(model: DrillStringModel, gain: tuple[float, ...], h: float) -> Short:
    m = len(_SHORT_THETA)
    big = augmented(model, False, gain, m)
    n2 = 2 * model.n
    s = np.array(_SHORT_THETA) * h
    v = np.array([[sk**p / math.factorial(p) for p in range(m)] for sk in s])
    vinv = np.linalg.inv(v)  # Taylor coefficients from node values (well scaled for one step)
    props = [scipy.linalg.expm(big * sk) for sk in s[1:]]
    rows = np.array([p[n2 - 1] for p in props])
    end = props[-1][:n2]
    ones = np.zeros((n2, 1))
    ones[: model.n] = 1.0
    b = np.hstack([end[:, : n2 + 1], end[:, n2 + 1 :] @ vinv, ones])
    w = rows[:, n2 + 1 :] @ vinv
    return Short(rz=rows[:, : n2 + 1].copy(), w=tuple(tuple(r) for r in w.tolist()), b=b)


@dataclass
class Ops:
    """Propagators of one (stick or slip, gain, h), and collocation data per step length."""

    n: int
    h: float
    stick: bool
    m: int  # most collocation nodes
    ny: int  # augmented size
    fine: np.ndarray  # (K·2N, ny+1): exp(M r h) top rows, r = 1..K; last column: reference
    fine_w: np.ndarray  # (K+1, ny): the ω_b rows of exp(M r h), r = 0..K
    coarse: np.ndarray  # (cap+1, ny, ny): exp(M c K h), c = 0..cap
    colloc: dict[int, Colloc] = field(default_factory=dict)
    model: DrillStringModel | None = None
    gain: tuple[float, ...] = ()
    _short: Short | None = None

    def short(self) -> Short:
        """The one-base-step scheme for this key (sliding bit only), built on first use."""
        if self._short is None:
            self._short = _build_short(self.model, self.gain, self.h)
        return self._short

    @property
    def cap(self) -> int:
        """Longest step the coarse propagators cover now, base steps."""
        return (len(self.coarse) - 1) * K_FINE

    def ensure(self, j: int) -> None:
        """Grow the coarse propagators to cover ``j`` base steps (by doubling)."""
        need = -(-j // K_FINE)
        while len(self.coarse) - 1 < need:
            c = len(self.coarse) - 1
            grown = np.empty((2 * c + 1, self.ny, self.ny))
            grown[: c + 1] = self.coarse
            grown[c + 1 :] = self.coarse[1:] @ self.coarse[c]
            self.coarse = grown

    def coarse_states(self, y0: np.ndarray, j: int) -> np.ndarray:
        """Augmented states at base steps 0, K, 2K, ... covering ``j`` steps, (C, ny)."""
        c = -(-j // K_FINE)
        self.ensure(c * K_FINE)
        return self.coarse[:c] @ y0

    def omega(self, yc: np.ndarray, j: int) -> np.ndarray:
        """Bit speed at base steps 1..j from the coarse states, (j,)."""
        return (self.fine_w[1:] @ yc.T).T.ravel()[:j]

    def states(self, yc: np.ndarray, ref: float, j: int, out: np.ndarray | None = None
               ) -> np.ndarray:
        """States at base steps 1..j from the coarse states, (j, 2N).

        ``ref`` is added to every angle (the state's angles are relative to it; the fine
        block's last column carries the exact 1.0 that adds it). Written into ``out``
        (shape (j, 2N)) if given.
        """
        n2 = 2 * self.n
        c = len(yc)
        ycr = np.empty((self.ny + 1, c))
        ycr[: self.ny] = yc.T
        ycr[self.ny] = ref
        blocks = (self.fine @ ycr).reshape(K_FINE, n2, c).transpose(2, 0, 1)
        if out is None:
            return blocks.reshape(c * K_FINE, n2)[:j]
        if j == c * K_FINE:
            out.reshape(c, K_FINE, n2)[...] = blocks
        else:
            out[...] = blocks.reshape(c * K_FINE, n2)[:j]
        return out

    def row_w(self, j: int) -> np.ndarray:
        """The ω_b row of exp(M j h), (ny,)."""
        c, r = divmod(j, K_FINE)
        self.ensure(c * K_FINE)
        return self.fine_w[r] @ self.coarse[c]

    def collocation(self, j: int) -> Colloc:
        """Collocation data for steps of ``j`` base steps (built on first use)."""
        got = self.colloc.get(j)
        if got is None:
            if len(self.colloc) >= _COLLOC_KEEP:  # odd lengths (interval ends) come and go
                self.colloc.clear()
            got = self.colloc[j] = self._build_colloc(j)
        return got

    def _build_colloc(self, j: int) -> Colloc:
        n2 = 2 * self.n
        nodes, tinv, lg = _colloc_grid(j, self.m)
        m = len(nodes)
        taylor = _cheb_taylor(m, self.m, j * self.h)
        c, r = np.divmod(nodes, K_FINE)
        self.ensure(int(c[-1]) * K_FINE)
        rows = np.einsum("ki,kij->kj", self.fine_w[r], self.coarse[c])  # ω_b rows at the nodes
        wc = rows[:, n2 + 1 :] @ taylor
        return Colloc(J=j, H=j * self.h, m=m, rz=rows[:, : n2 + 1].copy(),
                      w1=rows[:, n2 + 1].copy(), wc=wc, w=wc @ tinv, tinv=tinv,
                      taylor=taylor, lg=lg, eye=np.eye(m))


@cache
def _colloc_grid(j: int, m_max: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, Chebyshev coefficients from node values, and the Chebyshev polynomials on the
    base grid of a ``j``-step: independent of the chain, so shared by every key."""
    nodes = nodes_for(j, m_max)
    m = len(nodes)
    cheb = np.polynomial.chebyshev.chebvander
    tinv = np.linalg.inv(cheb(2.0 * nodes / j - 1.0, m - 1))
    lg = np.ascontiguousarray(cheb(2.0 * np.arange(1, j + 1) / j - 1.0, m - 1))
    for a in (nodes, tinv, lg):
        a.flags.writeable = False
    return nodes, tinv, lg


def _build(model: DrillStringModel, stick: bool, gain: tuple[float, ...], h: float,
           m: int) -> Ops:
    big = augmented(model, stick, gain, m)
    ny = len(big)
    n, n2 = model.n, 2 * model.n
    # exp(M r h), r = 0..K, by doubling from one matrix exponential.
    full = np.empty((K_FINE + 1, ny, ny))
    full[0] = np.eye(ny)
    full[1] = scipy.linalg.expm(big * h)
    r = 1
    while r < K_FINE:
        full[r + 1 : 2 * r + 1] = full[1 : r + 1] @ full[r]
        r *= 2
    fine = np.zeros((K_FINE, n2, ny + 1))
    fine[:, :, :ny] = full[1:, :n2, :]
    fine[:, :n, ny] = 1.0
    coarse = full[[0, K_FINE]].copy()
    return Ops(n=n, h=h, stick=stick, m=m, ny=ny, fine=fine.reshape(K_FINE * n2, ny + 1),
               fine_w=np.ascontiguousarray(full[:, n2 - 1, :]), coarse=coarse, model=model,
               gain=gain)


_CACHE: OrderedDict[tuple, Ops] = OrderedDict()


def get_ops(model: DrillStringModel, stick: bool, gain: tuple[float, ...], h: float,
            m: int) -> Ops:
    """Operators for one mode kind, gain, base step and node count, from a small LRU cache.

    They are pure functions of these arguments, so reusing them across steppers changes no
    result.
    """
    key = (model, stick, gain, h, m)
    ops = _CACHE.get(key)
    if ops is not None:
        _CACHE.move_to_end(key)
        return ops
    ops = _CACHE[key] = _build(model, stick, gain, h, m)
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return ops


def clear_cache() -> None:
    """Forget all precomputed operators (benchmarks time a cold start with this)."""
    _CACHE.clear()
    _colloc_grid.cache_clear()
    _cheb_monomials.cache_clear()
