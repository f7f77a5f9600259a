"""Argument checks shared by the parameter dataclasses."""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

from drillstring_common.errors import ParameterError


def finite(name: str, value: object) -> float:
    """Return ``value`` as float, or raise naming ``name`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ParameterError(f"{name} = {value!r}: must be a real number")
    v = float(value)
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r}: must be finite")
    return v


def finite_lanes(name: str, value: object) -> float | np.ndarray:
    """``value`` as :func:`finite` does, or, for a 1-D numpy array (one value per lane of a
    batched run), as a read-only float array whose values are all finite.

    Only a numpy array means lanes: a list (what a YAML file or a parameter gives) is refused
    as :func:`finite` refuses it.
    """
    if not isinstance(value, np.ndarray):
        return finite(name, value)
    if value.ndim != 1 or value.size == 0 or value.dtype.kind not in "iuf":
        raise ParameterError(
            f"{name} is an array of shape {value.shape} and dtype {value.dtype}: must be one "
            "real number per lane (1-D, not empty) or a single number"
        )
    v = value.astype(float)
    if not np.all(np.isfinite(v)):
        raise ParameterError(f"{name} = {value!r}: every lane's value must be finite")
    v.flags.writeable = False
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
