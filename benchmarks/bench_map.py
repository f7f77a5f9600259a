"""A 40 x 40 stick-slip map of 200 s runs: batched engine against a loop of single offline runs.

Both in this one process, side by side. The loop is timed on a sample of grid points (every
``--stride``-th) and extrapolated to the full grid: the full loop takes ~10 minutes.

``--baseline FILE`` also times another revision's batched engine on the same grid, alternating
with this tree's (``--repeat`` runs each, medians reported), and checks that both give the same
figures (to 1e-9). FILE is that revision's ``maps/batch.py``, loaded against this tree; the
engine before the batched lanes (its own rhs, Stribeck law, rk4 and events) is daf0ae8's:

    git show daf0ae8:drillstring_sim/maps/batch.py > /tmp/batch_old.py
    python benchmarks/bench_map.py [--controller pd] [--n 40] [--stride 40]
                                   [--baseline /tmp/batch_old.py --repeat 7]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time

import numpy as np

from drillstring_sim.maps import map_scenario, point_scenario
from drillstring_sim.maps.cli import compute_map
from drillstring_sim.simulate import simulate

#: The figures both engines produce, compared after timing.
FIGURES = ("severity", "ss_error", "peak_torque")


def _baseline_engine(path: str):
    """``run_batch`` of the batch.py at ``path`` (imported as a module of its own)."""
    spec = importlib.util.spec_from_file_location("baseline_batch", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"--baseline {path!r}: not a Python file")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.run_batch


def _timed(fn):
    """(wall s, this process's CPU s, result) of ``fn()``: CPU time is less disturbed by other
    jobs on a shared machine."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t0, time.process_time() - c0, out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", default="pd")
    p.add_argument("--n", type=int, default=40)
    p.add_argument("--duration", type=float, default=200.0)
    p.add_argument("--stride", type=int, default=40, help="loop sample: every STRIDE-th point")
    p.add_argument("--baseline", metavar="FILE",
                   help="another revision's maps/batch.py, timed alternately with this one")
    p.add_argument("--repeat", type=int, default=5,
                   help="runs of each engine with --baseline (median reported)")
    a = p.parse_args()
    wob, vd = np.linspace(5e3, 60e3, a.n), np.linspace(1.0, 12.0, a.n)
    ww, vv = np.meshgrid(wob, vd, indexing="ij")
    print(f"{a.controller}: {a.n} x {a.n} = {ww.size} points of {a.duration:g} s")
    if a.baseline:
        old_run = _baseline_engine(a.baseline)
        sc = map_scenario(a.controller, a.duration)
        times: dict[str, list[float]] = {"this tree": [], "baseline": []}
        cpu: dict[str, list[float]] = {"this tree": [], "baseline": []}
        for _ in range(max(1, a.repeat)):  # alternating: both see the same machine load
            t, c, res = _timed(lambda: compute_map(a.controller, wob, vd, a.duration))
            times["this tree"].append(t)
            cpu["this tree"].append(c)
            t, c, old = _timed(lambda: old_run(sc, ww.ravel(), vv.ravel()))
            times["baseline"].append(t)
            cpu["baseline"].append(c)
        for f in FIGURES:
            new_v, old_v = getattr(res, f), getattr(old, f)
            if not np.allclose(new_v, old_v, rtol=1e-9, atol=1e-9):
                raise SystemExit(f"the engines disagree on {f}: largest difference "
                                 f"{np.max(np.abs(new_v - old_v)):.3g}")
        med = {name: (statistics.median(times[name]), statistics.median(cpu[name]))
               for name in times}
        for name, ts in times.items():
            print(f"batched, {name}: median {med[name][0]:.2f} s wall, {med[name][1]:.2f} s CPU "
                  f"of {len(ts)} runs (wall {', '.join(f'{t:.2f}' for t in ts)})")
        print(f"ratio baseline / this tree: {med['baseline'][0] / med['this tree'][0]:.2f}x wall, "
              f"{med['baseline'][1] / med['this tree'][1]:.2f}x CPU (figures equal to 1e-9)")
        # Each pair ran back to back: its ratio sees one load, whatever the load did between.
        pairs = [b / n for b, n in zip(times["baseline"], times["this tree"])]
        print(f"wall ratio of each pair: {', '.join(f'{r:.2f}' for r in pairs)}; median "
              f"{statistics.median(pairs):.2f}x")
        t_batch = med["this tree"][0]
    else:
        t_batch, _, res = _timed(lambda: compute_map(a.controller, wob, vd, a.duration))
        print(f"batched: {t_batch:.1f} s")
    print(f"{int(res.n_events.sum())} stick/slip events, located by the single-run stepper")
    sample = list(zip(ww.ravel(), vv.ravel()))[:: a.stride]
    t0 = time.perf_counter()
    for w, v in sample:
        simulate(point_scenario(a.controller, w, v, a.duration))
    t_one = (time.perf_counter() - t0) / len(sample)
    t_loop = t_one * ww.size
    print(f"loop of single runs: {t_one:.3f} s per run on {len(sample)} sampled points, "
          f"extrapolated {t_loop:.0f} s")
    print(f"ratio loop / batched: {t_loop / t_batch:.0f}x")


if __name__ == "__main__":
    main()
