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

``--scenario FILE`` maps a (well) scenario instead, as ``drillstring-map --scenario``: the
distributed string's lanes at each ``--batch-size`` (default: 8, 16, 32, 64) against a loop
of single runs of the map's points (``simulate(map_point(...))``) on every ``--stride``-th
point, with points/s of each and a check that the lanes equal their single runs bit for bit:

    python benchmarks/bench_map.py --scenario config/wells/scenarios/well_b_pd.yaml \
        --n 6 --duration 30 --stride 6
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import time

import numpy as np

from drillstring_sim import metrics
from drillstring_sim.maps import map_scenario, point_scenario
from drillstring_sim.maps.batch import map_point, scenario_map
from drillstring_sim.maps.cli import compute_map, map_grid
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


def well_main(a: argparse.Namespace) -> None:
    """The map of a (well) scenario: lanes at several batch sizes against single runs."""
    sc = scenario_map(a.scenario, a.duration)
    wob, vd = np.linspace(20e3, 100e3, a.n), np.linspace(4.0, 12.0, a.n)
    ww, vv = np.meshgrid(wob, vd, indexing="ij")
    cells = getattr(sc.plant, "mesh", None)
    print(f"{sc.controller.law} on {sc.name} ({cells.cells if cells else 4} cells): "
          f"{a.n} x {a.n} = {ww.size} points of {sc.duration:g} s")
    best = None
    for size in a.batch_size or (8, 16, 32, 64):
        t, c, res = _timed(lambda size=size: map_grid(sc, wob, vd, size))
        print(f"lanes, batches of {size}: {t:.1f} s wall, {c:.1f} s CPU: "
              f"{ww.size / t:.2f} points/s")
        if best is None or t < best[0]:
            best = (t, size, res)
    t_batch, size, res = best
    sample = list(enumerate(zip(ww.ravel(), vv.ravel())))[:: a.stride]
    t0 = time.perf_counter()
    for i, (w, v) in sample:
        r = simulate(map_point(sc, w, v))
        want = (metrics.steady_state_error(r, min(10.0, sc.duration)), metrics.peak_torque(r),
                metrics.final_speeds(r, min(10.0, sc.duration))[1])
        got = (res.ss_error[i], res.peak_torque[i], res.final_bit_speed[i])
        if got != want:
            raise SystemExit(f"lane {i} ({w:g} N, {v:g} rad/s) differs from its single run: "
                             f"{got} against {want}")
    t_one = (time.perf_counter() - t0) / len(sample)
    print(f"single runs: {t_one:.2f} s per point on {len(sample)} sampled points: "
          f"{1 / t_one:.2f} points/s (the lanes equal them bit for bit)")
    print(f"ratio lanes (batches of {size}) / single runs: "
          f"{ww.size / t_batch * t_one:.2f}x points/s")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--controller", default="pd")
    p.add_argument("--n", type=int, default=40)
    p.add_argument("--duration", type=float,
                   help="run length, s (default 200; with --scenario, the scenario's)")
    p.add_argument("--stride", type=int, default=40, help="loop sample: every STRIDE-th point")
    p.add_argument("--baseline", metavar="FILE",
                   help="another revision's maps/batch.py, timed alternately with this one")
    p.add_argument("--repeat", type=int, default=5,
                   help="runs of each engine with --baseline (median reported)")
    p.add_argument("--scenario", metavar="FILE",
                   help="map this (well) scenario instead of the 4-disk chain")
    p.add_argument("--batch-size", type=int, action="append",
                   help="with --scenario: lanes per batch (repeatable)")
    a = p.parse_args()
    if a.scenario:
        well_main(a)
        return
    if a.duration is None:
        a.duration = 200.0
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
