"""Time conversions shared by the simulator, the nodes and the bags.

Every component converts with these functions, so a time that travels as ROS
``sec``/``nanosec`` comes back as the very same float.
"""

from __future__ import annotations

import math

NS_PER_S = 1_000_000_000


def s_to_ns(t: float) -> int:
    """Seconds to integer nanoseconds (rounded to nearest)."""
    if not math.isfinite(t):
        raise ValueError(f"time {t!r} s is not finite")
    return round(t * NS_PER_S)


def ns_to_s(t_ns: int) -> float:
    """Integer nanoseconds to seconds, via ``sec + nanosec / 1e9`` as a ROS stamp reads."""
    sec, nsec = divmod(int(t_ns), NS_PER_S)
    return sec + nsec / 1e9


def ns_to_stamp(t_ns: int) -> tuple[int, int]:
    """Integer nanoseconds to a ROS ``(sec, nanosec)`` pair (nanosec in [0, 1e9))."""
    return divmod(int(t_ns), NS_PER_S)


def stamp_to_ns(sec: int, nanosec: int) -> int:
    return int(sec) * NS_PER_S + int(nanosec)


def ns_to_s_array(t_ns):
    """Vectorised :func:`ns_to_s` on an integer array; the same floats, element by element."""
    import numpy as np

    t_ns = np.asarray(t_ns, dtype=np.int64)
    sec, nsec = np.divmod(t_ns, NS_PER_S)
    return sec.astype(np.float64) + nsec.astype(np.float64) / 1e9


def s_to_ns_array(t):
    """Vectorised :func:`s_to_ns` on a float array: the same integers, element by element.

    ``np.rint`` rounds half to even as ``round`` does, and is exact here: a float64 of
    magnitude >= 2**52 is already an integer.

    Raises
    ------
    ValueError
        If a time is not finite or does not fit int64 nanoseconds, naming the first one.
    """
    import numpy as np

    t = np.asarray(t, dtype=np.float64)
    ns = np.rint(t * NS_PER_S)
    bad = ~(np.abs(ns) < 2.0**63)  # also catches NaN and inf
    if bad.any():
        first = float(t[bad][0])
        rule = "is not finite" if not math.isfinite(first) else "does not fit int64 ns"
        raise ValueError(f"time {first!r} s {rule}")
    return ns.astype(np.int64)


def ns_to_stamp_array(t_ns):
    """Vectorised :func:`ns_to_stamp`: ``(sec, nanosec)`` int64 arrays, nanosec in [0, 1e9)."""
    import numpy as np

    return np.divmod(np.asarray(t_ns, dtype=np.int64), NS_PER_S)
