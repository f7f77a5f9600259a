"""Argument checks shared by the parameter dataclasses."""

from __future__ import annotations

import math
from numbers import Real

from drillstring_common.errors import ParameterError


def finite(name: str, value: object) -> float:
    """Return ``value`` as float, or raise naming ``name`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(f"{name} = {value!r}: must be a real number")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: must be finite")
    return v


def positive(name: str, value: object) -> float:
    v = finite(name, value)
    if v <= 0.0:
        raise ParameterError(f"{name} = {value!r}: must be > 0")
    return v


def non_negative(name: str, value: object) -> float:
    v = finite(name, value)
    if v < 0.0:
        raise ParameterError(f"{name} = {value!r}: must be >= 0")
    return v
