"""Offline run time against scipy's DOP853 tuned to the same accuracy (Lin & Liu Fig. 3, 500 s).

For each control mode (continuous: the PD law inside the integration; sampled: held for each
10 ms control period, where the reference restarts every period):

1. run ``simulate(preset("fig3_pd"))`` at its default settings and measure its accuracy,
   max |Δω_b| over the whole run against ``reference_run(rtol=atol=1e-12)``;
2. scan DOP853 (``reference_run``) over rtol = atol = 1e-4, 1e-5, ..., 1e-12 from loose to
   tight and take the loosest tolerance whose accuracy is at least as good (at 1e-12 it is
   the reference itself, error 0 by construction);
3. time both in this process, best of several repeats (``time.perf_counter``), and report
   the ratio. Ours is timed warm (the exponential method's operators cached from an earlier
   run, as in any process that runs more than once) and cold (cache cleared first).

BLAS is pinned to one thread unless ``OPENBLAS_NUM_THREADS`` (etc.) is set: both paths do
small-matrix work, where BLAS threads only contend with each other.

Run by hand: ``python benchmarks/bench_offline.py [--quick] [--json out.json]``. The sampled
mode's reference restarts 50 000 times per run; its scan takes a few minutes.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from drillstring_sim.physics import _expo
from drillstring_sim.reference_run import reference_run
from drillstring_sim.scenario import Scenario, preset
from drillstring_sim.simulate import simulate

TOLS = [10.0**-k for k in range(4, 13)]


def best_of(fn, repeats: int, before=None) -> tuple[float, object]:
    """Smallest wall time of ``repeats`` calls of ``fn`` (``before`` runs untimed first)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        if before is not None:
            before()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def scenario(mode: str) -> Scenario:
    sc = preset("fig3_pd")
    return sc if mode == "continuous" else sc.with_overrides(control_mode="sampled")


def bench_mode(mode: str, repeats: int, ref_repeats: int, fine_check: bool, log) -> dict:
    sc = scenario(mode)
    log(f"[{mode}] reference: DOP853 rtol = atol = 1e-12 ...")
    t_ref, x_ref = reference_run(sc, rtol=1e-12, atol=1e-12)
    simulate(sc)  # warm the operator cache (and imports) before timing
    t_warm, r = best_of(lambda: simulate(sc), repeats)
    t_cold, _ = best_of(lambda: simulate(sc), max(1, repeats // 2), before=_expo.clear_cache)
    assert np.array_equal(r.t, t_ref)
    err = float(np.max(np.abs(r.bit_speed - x_ref[:, -1])))
    log(f"[{mode}] ours ({sc.plant.integrator}, step {sc.plant.physics_step} s): "
        f"{t_warm * 1e3:.1f} ms warm, {t_cold * 1e3:.1f} ms cold, max|Δω_b| = {err:.3g} rad/s")
    out = {
        "mode": mode,
        "integrator": sc.plant.integrator,
        "physics_step": sc.plant.physics_step,
        "ours_time_warm": t_warm,
        "ours_time_cold": t_cold,
        "ours_error": err,
        "ours_counters": {k: v for k, v in r.meta.items() if k.startswith("n_")},
        "scan": [],
    }
    if fine_check:
        fine = replace(sc, plant=replace(sc.plant, integrator="rk4", physics_step=1e-3))
        rf = simulate(fine)
        out["ours_error_vs_rk4_1ms"] = float(np.max(np.abs(r.bit_speed - rf.bit_speed)))
        out["dop853_1e-12_error_vs_rk4_1ms"] = float(np.max(np.abs(x_ref[:, -1] - rf.bit_speed)))
        log(f"[{mode}] against rk4 at 1 ms: ours {out['ours_error_vs_rk4_1ms']:.3g}, "
            f"DOP853 at 1e-12 {out['dop853_1e-12_error_vs_rk4_1ms']:.3g} rad/s")
    match = None
    for tol in TOLS:
        t0 = time.perf_counter()
        _, x = reference_run(sc, rtol=tol, atol=tol)
        dt = time.perf_counter() - t0
        e = float(np.max(np.abs(x[:, -1] - x_ref[:, -1])))
        out["scan"].append({"rtol": tol, "error": e, "time": dt})
        log(f"[{mode}]   DOP853 rtol {tol:.0e}: max|Δω_b| = {e:.3g} rad/s, {dt:.3f} s")
        if e <= err:
            match = tol
            break
    t_dop, _ = best_of(lambda: reference_run(sc, rtol=match, atol=match), ref_repeats)
    t_dop = min(t_dop, out["scan"][-1]["time"])
    out.update(dop853_rtol=match, dop853_error=out["scan"][-1]["error"], dop853_time=t_dop,
               ratio_warm=t_dop / t_warm, ratio_cold=t_dop / t_cold)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--modes", default="continuous,sampled",
                    help="comma-separated control modes (default: continuous,sampled)")
    ap.add_argument("--quick", action="store_true", help="continuous mode only")
    ap.add_argument("--repeats", type=int, default=7, help="timing repeats of ours")
    ap.add_argument("--ref-repeats", type=int, default=3,
                    help="timing repeats of the matched DOP853 run (sampled: 1)")
    ap.add_argument("--fine-check", action="store_true",
                    help="also measure both against rk4 at 1 ms (slow)")
    ap.add_argument("--json", metavar="PATH", help="write the results as JSON ('-': stdout)")
    args = ap.parse_args(argv)
    modes = ["continuous"] if args.quick else [m for m in args.modes.split(",") if m]

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    try:
        results = [
            bench_mode(m, args.repeats if m == "continuous" else max(1, args.repeats // 3),
                       args.ref_repeats if m == "continuous" else 1, args.fine_check, log)
            for m in modes
        ]
    except KeyboardInterrupt:
        return 130
    print(f"BLAS threads: {os.environ.get('OPENBLAS_NUM_THREADS')}")
    head = (f"{'mode':<11} {'ours warm':>10} {'ours cold':>10} {'ours err':>9} "
            f"{'DOP853 rtol':>11} {'DOP853':>9} {'DOP err':>9} {'ratio':>12}")
    print(head)
    print("-" * len(head))
    for r in results:
        print(f"{r['mode']:<11} {r['ours_time_warm'] * 1e3:>8.1f}ms {r['ours_time_cold'] * 1e3:>8.1f}ms "
              f"{r['ours_error']:>9.2g} {r['dop853_rtol']:>11.0e} {r['dop853_time']:>8.3f}s "
              f"{r['dop853_error']:>9.2g} {r['ratio_warm']:>5.1f}x/{r['ratio_cold']:.1f}x")
    print("ratio = DOP853 time / ours (warm / cold cache); err = max |Δω_b| (rad/s) vs DOP853 "
          "at rtol 1e-12")
    if args.json:
        text = json.dumps(results, indent=2)
        if args.json == "-":
            print(text)
        else:
            with open(args.json, "w", encoding="utf-8") as f:
                f.write(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
