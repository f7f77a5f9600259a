"""Errors of the surface-only bit-speed observer on the well presets (prints a table).

For each well scenario (config/wells/scenarios) the plant runs offline at its preset
resolution; the observer (drillstring_sim.wells.observer.BitSpeedObserver) is fed what the rig
publishes every 10 ms: top-drive speed and surface torque (and the WOB set-point). Its
estimate is compared with the true bit speed over two windows: while the bit stick-slips
and after a law has cured it (PD: while it runs, without curing it; or, for the start-up, while the whole string stick-slips off
bottom). The naive estimate "bit speed = top-drive speed" is shown for scale.

Cases: the observer's model equal to the plant's (same grid, or a grid twice as coarse);
the plant's rock friction 25 % above the observer's (rock-torque trim on and off); the
observer started in the middle of the run.

Run: python benchmarks/observer_errors.py
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from drillstring_sim.physics.friction import FrictionParams
from drillstring_sim.wells.observer import BitSpeedObserver
from drillstring_sim.wells.scenarios import load_well_scenario, run_well_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "wells" / "scenarios"
#: scenario -> (label, t0, t1) windows, s
WINDOWS = {
    "well_b_stick_slip": (("stick-slip", 10.0, 120.0),),
    "well_b_softspeed": (("stick-slip", 10.0, 30.0), ("cured", 60.0, 120.0)),
    "well_b_ztorque": (("stick-slip", 10.0, 30.0), ("cured", 60.0, 120.0)),
    # PD (eq. 3, true bit speed and angle) from 30 s does not cure this string at 100 rpm
    "well_b_pd": (("stick-slip", 10.0, 30.0), ("under PD", 60.0, 120.0)),
    "well_b_startup": (("off-bottom start-up", 5.0, 60.0),),
}


def observe(run, string, wob, *, start=0.0, **kw):
    """Feed the observer the run's 10 ms samples from ``start`` on; estimates and cpu/sample."""
    obs = BitSpeedObserver(string, wob=wob, **kw)
    k0 = round(start / (run.t[1] - run.t[0]))
    est = np.full(len(run.t), np.nan)
    t0 = time.perf_counter()
    for k in range(k0, len(run.t)):
        est[k] = obs.update(run.t[k], run.top_drive_speed[k], run.surface_torque[k]).bit_speed
    return est, (time.perf_counter() - t0) / (len(run.t) - k0)


def errors(run, est, t0, t1):
    w = (run.t >= t0) & (run.t < t1)
    e = est[w] - run.bit_speed[w]
    return float(np.sqrt(np.mean(e * e))), float(np.abs(e).max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.parse_args(argv)
    print(f"{'scenario':20s} {'case':34s} {'window':22s} {'rms rad/s':>9s} {'max rad/s':>9s}"
          f" {'naive rms':>9s} {'us/sample':>9s}")
    for name, windows in WINDOWS.items():
        sc = load_well_scenario(SCENARIOS / f"{name}.yaml")
        st = sc.plant.string
        wob = sc.wob_schedule[0][1] if sc.wob_schedule else 0.0
        run = run_well_scenario(sc)
        bit = st.bit
        f = bit.friction
        rough = replace(st, bit=replace(bit, friction=FrictionParams(
            1.25 * f.mu_static, 1.25 * f.mu_dynamic, f.stribeck_decay, f.stick_band)))
        cases = [("model = plant", run, {}), ("model = plant, cells x2 coarser", run,
                                             {"cell_time": 2e-3})]
        if wob > 0:
            run_rough = run_well_scenario(sc, plant=replace(sc.plant, string=rough))
            cases += [("rock friction +25 %, trim on", run_rough, {}),
                      ("rock friction +25 %, trim off", run_rough, {"adapt_gain": 0.0})]
        cases.append(("started at 20 s", run, {"start": 20.0}))
        for label, r, kw in cases:
            est, cpu = observe(r, st, wob, **kw)
            for wname, t0, t1 in windows:
                t0 = max(t0, kw.get("start", 0.0) + 5.0)
                rms, mx = errors(r, est, t0, t1)
                naive, _ = errors(r, r.top_drive_speed, t0, t1)
                print(f"{name:20s} {label:34s} {wname + f' {t0:.0f}-{t1:.0f} s':22s} "
                      f"{rms:9.3f} {mx:9.3f} {naive:9.3f} {cpu * 1e6:9.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
