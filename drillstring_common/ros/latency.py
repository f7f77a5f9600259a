"""Bounded-memory latency statistics for long-running nodes.

A node that runs for hours cannot keep every latency it measured. :class:`LatencyHistogram`
counts them in 1 µs bins up to a ceiling (100 ms by default; larger values land in an
overflow bin whose exact maximum is kept), so its memory is fixed (one int64 array) and its
percentiles are exact to the bin width: the nearest-rank percentile of the recorded values,
rounded down to whole microseconds.
"""

from __future__ import annotations

import math

import numpy as np

from drillstring_common.errors import ParameterError


class LatencyHistogram:
    """Counts of latencies (µs) in 1 µs bins.

    Parameters
    ----------
    ceiling_us : int
        Values at or above this go to the overflow bin (their percentile reads as the
        ceiling; :attr:`max_us` stays exact).

    Examples
    --------
    >>> h = LatencyHistogram()
    >>> for v in (120.4, 95.0, 3000.7, 101.9):
    ...     h.record(v)
    >>> h.count, h.percentile(50), h.percentile(100), round(h.max_us, 1)
    (4, 101, 3000, 3000.7)
    """

    def __init__(self, ceiling_us: int = 100_000) -> None:
        if isinstance(ceiling_us, bool) or not isinstance(ceiling_us, int) or ceiling_us < 1:
            raise ParameterError(f"ceiling_us {ceiling_us!r}: must be an integer >= 1")
        self.ceiling_us = ceiling_us
        self._bins = np.zeros(ceiling_us + 1, dtype=np.int64)
        self.count = 0
        self.max_us = 0.0

    def record(self, us: float) -> None:
        """Count one latency (µs, >= 0; a negative value is a clock error and counts as 0)."""
        if not us > 0.0:  # NaN, negative, zero
            us = 0.0
        self._bins[min(int(us), self.ceiling_us)] += 1
        self.count += 1
        self.max_us = max(self.max_us, us)

    def count_above(self, us: float) -> int:
        """How many recorded values are >= ``us`` (to the bin: whole microseconds)."""
        return int(self._bins[min(max(0, math.ceil(us)), self.ceiling_us):].sum())

    def percentile(self, q: float) -> int | None:
        """Nearest-rank ``q``-th percentile (0 < q <= 100) in whole µs; None when empty."""
        if not 0.0 < q <= 100.0:
            raise ParameterError(f"percentile {q!r}: must be in (0, 100]")
        if self.count == 0:
            return None
        rank = max(1, math.ceil(q / 100.0 * self.count))
        return int(np.searchsorted(np.cumsum(self._bins), rank))

    def summary(self, prefix: str) -> dict[str, float | int | None]:
        """``{prefix}_samples, _p50_us, _p99_us, _max_us`` (None when empty)."""
        return {
            f"{prefix}_samples": self.count,
            f"{prefix}_p50_us": self.percentile(50),
            f"{prefix}_p99_us": self.percentile(99),
            f"{prefix}_max_us": self.max_us if self.count else None,
        }
