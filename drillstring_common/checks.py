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


def integer(name: str, value: object, minimum: int, maximum: int | None = None) -> int:
    """Return ``value`` if it is an integer in ``minimum..maximum`` (no upper bound if None),
    else raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(f"{name} = {value!r}: must be an integer")
    if value < minimum or (maximum is not None and value > maximum):
        rule = f"in {minimum}..{maximum}" if maximum is not None else f">= {minimum}"
        raise ParameterError(f"{name} = {value!r}: must be {rule}")
    return int(value)
