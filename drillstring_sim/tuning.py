"""Tuning quantities of the lumped chain that the industrial laws are tuned from.

The paper's chain (Lin & Liu, Table 1) has no explicit pipe impedance; these give the
lumped equivalents.

* Characteristic (torsional) impedance of the pipe: for a uniform pipe of length L with
  polar moment I_p, shear modulus G and density ρ, ``ζ = I_p sqrt(G ρ)`` (N·m·s/rad).
  Its lumped model has inertia ``J_1 = ρ I_p L`` and stiffness ``k_p = G I_p / L``, so
  ``k_p J_1 = (I_p)² G ρ = ζ²``: the equivalent impedance of the lumped pipe is
  ``ζ = sqrt(k_p J_1)`` (1400 N·m·s/rad for Table 1).
* Stick-slip frequency: the lowest natural frequency of the undamped chain with the bit
  held (stuck) and the table held (a stiff speed-controlled drive), the mode a stiff drive
  rings in (0.625 rad/s, period 10.1 s, for Table 1). Kyllingstad & Nessjøen (2009) take the
  stick-slip frequency as the string's first torsional mode with the bit fixed.
"""

from __future__ import annotations

import math

import numpy as np

from drillstring_sim.physics.params import ChainParams, paper_chain


def pipe_impedance(chain: ChainParams | None = None) -> float:
    """Equivalent characteristic impedance ``ζ = sqrt(k_p J_1)`` of the pipe, N·m·s/rad
    (``k_p`` = first spring, ``J_1`` = first disk below the table)."""
    c = paper_chain() if chain is None else chain
    return math.sqrt(c.stiffness[0] * c.inertia[1])


def stick_slip_frequency(chain: ChainParams | None = None) -> float:
    """Lowest natural angular frequency (rad/s) of the undamped chain with table and bit held."""
    c = paper_chain() if chain is None else chain
    j = np.asarray(c.inertia[1:-1], dtype=float)
    k = np.asarray(c.stiffness, dtype=float)
    m = len(j)
    stiff = np.zeros((m, m))
    for i in range(m):
        stiff[i, i] = k[i] + k[i + 1]
        if i + 1 < m:
            stiff[i, i + 1] = stiff[i + 1, i] = -k[i + 1]
    lam = np.linalg.eigvals(stiff / j[:, None])
    return float(math.sqrt(min(lam.real)))
