"""The machine's own deadline floor: a bare Python loop on the rig's 1 ms deadlines.

No physics, no DDS: the loop waits for deadline k (sleeping, as the plant does by default,
or polling the clock, as ``drillstring-plant --busy-wait`` does) and records how late it
woke. A wake more than one period late is a deadline the plant could not have met even with
zero work: it is the platform's (kernel's, hypervisor's) miss, not the rig's. cyclictest
measures the same thing in C; this is the Python loop the plant runs on.

Usage::

    python benchmarks/deadline_loop.py --seconds 60 --wait sleep
    python benchmarks/deadline_loop.py --seconds 60 --wait busy --cpu 1
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from drillstring_common.ros.latency import LatencyHistogram


def run(seconds: float, period_s: float, busy: bool) -> dict:
    """Wait for ``seconds / period_s`` deadlines; lateness statistics and misses."""
    steps = round(seconds / period_s)
    late = LatencyHistogram()
    now = time.monotonic
    incidents, was_missed = 0, False
    origin = now()
    for k in range(1, steps + 1):
        deadline = origin + k * period_s
        if busy:
            while now() < deadline:
                pass
        else:
            remaining = deadline - now()
            if remaining > 0:
                time.sleep(remaining)
        lateness = now() - deadline
        late.record(lateness * 1e6)
        missed = lateness >= period_s
        incidents += missed and not was_missed
        was_missed = missed
    return {
        "wait": "busy" if busy else "sleep",
        "seconds": seconds,
        "steps": steps,
        # late by a whole period or more: no step of any length would have been on time
        "misses": late.count_above(period_s * 1e6),
        "miss_incidents": incidents,  # runs of consecutive misses: one stall each
        **late.summary("lateness"),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=60.0)
    p.add_argument("--period", type=float, default=0.001, help="deadline period, s")
    p.add_argument("--wait", choices=("sleep", "busy"), default="sleep")
    p.add_argument("--cpu", type=int, help="run on this CPU only")
    args = p.parse_args(argv)
    if not (args.seconds > 0 and args.period > 0):
        p.error("--seconds and --period must be > 0")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})
    print(json.dumps(run(args.seconds, args.period, args.wait == "busy")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
