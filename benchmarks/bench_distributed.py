"""Real-time budget of the distributed string: one 1 ms physics step of a 3 km well.

The live plant advances the string by a held torque over 1 ms steps (``physics_step``), so
one ``DistributedPlantCore.advance`` of 1 ms must take well under 1 ms. Measured side by side
in one run, on the 3 km preset (``config/wells/aarsnes_shor_synthetic.yaml``), rotating on
bottom (wall friction and rock law active, the bit stick-slipping):

* the preset resolution (one element per 1 ms of wave travel: the leapfrog's exact step,
  one sub-step per physics step);
* finer exact-step grids (``cell_time = 1 ms / n``: n sub-steps per physics step) and
  arbitrary cell counts, up to the largest whose step still fits the 1 ms budget (mean
  step time; the p99 and max columns show the jitter of this shared 2-core machine);
* the accuracy of those resolutions, from the convergence study of the off-bottom start-up
  (MAIN.m's drive on this well): change of the metrics of
  ``tests/physics/test_distributed_anchor.py`` against the finest grid run here.

Run: python benchmarks/bench_distributed.py [--steps 3000] [--no-accuracy]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from drillstring_sim.physics.distributed_statics import break_away
from drillstring_sim.wells.anchor import main_speed_loop, startup
from drillstring_sim.wells.config import load_well
from drillstring_sim.wells.plant import DistributedPlantCore
from drillstring_sim.wells.runs import controller_drive, run_well, torque_cycles

ROOT = Path(__file__).resolve().parents[1]
WELL = ROOT / "config" / "wells" / "aarsnes_shor_synthetic.yaml"
H = 1e-3


def time_steps(cfg, steps: int) -> np.ndarray:
    """Wall time (s) of each of ``steps`` 1 ms advances, from a stick-slipping state."""
    core = DistributedPlantCore(replace(cfg, wob=80e3))
    # bring the string into rotation first (10 s under the anchor's speed loop)
    run_well(core, controller_drive(main_speed_loop(6.0), 0.01), 10.0, 0.01)
    core.set_torque(core.torque)
    out = np.empty(steps)
    clock = time.perf_counter
    for k in range(steps):
        t = core.t
        a = clock()
        core.advance(t + H)
        out[k] = clock() - a
    return out


def startup_metrics(cfg) -> dict[str, float]:
    r = startup(cfg, 60.0)
    # cycle extremes with hysteresis between half and 0.9 of the break-away torque (as the
    # anchor test's 10 and 18 kN·m for Well B's 19.5)
    t_ba = break_away(cfg.string)[0]
    maxima, minima = torque_cycles(r.t, r.drive_torque, 0.9 * t_ba, 0.5 * t_ba)
    times = [t for t, _ in maxima]
    return {
        "torque 3 s": float(r.drive_torque[300]),
        "torque 5 s": float(r.drive_torque[500]),
        "mean torque": float(r.drive_torque[r.t > 10].mean()),
        "cycle max": float(np.mean([v for _, v in maxima])) if maxima else float("nan"),
        "cycle min": float(np.mean([v for _, v in minima])) if minima else float("nan"),
        "period": (times[-1] - times[0]) / (len(times) - 1) if len(times) > 1 else float("nan"),
        "bit mean": float(r.bit_speed[r.t > 10].mean()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000, help="1 ms steps timed per grid")
    ap.add_argument("--no-accuracy", action="store_true", help="skip the convergence runs")
    args = ap.parse_args(argv)
    base = load_well(WELL)
    print(f"well: {WELL.name}, {base.string.length:.0f} m, travel time "
          f"{base.string.travel_time * 1e3:.1f} ms")
    grids = [("preset: cell_time 1 ms", replace(base, cell_time=1e-3))]
    grids += [(f"cell_time 1/{n} ms", replace(base, cell_time=1e-3 / n))
              for n in (2, 3, 4, 6, 8, 10, 12, 14)]
    grids += [(f"cells {c}", replace(base, cell_time=0.0, cells=c))
              for c in (500, 2500, 5000, 7500, 10000, 12500)]
    print(f"{'grid':24s} {'cells':>6s} {'sub':>4s} {'mean us':>8s} {'p50 us':>8s} {'p99 us':>8s}"
          f" {'max us':>8s} {'steps/s':>8s}  fits 1 ms (mean)")
    fits = []
    too_big = None
    for label, cfg in grids:
        if too_big is not None and cfg.mesh.cells * cfg.mesh.substeps(H) > too_big:
            continue  # a grid costing more than one that missed the budget
        dt = time_steps(cfg, args.steps) * 1e6
        p50, p99 = np.percentile(dt, [50, 99])
        ok = dt.mean() < 1000.0  # keeps up: at least 1000 steps per second
        if ok:
            fits.append((cfg.mesh.cells, label, cfg))
        else:
            too_big = cfg.mesh.cells * cfg.mesh.substeps(H)
        print(f"{label:24s} {cfg.mesh.cells:6d} {cfg.mesh.substeps(H):4d} {dt.mean():8.1f} "
              f"{p50:8.1f} {p99:8.1f} {dt.max():8.1f} {1e6 / dt.mean():8.0f}  "
              f"{'yes' if ok else 'no'}")
    largest = max(fits, key=lambda f: f[0])
    print(f"largest grid within the budget (mean step < 1 ms): {largest[1]}, "
          f"{largest[0]} cells")
    if args.no_accuracy:
        return 0
    # accuracy from the convergence study of the off-bottom start-up on this well
    study = [("cell_time 2 ms", replace(base, cell_time=2e-3, physics_step=2e-3)),
             ("preset: cell_time 1 ms", replace(base, cell_time=1e-3)),
             ("cell_time 1/2 ms", replace(base, cell_time=5e-4, physics_step=5e-4)),
             ("cell_time 1/4 ms", replace(base, cell_time=2.5e-4, physics_step=2.5e-4))]
    if largest[2].cell_time and all(largest[1] != s[0] for s in study):
        study.append((largest[1], replace(largest[2], physics_step=largest[2].cell_time)))
    results = [(label, cfg.mesh.cells, startup_metrics(cfg)) for label, cfg in study]
    ref = max(results, key=lambda r: r[1])
    print(f"\naccuracy: off-bottom start-up metrics, change against the finest grid "
          f"({ref[0]}, {ref[1]} cells)")
    keys = list(ref[2])
    print(f"{'grid':24s} {'cells':>6s} " + " ".join(f"{k:>11s}" for k in keys))
    print(f"{'(finest, values)':24s} {ref[1]:6d} " + " ".join(f"{ref[2][k]:11.4g}" for k in keys))
    for label, cells, m in results:
        rel = [100.0 * (m[k] - ref[2][k]) / abs(ref[2][k]) for k in keys]
        print(f"{label:24s} {cells:6d} " + " ".join(f"{v:10.2f}%" for v in rel))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
