"""Time conversions shared by the simulator, the nodes and the bags.

Every component converts with these functions, so a time that travels as ROS
``sec``/``nanosec`` comes back as the very same float.
"""

from __future__ import annotations

import math

from drillstring_common.errors import ParameterError

NS_PER_S = 1_000_000_000


def s_to_ns(t: float) -> int:
    """Seconds to integer nanoseconds, rounded to the nearest (half to even).

    The whole seconds are split off first: ``t - floor(t)`` is exact in binary floating
    point, so only the fraction's product is rounded, and a time since the epoch keeps its
    nanoseconds (``t * 1e9`` alone would round them to a multiple of 256 ns there).

    Raises
    ------
    ParameterError
        If ``t`` is NaN or infinite.
    """
    if not math.isfinite(t):
        raise ParameterError(f"time {t!r} s is not finite")
    sec = math.floor(t)
    return int(sec) * NS_PER_S + round((t - sec) * NS_PER_S)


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

    ``np.rint`` rounds half to even as ``round`` does.

    Raises
    ------
    ParameterError
        If a time is not finite or does not fit int64 nanoseconds, naming the first one.
    """
    import numpy as np

    t = np.asarray(t, dtype=np.float64)
    bad = ~(np.abs(t) < 9.2e9)  # int64 ns reach 9.22e9 s; also catches NaN and inf
    if bad.any():
        first = float(t[bad][0])
        rule = "is not finite" if not math.isfinite(first) else "does not fit int64 ns"
        raise ParameterError(f"time {first!r} s {rule}")
    sec = np.floor(t)
    return sec.astype(np.int64) * NS_PER_S + np.rint((t - sec) * NS_PER_S).astype(np.int64)


def ns_to_stamp_array(t_ns):
    """Vectorised :func:`ns_to_stamp`: ``(sec, nanosec)`` int64 arrays, nanosec in [0, 1e9)."""
    import numpy as np

    return np.divmod(np.asarray(t_ns, dtype=np.int64), NS_PER_S)
