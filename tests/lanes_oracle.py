"""The oracle for batched lanes against single runs: the same operations, numpy's ``exp``.

A lane of a batched run evaluates the friction law with numpy's vectorised ``exp``; a single
run with ``math.exp``. The two differ in the last bit for a few percent of arguments on
machines with a SIMD ``exp`` (AVX-512 here), and that is the only operation that differs.
Inside :func:`numpy_exp`, single runs take numpy's ``exp`` too (numpy's ``exp`` of one float
is the same function as of an array's elements), so a lane must equal its single run bit
for bit; outside it, the tests compare to a stated tolerance.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
import pytest

import drillstring_sim.physics.model as model_module


class _MathWithNumpyExp:
    """The ``math`` module, except ``exp``: numpy's, on one float."""

    def __getattr__(self, name: str):
        return getattr(math, name)

    @staticmethod
    def exp(v: float) -> float:
        return float(np.exp(v))


@contextmanager
def numpy_exp():
    """Single runs (``rhs`` on floats) use numpy's ``exp`` in the friction law."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(model_module, "math", _MathWithNumpyExp())
        yield


def exp_differs_somewhere() -> bool:
    """Whether numpy's and math's ``exp`` differ on this machine (over the Stribeck range)."""
    v = -np.linspace(0.0, 20.0, 20001)
    return bool(np.any(np.exp(v) != np.array([math.exp(a) for a in v.tolist()])))
