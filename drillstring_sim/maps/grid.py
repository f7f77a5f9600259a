"""Grid specifications ``START:STOP:COUNT`` with optional units (``5kN:60kN:12``)."""

from __future__ import annotations

import numpy as np

from drillstring_common.errors import ConfigError

_UNITS = {"kn": 1e3, "n": 1.0, "mn": 1e6, "": 1.0, "rad/s": 1.0}


def _value(text: str, what: str) -> float:
    s = text.strip().lower()
    for unit in sorted(_UNITS, key=len, reverse=True):
        if unit and s.endswith(unit):
            num, scale = s[: -len(unit)], _UNITS[unit]
            break
    else:
        num, scale = s, 1.0
    try:
        return float(num) * scale
    except ValueError:
        raise ConfigError(f"{what} = {text!r}: not a number (units: kN, N)") from None


def parse_grid(spec: str, what: str) -> np.ndarray:
    """``START:STOP:COUNT`` → ``COUNT`` evenly spaced values (both ends included)."""
    parts = spec.split(":")
    if len(parts) != 3:
        raise ConfigError(f"{what} = {spec!r}: must be START:STOP:COUNT, e.g. 5kN:60kN:12")
    a, b = _value(parts[0], what), _value(parts[1], what)
    try:
        n = int(parts[2])
    except ValueError:
        raise ConfigError(f"{what} = {spec!r}: COUNT must be an integer") from None
    if n < 1 or (n == 1 and a != b):
        raise ConfigError(f"{what} = {spec!r}: COUNT must be >= 2 (or 1 with START == STOP)")
    if not (np.isfinite(a) and np.isfinite(b)) or a < 0 or b < a:
        raise ConfigError(f"{what} = {spec!r}: need 0 <= START <= STOP")
    return np.linspace(a, b, n)
