"""A 40 x 40 stick-slip map of 200 s runs: batched engine against a loop of single offline runs.

Both in this one process, side by side. The loop is timed on a sample of grid points (every
``--stride``-th) and extrapolated to the full grid: the full loop takes ~10 minutes.

    python benchmarks/bench_map.py [--controller pd] [--n 40] [--stride 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from drillstring_sim.maps import point_scenario
from drillstring_sim.maps.cli import compute_map
from drillstring_sim.simulate import simulate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--controller", default="pd")
    p.add_argument("--n", type=int, default=40)
    p.add_argument("--duration", type=float, default=200.0)
    p.add_argument("--stride", type=int, default=40, help="loop sample: every STRIDE-th point")
    a = p.parse_args()
    wob, vd = np.linspace(5e3, 60e3, a.n), np.linspace(1.0, 12.0, a.n)
    t0 = time.perf_counter()
    res = compute_map(a.controller, wob, vd, a.duration)
    t_batch = time.perf_counter() - t0
    ww, vv = np.meshgrid(wob, vd, indexing="ij")
    sample = list(zip(ww.ravel(), vv.ravel()))[:: a.stride]
    t0 = time.perf_counter()
    for w, v in sample:
        simulate(point_scenario(a.controller, w, v, a.duration))
    t_one = (time.perf_counter() - t0) / len(sample)
    t_loop = t_one * ww.size
    print(f"{a.controller}: {a.n} x {a.n} = {ww.size} points of {a.duration:g} s")
    print(f"batched: {t_batch:.1f} s ({int(res.n_events.sum())} stick/slip events, located by the "
          "single-run stepper)")
    print(f"loop of single runs: {t_one:.3f} s per run on {len(sample)} sampled points, "
          f"extrapolated {t_loop:.0f} s")
    print(f"ratio loop / batched: {t_loop / t_batch:.0f}x")


if __name__ == "__main__":
    main()
